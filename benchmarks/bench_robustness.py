"""Run the robustness suite: every built-in simulated person with the paper's user-study rules,
on the driving scenarios and on two_block (mock backend), time it, and print its tables.

    python benchmarks/bench_robustness.py [--seeds N] [--workers N] [--out DIR] [--docs]
                                          [--report-only]

Two sweeps, one per domain (their NMSE and regret scales differ, so they are never averaged
together), each the command docs/results.md shows:

    qlap compare SCENARIOS --methods phri,language-only,quicklap --utterances paper
        --human expert,noisy,late,brief,inconsistent,misleading,contradicting,indirect,silent
        --seeds N --backend mock --out DIR/<domain>

Each cell is the person's mean over the domain's scenarios and seeds, then in brackets the
change from the expert, paired by scenario and seed (± SEM over those pairs): each (scenario,
seed) is first averaged over its utterances (the paper's six for people who say them, the
person's own words otherwise). ``--out`` keeps the sweeps (a rerun resumes them);
``--report-only`` rebuilds the tables from the rows already there; ``--docs`` writes them
into docs/results.md between their markers (see readme_tables.py).
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np
from bench_compare import scenario_files
from readme_tables import ROOT, markdown_table, replace_table
from sweeps import Sweep, run_compare

from qlap_cli.sweep.summary import mean_sem as exact_mean_sem

HUMANS = (
    "expert",
    "noisy",
    "late",
    "brief",
    "inconsistent",
    "misleading",
    "contradicting",
    "indirect",
    "silent",
)
METHODS = ("phri", "language-only", "quicklap")
NAMES = {"phri": "pHRI", "language-only": "Language-only", "quicklap": "QuickLAP"}
DOMAINS = {
    "driving": scenario_files(),
    "two_block": [str(ROOT / "scenarios" / "robosuite" / "two_block.yaml")],
}
METRICS = {"nmse": ("NMSE", 4), "replay_regret": ("replay regret", 1)}


def per_episode(sweep: Sweep, metric: str) -> dict[tuple[str, str, str, str], float]:
    """(human, method, scenario, seed) → the metric averaged over that episode group's
    utterances (rules without language are reported under each utterance with one value)."""
    values: dict[tuple[str, str, str, str], list[float]] = defaultdict(list)
    for r in sweep.rows:
        if r["status"] == "ok" and r.get(metric) not in (None, ""):
            key = (r["human"], r["method"], r["scenario"], r["seed"])
            values[key].append(float(r[metric]))
    # Exact for the identical values of one episode reported under several utterances.
    return {k: exact_mean_sem(v)[0] for k, v in values.items()}


def cell(values: dict, human: str, method: str, metric: str) -> str:
    """``mean (Δ vs expert ± SEM)`` over the (scenario, seed) pairs both people ran."""
    digits = METRICS[metric][1]
    mine = {k[2:]: v for k, v in values.items() if k[:2] == (human, method)}
    if not mine:
        return "—"
    shown = f"{np.mean(list(mine.values())):.{digits}f}"
    if human == "expert":
        return shown
    expert = {k[2:]: v for k, v in values.items() if k[:2] == ("expert", method)}
    diffs = [mine[k] - expert[k] for k in mine if k in expert]
    if not diffs:
        return shown
    sem = float(np.std(diffs, ddof=1) / np.sqrt(len(diffs))) if len(diffs) > 1 else 0.0
    return f"{shown} ({np.mean(diffs):+.{digits}f} ± {sem:.{digits}f})"


def table(sweep: Sweep) -> str:
    header = ["human"] + [f"{NAMES[m]}, {METRICS[k][0]}" for k in METRICS for m in METHODS]
    per = {k: per_episode(sweep, k) for k in METRICS}
    body = [[f"`{h}`", *(cell(per[k], h, m, k) for k in METRICS for m in METHODS)] for h in HUMANS]
    return markdown_table(header, body)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=2, help="seeds per scenario (default 2)")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "robustness")
    parser.add_argument(
        "--docs",
        "--readme",
        dest="docs",
        action="store_true",
        help="write the tables into docs/results.md",
    )
    parser.add_argument("--report-only", action="store_true", help="tables from --out's rows")
    args = parser.parse_args()
    workers = ["--workers", str(args.workers)] if args.workers else []
    for domain, scenarios in DOMAINS.items():
        compare = [
            *scenarios,
            *("--methods", ",".join(METHODS), "--utterances", "paper"),
            *("--human", ",".join(HUMANS), "--seeds", str(args.seeds), "--backend", "mock"),
        ]
        sweep = run_compare([*compare, *workers], args.out / domain, report_only=args.report_only)
        print(f"{domain}: {len(sweep.rows)} result rows in {sweep.wall_s:.1f} s ({sweep.ran})")
        text = table(sweep)
        print(text, end="\n\n")
        if args.docs:
            replace_table(f"robustness-{domain}", text)


if __name__ == "__main__":
    main()
