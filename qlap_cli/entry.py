"""The ``qlap`` program's first code: Ctrl-C is answered from here on, before the command line
and its plugins are imported (seconds on a busy machine), with one line and exit 130."""

from __future__ import annotations

import signal

from qlap_cli import interrupts


def main() -> None:
    """Console-script entry point: :func:`qlap_cli.cli.main`, Ctrl-C handled throughout."""
    signal.signal(signal.SIGINT, interrupts.interrupt_once)
    try:
        from qlap_cli.cli import main as run

        run()
    except SystemExit as done:
        if interrupts.interrupted() and done.code == 130:
            interrupts.exit_after_interrupt()
        if interrupts.interrupted() and done.code not in (0, None):
            interrupts.exit_interrupted()
        raise
    except BaseException:
        # After a Ctrl-C, whatever surfaces here (an ImportError an extension made of the
        # KeyboardInterrupt, a library's state left half-changed) is the interrupt itself.
        if interrupts.interrupted():
            interrupts.exit_interrupted()
        raise
