"""What every command shares: the typer app, one-line errors, shared options, output."""

from __future__ import annotations

import functools
import json
import math
import sys
from collections.abc import Callable
from typing import Annotated, Any, TypeVar

import typer

from qlap_cli.errors import QlapError

app = typer.Typer(
    name="qlap",
    help="QuickLAP: learn a robot's reward weights from physical corrections and language.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

F = TypeVar("F", bound=Callable[..., Any])


def user_errors(func: F) -> F:
    """Print a :class:`QlapError` as one ``error:`` line on stderr and exit 1 (Ctrl-C: 130),
    never a traceback."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except QlapError as err:
            typer.echo(f"error: {err}", err=True)
            raise typer.Exit(1) from None
        except KeyboardInterrupt:
            typer.echo("interrupted", err=True)
            raise typer.Exit(130) from None

    return wrapper  # type: ignore[return-value]


def echo_json(data: Any) -> None:
    typer.echo(json.dumps(data, indent=2, allow_nan=False))


def parse_assignments(items: list[str], names: tuple[str, ...], flag: str) -> dict[str, float]:
    """``NAME=VALUE`` flags as a mapping, each name a known feature and each value a number."""
    out: dict[str, float] = {}
    for item in items:
        name, sep, raw = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise QlapError(f"{flag} {item!r}: expected NAME=VALUE, e.g. {flag} {names[0]}=1.5")
        if name not in names:
            raise QlapError(
                f"{flag} {item!r}: unknown feature '{name}'; choose from {', '.join(names)}"
            )
        try:
            value = float(raw)
        except ValueError:
            raise QlapError(f"{flag} {item!r}: {raw!r} is not a number") from None
        if not math.isfinite(value):
            raise QlapError(f"{flag} {item!r}: the value must be a finite number")
        out[name] = value
    return out


BackendOpt = Annotated[
    str | None,
    typer.Option("--backend", "-b", help="Language backend (default: the scenario's llm.backend)."),
]
ModelOpt = Annotated[str | None, typer.Option("--model", help="Model name for the backend.")]
ApiBaseOpt = Annotated[
    str | None, typer.Option("--api-base", help="OpenAI-compatible server URL for the backend.")
]
CacheOpt = Annotated[
    str | None,
    typer.Option("--cache", help="Directory of cached model replies (default: user cache dir)."),
]
NoCacheOpt = Annotated[bool, typer.Option("--no-cache", help="Neither read nor write the cache.")]
OfflineOpt = Annotated[
    bool, typer.Option("--offline", help="Answer only from the cache; a miss is an error.")
]
TimeoutOpt = Annotated[
    float | None,
    typer.Option(
        "--timeout",
        min=0.001,
        help="Seconds to wait for one model reply (default: QLAP_LLM_TIMEOUT, else 60; local 120).",
    ),
]
RetriesOpt = Annotated[
    int | None,
    typer.Option(
        "--retries",
        min=0,
        help="Retries of a failed model request: 429, 5xx, lost connection, timeout "
        "(default: QLAP_LLM_RETRIES, else 3; local retries a timeout once).",
    ),
]


def backend_settings(
    model: str | None,
    api_base: str | None,
    cache: str | None,
    no_cache: bool,
    offline: bool,
    timeout: float | None = None,
    retries: int | None = None,
) -> dict[str, Any]:
    """Backend settings from the shared flags; unset ones fall back to scenario or defaults."""
    if no_cache and offline:
        raise QlapError("--offline replays the cache, so it cannot be combined with --no-cache")
    settings: dict[str, Any] = {
        "model": model,
        "api_base": api_base,
        "cache_dir": cache,
        "timeout": timeout,
        "max_retries": retries,
    }
    if no_cache:
        settings["use_cache"] = False
    if offline:
        settings["offline"] = True
    return settings


def make_console(stderr: bool = False):
    """A console for tables: the terminal's width, or 120 columns when output is piped."""
    from rich.console import Console

    stream = sys.stderr if stderr else sys.stdout
    return Console(stderr=stderr, width=None if stream.isatty() else 120)
