"""How the ``qlap`` program answers Ctrl-C: once (shared by its entry point and its commands)."""

from __future__ import annotations

import signal


def interrupt_once(signum: int, frame: object) -> None:
    """Ctrl-C: one KeyboardInterrupt, after which further Ctrl-Cs are ignored, so a burst of
    them cannot strike again inside the cleanup the first one started (stopping workers,
    closing files, a lock half released) and turn exit 130 into a traceback."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    raise KeyboardInterrupt
