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

from qlap_cli import plugins
from qlap_cli.cli import compare, listing, parse, run
from qlap_cli.cli.common import app
from qlap_cli.entry import interrupt_once
from qlap_cli.errors import QlapError
from qlap_cli.keys import keys_app

for _name, _command in (
    ("plugins", listing.plugins_command),
    ("scenarios", listing.scenarios_command),
    ("parse", parse.parse_command),
    ("run", run.run_command),
    ("compare", compare.compare_command),
    ("report", compare.report_command),
):
    app.command(_name)(_command)
app.add_typer(keys_app, name="keys")

__all__ = ["app", "main"]


def main() -> None:
    """Console-script entry point."""
    # qlap's matrices are tiny and sweeps run one process per core: a second BLAS thread
    # never helps, and when the cores are shared scipy's L-BFGS-B (planner.optimizer: lbfgs)
    # ran 4-15x slower waiting on it. Libraries loaded from here on (scipy's BLAS) and the
    # processes started for a sweep read this; an explicit setting wins.
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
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


# Third-party plugins may add commands; loading them here keeps `qlap --help` complete. A
# broken plugin is skipped with a warning; only a bad QLAP_LOAD_PLUGINS stops here.
try:
    plugins.load_plugins()
    plugins.add_commands(app)
except QlapError as _err:
    typer.echo(f"error: {_err}", err=True)
    sys.exit(1)
