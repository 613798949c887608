"""Progress bars on stderr for long commands (silent when stderr is not a terminal)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any


class EpisodeProgress:
    """A rich progress bar on stderr while an episode runs (silent when not a terminal)."""

    def __init__(self, total: int, label: str) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        console = Console(stderr=True)
        self.bar = Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            TextColumn("{task.completed}/{task.total} steps"),
            TimeElapsedColumn(),
            console=console,
            disable=not console.is_terminal,
            transient=True,
        )
        self.task = self.bar.add_task(label, total=total)

    def __enter__(self) -> Callable[[int], None]:
        self.bar.start()
        return lambda _step: self.bar.advance(self.task)

    def __exit__(self, *exc) -> None:
        self.bar.stop()


class SweepProgress:
    """Progress of a sweep on stderr: done/total, rate, ETA and a live failure count."""

    def __init__(self, total: int) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeRemainingColumn,
        )

        console = Console(stderr=True)
        self.failed = 0
        self.bar = Progress(
            TextColumn("episodes"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[rate]}"),
            TimeRemainingColumn(),
            TextColumn("[red]{task.fields[failed]} failed"),
            console=console,
            disable=not console.is_terminal,
        )
        self.task = self.bar.add_task("sweep", total=total, rate="", failed=0)
        self.started = None

    def __enter__(self) -> SweepProgress:
        self.started = time.perf_counter()
        self.ran = 0
        self.bar.start()
        return self

    def skip(self, skipped: int) -> None:
        self.bar.update(self.task, advance=skipped)

    def advance(self, job: Any, rows: list[dict[str, Any]]) -> None:
        self.failed += sum(r["status"] != "ok" for r in rows)
        self.ran += 1
        rate = self.ran / max(time.perf_counter() - self.started, 1e-9)
        self.bar.update(self.task, advance=1, failed=self.failed, rate=f"{rate:.1f} episodes/s")

    def __exit__(self, *exc) -> None:
        self.bar.stop()
