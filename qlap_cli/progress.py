"""Progress bars on stderr for long commands (silent when stderr is not a terminal).

Labels may hold a scenario's name: they are printed literally (see :mod:`qlap_cli.terminal`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any


class EpisodeProgress:
    """A rich progress bar on stderr while an episode runs (silent when not a terminal)."""

    def __init__(self, total: int, label: str) -> None:
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        from qlap_cli.terminal import SafeConsole, inert

        console = SafeConsole(stderr=True)
        self.bar = Progress(
            TextColumn("{task.description}", markup=False),
            BarColumn(),
            TextColumn("{task.completed}/{task.total} steps"),
            TimeElapsedColumn(),
            console=console,
            disable=not console.is_terminal,
            transient=True,
        )
        self.task = self.bar.add_task(inert(label, 60), total=total)

    def __enter__(self) -> Callable[[int], None]:
        self.bar.start()
        return lambda _step: self.bar.advance(self.task)

    def __exit__(self, *exc) -> None:
        self.bar.stop()


class SweepProgress:
    """Progress of a sweep on stderr: done/total, rate, ETA and live degraded/failed counts;
    with a language model, the requests it answered and their rate (a slow local model's
    episodes take minutes, so calls per minute is the number that moves)."""

    def __init__(self, total: int) -> None:
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeRemainingColumn,
        )

        from qlap_cli.terminal import SafeConsole

        console = SafeConsole(stderr=True)
        self.failed = self.degraded = self.calls = 0
        self.bar = Progress(
            TextColumn("episodes"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[rate]}"),
            TimeRemainingColumn(),
            TextColumn("{task.fields[degraded]} degraded", style="yellow"),
            TextColumn("{task.fields[failed]} failed", style="red"),
            console=console,
            disable=not console.is_terminal,
        )
        self.task = self.bar.add_task("sweep", total=total, rate="", degraded=0, failed=0)
        self.started = None

    def __enter__(self) -> SweepProgress:
        self.started = time.perf_counter()
        self.ran = 0
        self.bar.start()
        return self

    def skip(self, skipped: int) -> None:
        self.bar.update(self.task, advance=skipped)

    def advance(self, job: Any, rows: list[dict[str, Any]]) -> None:
        self.degraded += sum(r["status"] == "degraded" for r in rows)
        self.failed += sum(r["status"] == "failed" for r in rows)
        self.calls += sum(int(r.get("model_calls") or 0) for r in rows)
        self.ran += 1
        self.bar.update(
            self.task,
            advance=1,
            degraded=self.degraded,
            failed=self.failed,
            rate=self.rate(time.perf_counter() - self.started),
        )

    def rate(self, elapsed: float) -> str:
        """Episodes per second, or per minute with the model calls when a model was called."""
        elapsed = max(elapsed, 1e-9)
        if not self.calls:
            return f"{self.ran / elapsed:.1f} episodes/s"
        per_minute = 60 * self.calls / elapsed
        return f"{self.calls} model calls, {per_minute:.1f} calls/min"

    def __exit__(self, *exc) -> None:
        self.bar.stop()
