"""``qlap keys``: store API keys for language backends (never printed)."""

from __future__ import annotations

from typing import Annotated

import typer

from qlap_cli.errors import QlapError
from qlap_cli.keys import keys_path, load_keys, set_key
from qlap_cli.terminal import inert

keys_app = typer.Typer(
    help="Store API keys for language backends (never printed).", no_args_is_help=True
)


@keys_app.command("set")
def set_command(
    name: Annotated[str, typer.Argument(help="Provider the key is for, e.g. openai, anthropic.")],
    value: Annotated[
        str | None,
        typer.Option("--value", help="The key (default: prompt without echo, or read stdin)."),
    ] = None,
) -> None:
    """Store an API key in the user's keys.json (mode 600)."""
    try:
        secret = value if value is not None else typer.prompt("Key", hide_input=True)
        secret = secret.strip()
        if not secret:
            raise QlapError("qlap keys set: the key is empty; paste the key at the prompt")
        path = set_key(name, secret)
    except QlapError as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(1) from None
    typer.echo(f"stored key '{inert(name)}' in {path}")


@keys_app.command("list")
def list_command() -> None:
    """List the names of stored keys (not the keys)."""
    try:
        names = sorted(load_keys())
    except QlapError as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(1) from None
    if not names:
        typer.echo(f"no keys stored in {keys_path()}; add one with `qlap keys set openai`")
    for name in names:
        typer.echo(inert(name))


@keys_app.command("path")
def path_command() -> None:
    """Print the path of keys.json."""
    typer.echo(str(keys_path()))
