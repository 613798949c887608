"""The ``qlap`` program's first code: Ctrl-C is answered from here on, before the command line
and its plugins are imported (seconds on a busy machine), with one line and exit 130."""

from __future__ import annotations

import signal
import sys

from qlap_cli.interrupts import interrupt_once


def main() -> None:
    """Console-script entry point: :func:`qlap_cli.cli.main`, Ctrl-C handled throughout."""
    signal.signal(signal.SIGINT, interrupt_once)
    try:
        from qlap_cli.cli import main as run
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        sys.exit(130)
    run()
