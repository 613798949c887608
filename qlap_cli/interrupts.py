"""How the ``qlap`` program answers Ctrl-C (shared by its entry point and its commands).

The first Ctrl-C raises one KeyboardInterrupt, which the commands turn into "keep what is done,
say so in one line, exit 130". Python delivers it wherever the main thread happens to be,
including inside libraries that swallow it (a compiler callback) or turn it into another error
(an extension module's import), so the entry point treats any error after a Ctrl-C as the
interrupt, and a later Ctrl-C ends the process at once in case the first one was lost.
"""

from __future__ import annotations

import os
import sys
import time
from typing import Any

#: Ctrl-Cs this soon after the first are one burst (a held key, a keyboard's repeat): ignored,
#: so they cannot strike inside the cleanup the first one started.
BURST_S = 1.0


class _Presses:
    first_at: float | None = None


def interrupt_once(signum: int, frame: object) -> None:
    """The SIGINT handler: interrupt once; ignore a burst; stop at once when pressed again."""
    now = time.monotonic()
    if _Presses.first_at is None:
        _Presses.first_at = now
        sys.unraisablehook = _quiet_unraisable
        raise KeyboardInterrupt
    if now - _Presses.first_at >= BURST_S:
        exit_interrupted()


def interrupted() -> bool:
    """Whether Ctrl-C has been pressed in this process."""
    return _Presses.first_at is not None


def exit_interrupted() -> None:
    """One ``interrupted`` line and exit 130 now.

    ``os._exit``, because a KeyboardInterrupt that passed through C code can leave CPython
    resolved to end the process by SIGINT instead of the status it was given."""
    sys.stderr.write("interrupted\n")
    _flush()
    os._exit(130)


def exit_after_interrupt() -> None:
    """Exit 130 once a command has answered its Ctrl-C (its line already printed)."""
    _flush()
    os._exit(130)


def _flush() -> None:
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe: nothing more can be said
            pass


def _quiet_unraisable(unraisable: Any) -> None:
    # "Exception ignored in …" reports of the KeyboardInterrupt itself, raised inside a
    # callback or finaliser, are the interrupt already being answered.
    if not isinstance(unraisable.exc_value, KeyboardInterrupt):
        sys.__unraisablehook__(unraisable)
