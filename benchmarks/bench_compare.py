"""Time the paper's whole driving grid with the mock backend, then print its table.

4 scenarios × (pHRI once per seed + masked, language-only, QuickLAP, No-Context × 6
utterances) × the authors' 5 seeds (``--seed-list paper``) = 500 episodes.
Usage: python benchmarks/bench_compare.py [--workers N] [--seeds N (the authors' first N)]
"""

from __future__ import annotations

import argparse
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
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
            f"paper:{args.seeds}",
            "--backend",
            "mock",
            "--out",
            tmp,
            "--json",
        ]
        if args.workers:
            cmd += ["--workers", str(args.workers)]
        started = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - started
        if done.returncode != 0:
            sys.exit(f"compare failed:\n{done.stderr[-2000:]}")
        summary = json.loads(done.stdout)
        lines = (Path(tmp) / "results.csv").read_text().count("\n") - 1
    print(f"full grid: {lines} result rows in {wall:.1f} s")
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
