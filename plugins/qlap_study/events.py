"""The append-only event log of a session (``events.jsonl``): one JSON object per line,
written and flushed the moment something happens, so a crash, Ctrl-C or ``kill -9`` loses at
most the line being written.

Every line has ``time`` (ISO 8601, UTC, milliseconds), ``mono`` (seconds on the monotonic
clock, for intervals), ``step`` (the episode step, ``null`` outside an episode) and
``event``: ``start``, ``control`` (the person's control at a step, and the device's raw
axes), ``takeover``, ``release``, ``words``, ``language`` (one backend call: stage, reply or
error, seconds), ``interpretation``, ``update``, ``screen``, ``key``, ``answer`` (a
questionnaire item with its response time), ``resumed``, ``aborted`` and ``finished``.
Reading tolerates a torn last line (the process died while writing it).
"""

from __future__ import annotations

import json
import os
import signal
import time
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from qlap_cli.serialize import jsonable

EVENTS = "events.jsonl"
ABORTED_PREFIX = "aborted-"


def iso_now() -> str:
    """Now as ISO 8601 in UTC with milliseconds (what every data file carries)."""
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


class EventLog:
    """Appends events to ``path`` (``None``: nowhere, for callers that keep no folder)."""

    def __init__(self, path: Path | None, **context: Any) -> None:
        self.path = path
        self.context = context  # fields every line carries (e.g. the study stage)
        self._file = None
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            self._file = path.open("a", encoding="utf-8")

    def write(self, event: str, step: int | None = None, **fields: Any) -> dict[str, Any]:
        line = {"time": iso_now(), "mono": round(time.monotonic(), 4), "step": step,
                "event": event, **self.context, **fields}  # fmt: skip
        if self._file is not None:
            self._file.write(json.dumps(jsonable(line), ensure_ascii=False) + "\n")
            self._file.flush()
        return line

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def read_events(path: Path) -> list[dict[str, Any]]:
    """The events of ``path`` in order; a torn or unreadable line (the last one, after a
    crash) is skipped."""
    out = []
    for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
        try:
            item = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(item, dict) and isinstance(item.get("event"), str):
            out.append(item)
    return out


def keep_aborted(folder: Path) -> Path | None:
    """Move an unfinished attempt's ``events.jsonl`` aside to ``aborted-N.events.jsonl``
    (never written over), so the next attempt starts its own log; returns the kept path."""
    live = folder / EVENTS
    if not live.is_file():
        return None
    number = len(aborted_attempts(folder)) + 1
    kept = folder / f"{ABORTED_PREFIX}{number}.{EVENTS}"
    live.replace(kept)
    return kept


def aborted_attempts(folder: Path) -> list[Path]:
    """The kept aborted attempts of a session folder, oldest first."""

    def number(path: Path) -> int:
        digits = path.name.removeprefix(ABORTED_PREFIX).split(".")[0]
        return int(digits) if digits.isdigit() else 0

    return sorted(folder.glob(f"{ABORTED_PREFIX}*.{EVENTS}"), key=number)


class Terminated(KeyboardInterrupt):
    """SIGTERM, handled exactly as Ctrl-C: the session so far is kept and marked aborted."""


@contextmanager
def interrupts_as_keyboard() -> Iterator[None]:
    """While a session runs, SIGTERM raises :class:`Terminated` (a ``KeyboardInterrupt``),
    so Ctrl-C and ``kill`` take the same path: log ``aborted``, keep the attempt, exit 130."""

    def terminated(signum: int, frame: Any) -> None:
        raise Terminated("SIGTERM")

    # SDL would otherwise turn SIGINT/SIGTERM into a window-close event (the session would
    # then finish as if the person pressed Esc and be saved as complete).
    os.environ["SDL_NO_SIGNAL_HANDLERS"] = "1"
    try:
        previous = signal.signal(signal.SIGTERM, terminated)
    except ValueError:  # not the main thread (e.g. a test runner's worker): leave it be
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
