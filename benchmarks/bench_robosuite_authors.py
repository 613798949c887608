"""The authors' robosuite experiment reproduced: pHRI's NMSE per paper seed beside theirs, and
the seconds per episode beside their 71.5 s.

    python benchmarks/bench_robosuite_authors.py [--seeds 5] [--docs] [--json]

Runs pHRI (rate 0.5, their simulated human) on the paper's seeds in this process, as
``qlap compare robosuite/two_block_authors --methods phri --seed-list paper`` does, once with
the authors' defect (``simulation.ee_velocity: observed_zero``) and once corrected
(``measured``). The first episode of a seed simulates all 1200 steps; a second one with the
same seed (the replay, the next rule) takes the ~630 steps before transport from memory, which
is what a sweep mostly runs. Both are timed. ``--docs`` writes the tables between their
markers in docs/robosuite.md.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from readme_tables import ROOT, markdown_table, replace_table

from qlap_cli import assemble, metrics, runner
from qlap_cli.sweep.plan import paper_seeds

SCENARIO = ROOT / "scenarios" / "robosuite" / "two_block_authors.yaml"
DOCS = ROOT / "docs" / "robosuite.md"
# robosuite_spec.md §14: their code, robosuite 1.5.1 + mujoco 3.3.0, one pHRI episode per seed.
AUTHORS_NMSE = {
    674346514: 0.14627,
    471280259: 0.14625,
    690665480: 0.14630,
    328398200: 0.14627,
    995266854: 0.14624,
}
AUTHORS_WEIGHTS = {
    674346514: (0.102, 0.846, 1, 1, 20.044, 0.012, 0.996),
    471280259: (0.103, 0.846, 1, 1, 20.044, 0.013, 0.996),
    690665480: (0.101, 0.846, 1, 1, 20.044, 0.013, 0.998),
    328398200: (0.102, 0.846, 1, 1, 20.044, 0.013, 0.996),
    995266854: (0.103, 0.846, 1, 1, 20.044, 0.012, 0.996),
}
AUTHORS_SECONDS = 71.5  # one episode alone on 2 cores (their TensorFlow MPC)
TOLERANCE = 1e-4


def run_seeds(seeds: list[int], velocity: str) -> list[dict]:
    scn = assemble.scenario(SCENARIO, (("simulation.ee_velocity", velocity),))
    domain = assemble.domain(scn)
    phri = assemble.updater("phri")
    rows = []
    for seed in seeds:
        first = runner.run(scn, domain, phri, None, seed=seed)
        again = runner.run(scn, domain, phri, None, seed=seed)
        same = bool(np.array_equal(first.final_weights, again.final_weights))
        w = first.final_weights
        rows.append(
            {
                "seed": seed,
                "velocity": velocity,
                "nmse": metrics.nmse(w, scn.ground_truth),
                "weights": [float(x) for x in w],
                "dphi": [float(x) for x in first.episode.dphi[0]],
                "first_s": first.wall_s,
                "again_s": again.wall_s,
                "repeatable": same,
            }
        )
        print(json.dumps(rows[-1]))
    return rows


def tables(rows: list[dict]) -> dict[str, str]:
    zero = [r for r in rows if r["velocity"] == "observed_zero"]
    measured = {r["seed"]: r for r in rows if r["velocity"] == "measured"}
    per_seed = []
    for r in zero:
        theirs = AUTHORS_NMSE.get(r["seed"])
        diff = r["nmse"] - theirs if theirs is not None else float("nan")
        m = measured.get(r["seed"])
        per_seed.append(
            [
                str(r["seed"]),
                f"{theirs:.5f}" if theirs is not None else "—",
                f"{r['nmse']:.5f}",
                f"{diff:+.5f}",
                "yes" if abs(diff) <= TOLERANCE else "**no**",
                ", ".join(f"{x:.3f}" for x in r["weights"]),
                ", ".join(f"{x:g}" for x in AUTHORS_WEIGHTS.get(r["seed"], ())),
                f"{m['nmse']:.5f}" if m else "—",
            ]
        )
    nmse = markdown_table(
        [
            "seed",
            "authors' NMSE",
            "qlap NMSE",
            "difference",
            f"within {TOLERANCE:g}",
            "qlap final θ",
            "authors' final θ",
            "qlap, velocity measured",
        ],
        per_seed,
    )
    first = [r["first_s"] for r in zero]
    again = [r["again_s"] for r in zero]
    timing = markdown_table(
        ["episode (1200 steps, pHRI)", "seconds", "authors' code"],
        [
            ["first with a seed (all 1200 steps simulated)", f"{np.mean(first):.1f}", f"{AUTHORS_SECONDS}"],
            ["again with the seed (steps before transport from memory)", f"{np.mean(again):.1f}", "—"],
        ],
    )  # fmt: skip
    return {"authors-phri": nmse, "authors-time": timing}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="How many paper seeds (1-5).")
    parser.add_argument("--docs", action="store_true", help="Write the tables into docs/robosuite.md.")
    parser.add_argument("--json", action="store_true", help="Print every row as JSON at the end.")
    args = parser.parse_args()
    seeds = paper_seeds(args.seeds)
    started = time.perf_counter()
    rows = run_seeds(seeds, "observed_zero") + run_seeds(seeds, "measured")
    built = tables(rows)
    for table in built.values():
        print(table, end="\n\n")
    print(f"total {time.perf_counter() - started:.0f} s")
    if args.docs:
        for name, table in built.items():
            replace_table(name, table, DOCS)
    if args.json:
        print(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
