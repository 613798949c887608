"""Run the robosuite two-block sweeps (mock backend) with pHRI tuned and print their tables.

The three scenario files (two_block, two_block_uniform, two_block_long) × (pHRI at 6 rates
once per seed + masked, language-only, QuickLAP × 6 utterances) × 5 seeds, in one sweep;
every episode also replays its final weights without corrections. pHRI's rate 0 is the
untaught robot.

    python benchmarks/bench_robosuite_grid.py [--workers N] [--seeds 5] [--out DIR] [--docs]
                                              [--report-only]

``--out`` keeps the sweep (a rerun resumes it); ``--report-only`` rebuilds the tables from
the rows already there; ``--docs`` writes one table per scenario into docs/robosuite.md between its
markers (see readme_tables.py).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from readme_tables import ROOT, markdown_table, replace_table
from sweeps import Sweep, rate, run_compare

SCENARIOS = ("two_block", "two_block_uniform", "two_block_long")
METHODS = ("phri", "masked", "language-only", "quicklap")
PHRI_RATES = "0,0.25,0.5,1,2,4"
PAPER_RATE = "learning.lr.phri=1"  # the paper's α; the scenarios set no rate of their own
UNTAUGHT = "learning.lr.phri=0"
NAMES = {"masked": "Masked", "language-only": "Language-only", "quicklap": "QuickLAP"}
# §V-A (gpt-4o, mean over the 6 utterances): the authors' own layout and initial weights.
PAPER = {"phri": "0.1018", "masked": "0.1000", "language-only": "0.0427", "quicklap": "0.0444"}


def table(sweep: Sweep, scenario: str) -> str:
    """Rows: NMSE, replay regret, sign flips. Columns: the untaught robot, pHRI at the paper's
    rate and at its best rate for each metric, then the language rules at their defaults."""
    by_nmse = sweep.best(scenario, "phri", "nmse", skip=(UNTAUGHT,))
    by_replay = sweep.best(scenario, "phri", "replay_regret", skip=(UNTAUGHT,))
    columns = [
        ("untaught", "phri", UNTAUGHT),
        ("pHRI, rate 1", "phri", PAPER_RATE),
        (f"pHRI, rate {rate(by_nmse)} (best NMSE)", "phri", by_nmse),
        (f"pHRI, rate {rate(by_replay)} (best replay)", "phri", by_replay),
        *((NAMES[m], m, "") for m in METHODS[1:]),
    ]
    rows = []
    for label, metric in (("NMSE (sum form)", "nmse"), ("replay regret", "replay_regret")):
        rows.append([label, *(sweep.shown(scenario, m, o, metric) for _, m, o in columns)])
    flips = []
    for _, method, overrides in columns:
        c = sweep.cell(scenario, method, overrides)
        flips.append("—" if c is None or c["sign_flips"] is None else f"{c['sign_flips']:.2f}")
    rows.append(["sign flips (features)", *flips])
    if scenario == "two_block":
        rows.append(
            [
                "paper §V-A NMSE (its layout)",
                "",
                PAPER["phri"],
                "",
                "",
                *(PAPER[m] for m in METHODS[1:]),
            ]
        )
    return markdown_table(["", *(label for label, _, _ in columns)], rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--seeds", type=int, default=5, help="the authors' first N seeds")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "bench-robosuite")
    parser.add_argument("--scenarios", default=",".join(SCENARIOS))
    parser.add_argument(
        "--docs",
        "--readme",
        dest="docs",
        action="store_true",
        help="write the tables into docs/robosuite.md",
    )
    parser.add_argument("--report-only", action="store_true", help="tables from --out's rows")
    args = parser.parse_args()
    names = args.scenarios.split(",")
    compare = [
        *(str(ROOT / "scenarios" / "robosuite" / f"{n}.yaml") for n in names),
        *("--methods", ",".join(METHODS), "--utterances", "paper"),
        *("--seed-list", f"paper:{args.seeds}"),
        *("--backend", "mock", "--tune", f"phri:learning.lr.phri={PHRI_RATES}"),
        *(["--workers", str(args.workers)] if args.workers else []),
    ]
    sweep = run_compare(compare, args.out, report_only=args.report_only)
    print(f"{len(sweep.rows)} result rows in {sweep.wall_s:.1f} s ({sweep.ran})")
    for name in names:
        text = table(sweep, name)
        print(f"\n{name}\n{text}")
        if args.docs:
            replace_table(f"robosuite-{name}", text)


if __name__ == "__main__":
    main()
