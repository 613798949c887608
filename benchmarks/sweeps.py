"""What the table-writing benchmarks share: run a `qlap compare`, read it back, pick rates."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from readme_tables import mean_sem

#: Where summary.json keeps each metric's standard error.
SEM = {"nmse": "sem", "replay_regret": "replay_regret_sem"}
DIGITS = {"nmse": 4, "replay_regret": 1}


@dataclass
class Sweep:
    summary: dict[str, Any]
    rows: list[dict[str, str]]
    wall_s: float
    ran: str  # compare's own "N episodes run, M already done" line

    def cell(self, scenario: str, method: str, overrides: str = "") -> dict[str, Any] | None:
        for c in self.summary["by_scenario"]:
            if (c["scenario"], c["method"], c["overrides"]) == (scenario, method, overrides):
                return c
        return None

    def shown(self, scenario: str, method: str, overrides: str, metric: str) -> str:
        """A cell's ``metric`` as ``mean ± SEM`` (``—`` if it did not run)."""
        c = self.cell(scenario, method, overrides)
        if c is None:
            return "—"
        return mean_sem(c[metric], c[SEM[metric]], DIGITS[metric])

    def best(self, scenario: str, method: str, metric: str, skip: tuple[str, ...] = ()):
        """The ``overrides`` of ``method``'s lowest ``metric`` in ``scenario``, ``skip`` aside."""
        cells = [
            c
            for c in self.summary["by_scenario"]
            if c["scenario"] == scenario
            and c["method"] == method
            and c["overrides"] not in skip
            and c[metric] is not None
        ]
        return min(cells, key=lambda c: c[metric])["overrides"]


def run_compare(args: list[str], out: Path, *, report_only: bool = False) -> Sweep:
    """``qlap compare ARGS --out OUT --json`` (resuming whatever OUT already holds), or with
    ``report_only`` ``qlap report OUT --json`` (the rows OUT holds, nothing run)."""
    cmd = [sys.executable, "-m", "qlap_cli", "compare", *args, "--out", str(out), "--json"]
    if report_only:
        cmd = [sys.executable, "-m", "qlap_cli", "report", str(out), "--json"]
    started = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - started
    if done.returncode != 0:
        sys.exit(f"compare failed:\n{done.stderr[-2000:]}")
    with open(out / "results.csv", newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    ran = next((line for line in done.stderr.splitlines() if " run, " in line), "report only")
    return Sweep(json.loads(done.stdout), rows, wall, ran.split("→")[0].strip())


def rate(overrides: str) -> str:
    """``learning.lr.phri=2`` → ``2``."""
    return overrides.partition("=")[2]
