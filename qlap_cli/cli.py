"""The ``qlap`` command line. Commands stay thin: they parse flags, call the library, print."""

from __future__ import annotations

import functools
import json
import math
import sys
from collections.abc import Callable
from typing import Annotated, Any, TypeVar

import numpy as np
import pluggy
import typer

from qlap_cli import assemble, plugins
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
    """Print a :class:`QlapError` as one ``error:`` line on stderr and exit 1, no traceback."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except QlapError as err:
            typer.echo(f"error: {err}", err=True)
            raise typer.Exit(1) from None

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


@app.command("plugins")
@user_errors
def plugins_command(
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of a table.")] = False,
) -> None:
    """List installed plugins and the domains, backends and updaters each registered."""
    summaries = plugins.plugin_summaries()
    if as_json:
        echo_json(summaries)
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title="qlap plugins")
    for column in ("plugin", "version", "domains", "backends", "updaters"):
        table.add_column(column)
    for s in summaries:
        name = s["name"] + (" (built-in)" if s["builtin"] else "")
        table.add_row(
            name,
            s["version"] or "",
            *(", ".join(s[k]) for k in ("domains", "backends", "updaters")),
        )
    Console().print(table)


@app.command("parse")
@user_errors
def parse_command(
    text: Annotated[
        str, typer.Argument(help="What the person said, e.g. 'Steer clear of the cone.'")
    ],
    scenario: Annotated[
        str,
        typer.Option(
            "--scenario", "-s", help="Scenario YAML (a path, or a built-in name like driving/c)."
        ),
    ],
    dphi: Annotated[
        list[str] | None,
        typer.Option(
            "--dphi",
            help="Feature change of the correction, NAME=VALUE; repeatable; others are 0.",
        ),
    ] = None,
    weights: Annotated[
        list[str] | None,
        typer.Option(
            "--weights", help="Current weight NAME=VALUE; repeatable; default: the initial weights."
        ),
    ] = None,
    backend: Annotated[
        str | None, typer.Option("--backend", "-b", help="Language backend (default: scenario's).")
    ] = None,
    model: Annotated[
        str | None, typer.Option("--model", help="Model name for the backend.")
    ] = None,
    api_base: Annotated[
        str | None, typer.Option("--api-base", help="Server URL for the backend.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Interpret one utterance in a correction's context and show each rule's Δθ."""
    from qlap_cli.explain import PARSE_METHODS, explain
    from qlap_cli.interpreter import Interpreter

    scn = assemble.scenario(scenario)
    names = scn.feature_names
    changes = parse_assignments(dphi or [], names, "--dphi")
    current = parse_assignments(weights or [], names, "--weights")
    dphi_vec = np.array([changes.get(n, 0.0) for n in names])
    theta = np.array([current.get(n, w) for n, w in zip(names, scn.initial_weights, strict=True)])
    lm = assemble.backend(scn, backend, model=model, api_base=api_base)
    interpreter = Interpreter(lm, scn.features, scn.environment)
    registry = plugins.updaters()
    updaters = {n: registry.get(n).load() for n in PARSE_METHODS if n in registry}
    report = explain(scn, interpreter, updaters, text, dphi_vec, theta)
    if as_json:
        echo_json(report)
    else:
        _print_parse(report)


def _print_parse(report: dict[str, Any]) -> None:
    from rich.console import Console
    from rich.table import Table

    backend = report["backend"]["backend"]
    table = Table(title=f"“{report['utterance']}” — {report['scenario']}, backend {backend}")
    columns = ["feature", "ΔΦ", "gate", "conf", "μ", "μ capped", "w_φ", "w_μ"]
    methods = list(report["delta"])
    for column in columns + [f"Δθ {m}" for m in methods]:
        table.add_column(column, justify="left" if column == "feature" else "right")
    for name in report["features"]:
        row = [name] + [
            f"{report[key][name]:+.3f}"
            for key in ("dphi", "gate", "confidence", "mu", "mu_capped", "w_phi", "w_mu")
        ]
        row += [f"{report['delta'][m][name]:+.3f}" for m in methods]
        table.add_row(*row)
    console = Console()
    console.print(table)
    reason = report["trace"].get("attention", {}).get("reason")
    if reason:
        console.print(f"[dim]attention: {reason}[/dim]")


def main() -> None:
    """Console-script entry point."""
    app(prog_name="qlap")


# Third-party plugins may add commands; loading them here keeps `qlap --help` complete.
try:
    plugins.load_plugins()
    plugins.pm.hook.register_commands(app=app)
except (QlapError, pluggy.PluginValidationError) as _err:
    typer.echo(f"error: {_err}", err=True)
    sys.exit(1)
