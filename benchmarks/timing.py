"""Where an episode's time goes, without a profiler's distortion: chosen calls timed in place.

:class:`Stopwatch` replaces methods on live objects by timed wrappers and keeps each label's
*exclusive* wall time (a wrapped call inside another is subtracted from its parent), so
the parts add up to the episode. Shared by the ``bench_*`` scripts.
"""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any


class Stopwatch:
    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self._children = [0.0]  # per open call: time spent in wrapped calls inside it

    def wrap(self, obj: Any, name: str, label: str | Callable[..., str] | None = None) -> None:
        """Time ``obj.name`` from now on, under ``label`` (or ``label(*args, **kwargs)``)."""
        inner = getattr(obj, name)
        clock, children = time.perf_counter, self._children

        def timed(*args, **kwargs):
            children.append(0.0)
            start = clock()
            try:
                return inner(*args, **kwargs)
            finally:
                elapsed = clock() - start
                inside = children.pop()
                children[-1] += elapsed
                key = label(*args, **kwargs) if callable(label) else (label or name)
                self.seconds[key] += elapsed - inside
                self.calls[key] += 1

        setattr(obj, name, timed)

    def parts(self, wall: float, rest: str = "everything else") -> dict[str, float]:
        """Seconds per label, largest first, and what no label covers as ``rest``."""
        out = dict(sorted(self.seconds.items(), key=lambda kv: -kv[1]))
        out[rest] = wall - sum(self.seconds.values())
        return out

    def report(self, title: str, wall: float, rest: str = "everything else") -> None:
        """Print each label's share of ``wall``; what no label covers is ``rest``."""
        print(f"{title}: {wall * 1e3:.1f} ms")
        print(f"{'part':<34} {'ms':>8} {'share':>6} {'calls':>7} {'µs/call':>8}")
        for key, sec in self.parts(wall, rest).items():
            n = self.calls.get(key)
            per_call = f"{n:7d} {sec / n * 1e6:8.1f}" if n else ""
            print(f"{key:<34} {sec * 1e3:8.1f} {sec / wall:6.1%} {per_call}")
