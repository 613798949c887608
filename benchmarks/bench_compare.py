"""Run the paper's driving grid (mock backend) with pHRI tuned, time it, and print its tables.

4 scenarios × (pHRI at 6 rates once per seed + masked, language-only, QuickLAP, No-Context
× 6 utterances) × the authors' 5 seeds; every episode also replays its final weights without
corrections (replay regret). pHRI's rate 0 is the untaught robot.

    python benchmarks/bench_compare.py [--workers N] [--seeds N] [--out DIR] [--docs]
                                       [--report-only]

``--out`` keeps the sweep (a rerun resumes it); ``--report-only`` rebuilds the tables from
the rows already there without running anything; ``--docs`` writes the tables into
docs/results.md between their markers (see readme_tables.py).
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np
from readme_tables import ROOT, markdown_table, replace_table
from sweeps import Sweep, rate, run_compare

PAPER = {  # appendix per-scenario table: pHRI, Masked dPhi, QuickLAP
    "C": (0.6923, 0.4783, 0.2071),
    "CP": (0.5941, 0.3034, 0.0761),
    "CPC-3": (0.4496, 0.4177, 0.3468),
    "CPC-4": (0.3189, 0.2876, 0.2058),
}
METHODS = ("phri", "masked", "language-only", "quicklap", "no-context")
PHRI_RATES = "0,0.25,0.5,1,2,4"
PAPER_RATE = "learning.lr.phri=0.5"  # the authors' code; the scenario files say so too
UNTAUGHT = "learning.lr.phri=0"
NAMES = {
    "masked": "Masked",
    "language-only": "Language-only",
    "quicklap": "QuickLAP",
    "no-context": "No-Context",
}


def tables(sweep: Sweep) -> tuple[str, str]:
    """(NMSE table, replay-regret table): the paper's columns plus pHRI at the rate that is
    best for that table's metric, and the untaught robot."""
    oracle = defaultdict(list)
    for r in sweep.rows:
        if r["status"] == "ok" and r["method"] == "phri" and r["overrides"] == UNTAUGHT:
            oracle[r["scenario"]].append(float(r["replay_oracle_return"]))
    header = [
        "scenario",
        "untaught",
        "pHRI, rate 0.5",
        "pHRI, best rate",
        *(NAMES[m] for m in METHODS[1:]),
    ]
    out = []
    for metric in ("nmse", "replay_regret"):
        body = []
        for scenario in sweep.summary["scenarios"]:
            tuned = sweep.best(scenario, "phri", metric, skip=(UNTAUGHT,))
            row = [
                scenario,
                sweep.shown(scenario, "phri", UNTAUGHT, metric).split(" ±")[0],
                sweep.shown(scenario, "phri", PAPER_RATE, metric),
                f"{sweep.shown(scenario, 'phri', tuned, metric)} (rate {rate(tuned)})",
                *(sweep.shown(scenario, m, "", metric) for m in METHODS[1:]),
            ]
            if metric == "nmse":
                row.append(" / ".join(f"{x:.4f}" for x in PAPER.get(scenario, ())))
            else:
                row.append(f"{np.mean(oracle[scenario]):.1f}")
            body.append(row)
        extra = "paper: pHRI / Masked / QuickLAP" if metric == "nmse" else "θ* replay return"
        out.append(markdown_table([*header, extra], body))
    return out[0], out[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--seeds", type=int, default=5, help="the authors' first N seeds")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "bench-driving")
    parser.add_argument(
        "--docs",
        "--readme",
        dest="docs",
        action="store_true",
        help="write the tables into docs/results.md",
    )
    parser.add_argument("--report-only", action="store_true", help="tables from --out's rows")
    args = parser.parse_args()
    compare = [
        *sorted(str(p) for p in (ROOT / "scenarios" / "driving").glob("*.yaml")),
        *("--methods", ",".join(METHODS), "--utterances", "paper"),
        *("--seed-list", f"paper:{args.seeds}"),
        *("--backend", "mock", "--tune", f"phri:learning.lr.phri={PHRI_RATES}"),
    ]
    workers = ["--workers", str(args.workers)] if args.workers else []
    sweep = run_compare([*compare, *workers], args.out, report_only=args.report_only)
    print(f"{len(sweep.rows)} result rows in {sweep.wall_s:.1f} s ({sweep.ran})")
    nmse, replay = tables(sweep)
    print(nmse, replay, sep="\n\n")
    if args.docs:
        replace_table("driving-nmse", nmse)
        replace_table("driving-replay", replay)


if __name__ == "__main__":
    main()
