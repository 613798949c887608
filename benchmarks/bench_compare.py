"""Time the paper's whole driving grid with the mock backend, then print its table.

4 scenarios × (pHRI once per seed + masked, language-only, QuickLAP, No-Context × 6
utterances) × the authors' 5 seeds (``--seed-list paper:5``) = 500 episodes, as one
``qlap compare`` command: process start-up, imports, workers and result files included.

    python benchmarks/bench_compare.py [--workers N] [--seeds N (the authors' first N)]
                                       [--executor ray] [--json]
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER = {  # appendix per-scenario table: pHRI, Masked dPhi, QuickLAP
    "C": (0.6923, 0.4783, 0.2071),
    "CP": (0.5941, 0.3034, 0.0761),
    "CPC-3": (0.4496, 0.4177, 0.3468),
    "CPC-4": (0.3189, 0.2876, 0.2058),
}


def run_grid(
    seeds: int = 5, workers: int | None = None, executor: str = "process"
) -> tuple[float, list[dict[str, str]], dict]:
    """Wall seconds of the grid, its result rows and its summary."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [
            sys.executable,
            "-m",
            "qlap_cli",
            "compare",
            *sorted(str(p) for p in (ROOT / "scenarios" / "driving").glob("*.yaml")),
            "--methods",
            "phri,masked,language-only,quicklap,no-context",
            "--utterances",
            "paper",
            "--seed-list",
            f"paper:{seeds}",
            "--backend",
            "mock",
            "--out",
            tmp,
            "--executor",
            executor,
            "--json",
        ]
        if workers:
            cmd += ["--workers", str(workers)]
        started = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - started
        if done.returncode != 0:
            sys.exit(f"compare failed:\n{done.stderr[-2000:]}")
        with (Path(tmp) / "results.csv").open(newline="") as handle:
            rows = list(csv.DictReader(handle))
    return wall, rows, json.loads(done.stdout)


def episode_seconds(rows: list[dict[str, str]]) -> float:
    """The episodes' own time (each episode once, though pHRI's rows repeat per utterance)."""
    seen = {}
    for r in rows:
        words = "" if r["method"] == "phri" else r["utterance"]
        seen[(r["scenario"], r["method"], r["seed"], words)] = float(r["wall_s"])
    return sum(seen.values())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--executor", choices=["process", "ray"], default="process")
    parser.add_argument("--json", action="store_true", help="Print the timings as JSON.")
    args = parser.parse_args()
    wall, rows, summary = run_grid(args.seeds, args.workers, args.executor)
    inside = episode_seconds(rows)
    if args.json:
        print(json.dumps({"wall": wall, "rows": len(rows), "episode_seconds": inside}))
        return
    print(f"full grid: {len(rows)} result rows in {wall:.1f} s ({inside:.1f} s inside episodes)")
    cells = {(c["scenario"], c["method"]): c for c in summary["by_scenario"]}
    methods = summary["methods"]
    print("| scenario | " + " | ".join(methods) + " | paper pHRI / Masked / QuickLAP |")
    print("|---" * (len(methods) + 2) + "|")
    for scenario in summary["scenarios"]:
        row = [
            f"{cells[(scenario, m)]['nmse']:.4f} ± {cells[(scenario, m)]['sem']:.4f}"
            for m in methods
        ]
        paper = " / ".join(f"{x:.4f}" for x in PAPER.get(scenario, ()))
        print(f"| {scenario} | " + " | ".join(row) + f" | {paper} |")


if __name__ == "__main__":
    main()
