"""The authors' robosuite experiment reproduced: pHRI's NMSE per paper seed beside theirs, and
the seconds per episode beside their 71.5 s.

    python benchmarks/bench_robosuite_authors.py [--seeds 5] [--docs] [--json]
    python benchmarks/bench_robosuite_authors.py --versions a.jsonl b.jsonl --docs
    python benchmarks/bench_robosuite_authors.py --rules SWEEP_DIR --docs

Runs pHRI (rate 0.5, their simulated human) on the paper's seeds in this process, as
``qlap compare robosuite/two_block_authors --methods phri --seed-list paper`` does, once with
the authors' defect (``simulation.ee_velocity: observed_zero``) and once corrected
(``measured``). The first episode of a seed simulates all 1200 steps; a second one with the
same seed (the replay, the next rule) takes the ~630 steps before transport from memory, which
is what a sweep mostly runs. Both are timed. ``--docs`` writes the tables between their
markers in docs/robosuite.md. ``--versions`` instead tabulates the JSON lines that
``bench_robosuite_authors_versions.py`` printed under different robosuite/MuJoCo versions;
``--rules`` tabulates a ``qlap compare robosuite/two_block_authors`` sweep: each rule's NMSE and,
beside it, its per-weight error (normalised learned minus normalised θ*, the terms NMSE sums
the squares of).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
from readme_tables import ROOT, markdown_table, replace_table

from qlap_cli import assemble, metrics, runner
from qlap_cli.sweep.plan import paper_seeds
from qlap_cli.sweep.results import read_results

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
        # The second episode of a seed is timed once (the first seed): it repeats exactly.
        again = runner.run(scn, domain, phri, None, seed=seed) if seed == seeds[0] else None
        same = again is None or bool(np.array_equal(first.final_weights, again.final_weights))
        w = first.final_weights
        rows.append(
            {
                "seed": seed,
                "velocity": velocity,
                "nmse": metrics.nmse(w, scn.ground_truth),
                "weights": [float(x) for x in w],
                "dphi": [float(x) for x in first.episode.dphi[0]],
                "first_s": first.wall_s,
                "again_s": again.wall_s if again is not None else None,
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
    again = [r["again_s"] for r in zero if r["again_s"] is not None]
    load = f"{os.getloadavg()[0]:.1f}"  # the machine is shared: say how busy it was
    theirs = f"{AUTHORS_SECONDS}"
    timing = markdown_table(
        ["episode (1200 steps, pHRI)", "seconds", "authors' code", "load average"],
        [
            ["first with a seed (all steps simulated)", f"{np.mean(first):.1f}", theirs, load],
            ["again with the seed (pre-transport from memory)", f"{np.mean(again):.1f}", "—", load],
        ],
    )
    return {"authors-phri": nmse, "authors-time": timing}


def versions_table(paths: list[Path]) -> str:
    rows = [
        json.loads(line)
        for p in paths
        for line in p.read_text().splitlines()
        if line.startswith("{")
    ]
    out = []
    for r in rows:
        theirs = AUTHORS_NMSE.get(r["seed"])
        out.append(
            [
                f"robosuite {r['robosuite']}, mujoco {r['mujoco']}",
                str(r["seed"]),
                f"{r['nmse']:.5f}",
                f"{r['nmse'] - theirs:+.5f}" if theirs is not None else "—",
                ", ".join(f"{x:+.3f}" for x in r["dphi"]),
            ]
        )
    return markdown_table(["versions", "seed", "qlap NMSE", "minus the authors'", "ΔΦ"], out)


FEATURES = (
    "green_clearance",
    "velocity",
    "collision_safety",
    "joint_safety",
    "block_to_target_zone",
    "zone_c_clearance",
    "height_maintain",
)


def rules_table(sweep: Path) -> str:
    rows = [r for r in read_results(sweep / "results.csv") if r.get("status") == "ok"]
    if not rows:
        raise SystemExit(f"{sweep / 'results.csv'}: no finished episodes to tabulate")
    initial = assemble.scenario(SCENARIO)
    theta0 = initial.initial_weights
    truth = initial.ground_truth
    e0 = theta0 / np.linalg.norm(theta0) - truth / np.linalg.norm(truth)
    out = [
        ["θ⁰ (no learning)", "1", f"{metrics.nmse(theta0, truth):.4f}", *(f"{x:+.3f}" for x in e0)]
    ]
    for method in dict.fromkeys(r["method"] for r in rows):
        mine = [r for r in rows if r["method"] == method]
        # pHRI ignores the words: its rows per utterance are one episode per seed, repeated.
        episodes = {(r["seed"], r["utterance"] if method != "phri" else ""): r for r in mine}
        values = np.array([r["nmse"] for r in episodes.values()])
        sem = values.std(ddof=1) / np.sqrt(len(values)) if len(values) > 1 else 0.0
        errors = [np.mean([float(r[f"err_{f}"]) for r in episodes.values()]) for f in FEATURES]
        out.append(
            [
                method,
                str(len(values)),
                f"{values.mean():.4f} ± {sem:.4f}",
                *(f"{x:+.3f}" for x in errors),
            ]
        )
    return markdown_table(["rule", "n", "NMSE (mean ± SEM)", *FEATURES], out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="How many paper seeds (1-5).")
    parser.add_argument(
        "--docs", action="store_true", help="Write the tables into docs/robosuite.md."
    )
    parser.add_argument("--json", action="store_true", help="Print every row as JSON at the end.")
    parser.add_argument("--versions", nargs="+", type=Path, help="JSON-lines files to tabulate.")
    parser.add_argument("--rules", type=Path, help="A compare sweep folder to tabulate.")
    args = parser.parse_args()
    if args.versions or args.rules:
        built = {}
        if args.versions:
            built["authors-versions"] = versions_table(args.versions)
        if args.rules:
            built["authors-rules"] = rules_table(args.rules)
        for name, table in built.items():
            print(table, end="\n\n")
            if args.docs:
                replace_table(name, table, DOCS)
        return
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
