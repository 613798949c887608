"""The ``qlap`` command line. Commands stay thin: they parse flags, call the library, print.

One module per command group; the commands are added to :data:`app` here, in the order
``qlap --help`` lists them.
"""

from __future__ import annotations

import gc
import os
import signal
import sys

import typer

from qlap_cli.cli.common import LazyCommand, OneLineErrors, app
from qlap_cli.cli.keys import keys_app
from qlap_cli.interrupts import interrupt_once

#: qlap's own commands, imported when run (the summaries are what `qlap --help` lists).
OneLineErrors.lazy = {
    "plugins": LazyCommand(
        "qlap_cli.cli.listing:plugins_command",
        "List installed plugins (distribution, version, description) and every domain, "
        "backend, rule, human model and scenario they registered. A plugin that was skipped "
        "says why.",
    ),
    "scenarios": LazyCommand(
        "qlap_cli.cli.listing:scenarios_command",
        "List the registered scenarios (qlap's and plugins'): their short names, domains, "
        "features and utterances. Every command accepts the short name.",
    ),
    "parse": LazyCommand(
        "qlap_cli.cli.parse:parse_command",
        "Interpret one utterance in a correction's context and show each rule's Δθ.",
    ),
    "run": LazyCommand(
        "qlap_cli.cli.run:run_command",
        "Run one closed-loop episode: the robot drives, the simulated human corrects and "
        "speaks, the chosen rule learns.",
    ),
    "compare": LazyCommand(
        "qlap_cli.cli.compare:compare_command",
        "Run every (scenario, method, human, setting, utterance, seed) episode; resume where "
        "a run stopped.",
    ),
    "report": LazyCommand(
        "qlap_cli.cli.compare:report_command",
        "Re-print a sweep's tables and redraw its figures from results.csv (finished or not); "
        "for folders of `qlap run --out` or `qlap play --out` results, their tables over them.",
    ),
}
app.add_typer(keys_app, name="keys")


def _plugin_commands() -> dict[str, typer.core.TyperCommand]:
    """The commands plugins add (``register_commands``): loaded on first need, so importing
    this module or `qlap --help` of a qlap command loads no plugin. A broken plugin is skipped
    with a warning; a bad QLAP_LOAD_PLUGINS is a QlapError."""
    from qlap_cli import plugins

    plugins.load_plugins()
    extra = typer.Typer()
    plugins.add_commands(extra)
    if not extra.registered_commands and not extra.registered_groups:
        return {}
    return dict(typer.main.get_group(extra).commands)


OneLineErrors.plugin_commands = staticmethod(_plugin_commands)

__all__ = ["app", "main"]


def main() -> None:
    """Console-script entry point."""
    # qlap's matrices are tiny and sweeps run one process per core: a second BLAS thread
    # never helps, and when the cores are shared scipy's L-BFGS-B (planner.optimizer: lbfgs)
    # ran 4-15x slower waiting on it. Libraries loaded from here on (scipy's BLAS) and the
    # processes started for a sweep read this; an explicit setting wins.
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    # qlap_cli.entry installed it already, and a Ctrl-C during the imports may have set it
    # to "ignore" since: installing it again would let a second Ctrl-C strike the cleanup.
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, interrupt_once)
    try:
        app(prog_name="qlap")
    except KeyboardInterrupt:  # before a command began (typer building its options)
        typer.echo("interrupted", err=True)
        sys.exit(130)
    finally:
        # litellm's object graph takes seconds to garbage-collect at interpreter exit (even
        # after Ctrl-C); frozen objects are skipped, and the process is ending anyway.
        gc.freeze()
