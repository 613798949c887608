"""Run the paper's driving grid and a leak-free tuned grid (mock backend); print their tables.

The paper's grid: 4 scenarios × (pHRI at the authors' rate 0.5 and at rate 0, the untaught
robot, once per seed + masked, language-only, QuickLAP, No-Context × 6 utterances) × the
authors' 5 seeds. The tuned grid: pHRI at six rates and QuickLAP at six α (the same budget),
each scenario's setting chosen by the lowest mean NMSE over the *other three* scenarios
(``--tune-on scenarios``) and reported on its own rows only. Every episode also replays its
final weights without corrections (replay regret).

    python benchmarks/bench_compare.py [--workers N] [--seeds N] [--out DIR] [--docs]
                                       [--report-only]

``--out`` keeps the sweeps (``DIR`` and ``DIR-tuned``; a rerun resumes them);
``--report-only`` rebuilds the tables from the rows already there without running anything;
``--docs`` writes the tables into docs/results.md between their markers (readme_tables.py).
Every cell is mean [95 % bootstrap CI] and n, the distinct outcomes the interval rests on.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
from readme_tables import ROOT, markdown_table, replace_table
from sweeps import Sweep, run_compare

from qlap_cli.sweep import stats, summary

PAPER = {  # appendix per-scenario table: pHRI, Masked dPhi, QuickLAP
    "C": (0.6923, 0.4783, 0.2071),
    "CP": (0.5941, 0.3034, 0.0761),
    "CPC-3": (0.4496, 0.4177, 0.3468),
    "CPC-4": (0.3189, 0.2876, 0.2058),
}
METHODS = ("phri", "masked", "language-only", "quicklap", "no-context")
PAPER_RATE = "learning.lr.phri=0.5"  # the authors' code; the scenario files say so too
UNTAUGHT = "learning.lr.phri=0"
#: The tuned grid's candidates: six settings for each rule.
TUNED_PHRI_RATES = "0.25,0.5,1,2,4,8"
TUNED_QUICKLAP_ALPHAS = "0.25,0.5,1,2,4,8"
NAMES = {
    "masked": "Masked",
    "language-only": "Language-only",
    "quicklap": "QuickLAP",
    "no-context": "No-Context",
}
MEASURES = {"nmse": "NMSE", "replay_regret_direction": "replay regret (direction at ‖θ*‖)"}


def scenario_files() -> list[str]:
    return sorted(str(p) for p in (ROOT / "scenarios" / "driving").glob("*.yaml"))


def paper_grid(seeds: int) -> list[str]:
    """``qlap compare`` arguments of the paper's grid (the authors' first ``seeds`` seeds)."""
    return [
        *scenario_files(),
        *("--methods", ",".join(METHODS), "--utterances", "paper"),
        *("--seed-list", f"paper:{seeds}", "--backend", "mock"),
        *("--tune", "phri:learning.lr.phri=0,0.5"),
    ]


def tuned_grid(seeds: int) -> list[str]:
    """``qlap compare`` arguments of the tuned grid: pHRI's rate and QuickLAP's α, each
    chosen per scenario on the other scenarios."""
    return [
        *scenario_files(),
        *("--methods", "phri,quicklap", "--utterances", "paper"),
        *("--seed-list", f"paper:{seeds}", "--backend", "mock"),
        *("--tune", f"phri:learning.lr.phri={TUNED_PHRI_RATES}"),
        *("--tune", f"quicklap:learning.alpha={TUNED_QUICKLAP_ALPHAS}"),
        *("--tune-on", "scenarios", "--tune-by", "nmse"),
    ]


def paper_tables(sweep: Sweep) -> tuple[str, str]:
    """(NMSE table, replay-regret table) at the paper's settings, with the untaught robot."""
    oracle = defaultdict(list)
    for r in sweep.rows:
        if r["status"] == "ok" and r["method"] == "phri" and r["overrides"] == UNTAUGHT:
            oracle[r["scenario"]].append(float(r["replay_oracle_return"]))
    header = ["scenario", "untaught", "pHRI, rate 0.5", *(NAMES[m] for m in METHODS[1:])]
    out = []
    for metric in MEASURES:
        body = []
        for scenario in sweep.summary["scenarios"]:
            untaught = sweep.cell(scenario, "phri", UNTAUGHT)
            digits = 4 if metric == "nmse" else 1
            row = [
                scenario,
                "—" if untaught is None else f"{untaught[metric]:.{digits}f}",
                sweep.interval(scenario, "phri", PAPER_RATE, metric),
                *(sweep.interval(scenario, m, "", metric) for m in METHODS[1:]),
            ]
            if metric == "nmse":
                row.append(" / ".join(f"{x:.4f}" for x in PAPER.get(scenario, ())))
            else:
                row.append(f"{np.mean(oracle[scenario]):.1f}")
            body.append(row)
        extra = "paper: pHRI / Masked / QuickLAP" if metric == "nmse" else "θ* replay return"
        out.append(markdown_table([*header, extra], body))
    return out[0], out[1]


def tuned_choice(sweep: Sweep, scenario: str, method: str) -> dict[str, Any]:
    """The held-out choice of ``method``'s setting for ``scenario`` (from summary.json)."""
    return next(
        c
        for c in sweep.summary["tuning"]
        if (c["scenario"], c["method"], c["human"]) == (scenario, method, "expert")
    )


def tuned_rows(sweep: Sweep) -> list[dict[str, Any]]:
    """Each rule's rows at its chosen setting in each scenario, the setting dropped from the
    label, so a rule's tuned rows match the other's unit by unit."""
    chosen = {
        (c["scenario"], c["method"]): c["overrides"]
        for c in sweep.summary["tuning"]
        if c["human"] == "expert"
    }
    return [
        {**r, "overrides": ""}
        for r in sweep.rows
        if chosen.get((r["scenario"], r["method"])) == r["overrides"]
    ]


def tuned_comparison(sweep: Sweep) -> dict[tuple[str, str], stats.Paired]:
    """(scope, metric) → QuickLAP − pHRI at their held-out settings, paired by unit."""
    units = summary.matched_units(tuned_rows(sweep))
    scenarios = list(sweep.summary["scenarios"])
    scopes = [*((s, [s]) for s in scenarios), (summary.ALL_SCENARIOS, scenarios)]
    return {
        (scope, metric): summary.compare_labels(units, "quicklap", "phri", metric, members)
        for metric in MEASURES
        for scope, members in scopes
    }


def _paired_cell(result: stats.Paired, digits: int) -> str:
    ci = (
        "no interval"
        if result.ci is None
        else (f"[{result.ci[0]:+.{digits}f}, {result.ci[1]:+.{digits}f}]")
    )
    return f"{result.diff:+.{digits}f} {ci} n {result.n_effective}: {result.verdict}"


def chosen(overrides: str, candidates: str) -> str:
    """The chosen value, flagged when it is the largest or smallest candidate (the best may
    lie beyond the range searched)."""
    value = overrides.partition("=")[2]
    numbers = [float(c) for c in candidates.split(",")]
    edge = float(value) in (min(numbers), max(numbers))
    return f"{value} (edge of {candidates})" if edge else value


def tuned_table(sweep: Sweep) -> str:
    """Per scenario and measure: each rule's held-out setting, its cell, and the paired
    difference with its verdict (computed, as every verdict here)."""
    compared = tuned_comparison(sweep)
    header = [
        "scenario",
        "measure",
        "pHRI rate (chosen on the others)",
        "pHRI",
        "QuickLAP α (chosen on the others)",
        "QuickLAP",
        "QuickLAP − pHRI [95 % CI] n: verdict",
    ]
    body = []
    for metric, measure in MEASURES.items():
        digits = 4 if metric == "nmse" else 1
        for scenario in sweep.summary["scenarios"]:
            phri = tuned_choice(sweep, scenario, "phri")
            quicklap = tuned_choice(sweep, scenario, "quicklap")
            body.append(
                [
                    scenario,
                    measure,
                    chosen(phri["overrides"], TUNED_PHRI_RATES),
                    sweep.interval(scenario, "phri", phri["overrides"], metric),
                    chosen(quicklap["overrides"], TUNED_QUICKLAP_ALPHAS),
                    sweep.interval(scenario, "quicklap", quicklap["overrides"], metric),
                    _paired_cell(compared[(scenario, metric)], digits),
                ]
            )
        body.append(
            [
                "all four",
                measure,
                "",
                "",
                "",
                "",
                _paired_cell(compared[(summary.ALL_SCENARIOS, metric)], digits),
            ]
        )
    return markdown_table(header, body)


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
    workers = ["--workers", str(args.workers)] if args.workers else []
    paper = run_compare([*paper_grid(args.seeds), *workers], args.out, report_only=args.report_only)
    print(f"paper grid: {len(paper.rows)} result rows in {paper.wall_s:.1f} s ({paper.ran})")
    tuned = run_compare(
        [*tuned_grid(args.seeds), *workers],
        args.out.with_name(f"{args.out.name}-tuned"),
        report_only=args.report_only,
    )
    print(f"tuned grid: {len(tuned.rows)} result rows in {tuned.wall_s:.1f} s ({tuned.ran})")
    print(tuned.summary["tune_on"]["description"])
    nmse, replay = paper_tables(paper)
    fair = tuned_table(tuned)
    print(nmse, replay, fair, sep="\n\n")
    if args.docs:
        replace_table("driving-nmse", nmse)
        replace_table("driving-replay", replay)
        replace_table("driving-tuned", fair)


if __name__ == "__main__":
    main()
