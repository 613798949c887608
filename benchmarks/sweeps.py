"""What the table-writing benchmarks share: run a `qlap compare`, read it back, pick rates."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from readme_tables import mean_ci, mean_sem

from qlap_cli.sweep.results import RESULTS, read_results

#: Where summary.json keeps each metric's standard error.
SEM = {"nmse": "sem", "replay_regret": "replay_regret_sem"}
DIGITS = {"nmse": 4, "replay_regret": 1, "replay_regret_direction": 1}


@dataclass
class Sweep:
    summary: dict[str, Any]
    rows: list[dict[str, Any]]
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

    def interval(self, scenario: str, method: str, overrides: str, metric: str) -> str:
        """A cell's ``metric`` as ``mean [95 % CI] n distinct`` (``—`` if it did not run)."""
        return cell_interval(self.cell(scenario, method, overrides), metric)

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


def cell_interval(cell: dict[str, Any] | None, metric: str) -> str:
    """``cell``'s ``metric``, its bootstrap interval and effective n, as the tables show them."""
    if cell is None:
        return "—"
    prefix = "" if metric == "nmse" else f"{metric}_"
    return mean_ci(cell[metric], cell[f"{prefix}ci"], cell[f"{prefix}n_effective"], DIGITS[metric])


#: The ``compare`` options that ``report`` takes too: how the tables are tuned and paired.
REPORT_OPTIONS = ("--tune-by", "--tune-on", "--against")


def run_compare(args: list[str], out: Path, *, report_only: bool = False) -> Sweep:
    """``qlap compare ARGS --out OUT --json`` (resuming whatever OUT already holds), or with
    ``report_only`` ``qlap report OUT --json`` with ARGS' table options (the rows OUT holds,
    nothing run)."""
    cmd = [sys.executable, "-m", "qlap_cli", "compare", *args, "--out", str(out), "--json"]
    if report_only:
        pairs = zip(args, args[1:], strict=False)
        kept = [x for option, value in pairs if option in REPORT_OPTIONS for x in (option, value)]
        cmd = [sys.executable, "-m", "qlap_cli", "report", str(out), *kept, "--json"]
    started = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - started
    if done.returncode != 0:
        sys.exit(f"compare failed:\n{done.stderr[-2000:]}")
    # read_results: numbers parsed, and a rerun's row in place of the one it replaced.
    rows = read_results(out / RESULTS)
    ran = next((line for line in done.stderr.splitlines() if " run, " in line), "report only")
    return Sweep(json.loads(done.stdout), rows, wall, ran.split("→")[0].strip())


def rate(overrides: str) -> str:
    """``learning.lr.phri=2`` → ``2``."""
    return overrides.partition("=")[2]
