"""The ``qlap`` program's first code: Ctrl-C is answered from here on, before the command line
and its plugins are imported (seconds on a busy machine), with one line and exit 130."""

from __future__ import annotations

import signal
import sys


def interrupt_once(signum: int, frame: object) -> None:
    """Ctrl-C: one KeyboardInterrupt, after which further Ctrl-Cs are ignored, so a burst of
    them cannot strike again inside the cleanup the first one started (stopping workers,
    closing files, a lock half released) and turn exit 130 into a traceback."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    raise KeyboardInterrupt


def main() -> None:
    """Console-script entry point: :func:`qlap_cli.cli.main`, Ctrl-C handled throughout."""
    signal.signal(signal.SIGINT, interrupt_once)
    try:
        from qlap_cli.cli import main as run
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        sys.exit(130)
    run()
