"""The authors' robosuite experiment reproduced: pHRI's NMSE per paper seed beside theirs, and
the seconds per episode beside their 71.5 s.

    qlap compare robosuite/two_block_authors --methods phri --seed-list paper --out A
    qlap compare robosuite/two_block_authors --methods phri --seed-list paper --out B \
        --set simulation.ee_velocity=measured
    python benchmarks/bench_robosuite_authors.py --sweep A --sweep-measured B --docs
    python benchmarks/bench_robosuite_authors.py --time 674346514 --docs
    python benchmarks/bench_robosuite_authors.py --versions a.jsonl b.jsonl --docs
    python benchmarks/bench_robosuite_authors.py --rules SWEEP_DIR --docs

``--sweep`` tabulates the check command's own results (the authors' defect,
``ee_velocity: observed_zero``; ``--sweep-measured`` adds the corrected option beside it).
``--time`` runs one seed's pHRI episode twice under each option, wall and CPU seconds: the
first simulates all 1200 steps, the second (the replay, the next rule) takes the ~630 steps
before transport from memory, which is what a sweep mostly runs. The machine is shared, so the
load average is printed beside the times. ``--versions`` tabulates the JSON lines that
``bench_robosuite_authors_versions.py`` printed under different robosuite/MuJoCo versions;
``--rules`` tabulates a sweep of every rule: each rule's NMSE and, beside it, its per-weight
error (normalised learned minus normalised θ*, the terms NMSE sums the squares of). Every
table goes between its markers in docs/robosuite.md with ``--docs``.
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
from qlap_cli.episode import Correction
from qlap_cli.interpreter import Interpreter
from qlap_cli.sweep.results import read_results
from qlap_robosuite.config import FEATURES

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


def time_episodes(seed: int) -> list[dict]:
    """One pHRI episode with ``seed`` twice (the second takes the steps before transport
    from memory), wall and CPU seconds, under each velocity option."""
    rows = []
    for velocity in ("observed_zero", "measured"):
        scn = assemble.scenario(SCENARIO, (("simulation.ee_velocity", velocity),))
        domain = assemble.domain(scn)
        phri = assemble.updater("phri")
        results = []
        for attempt in ("first", "again"):
            cpu = time.process_time()
            result = runner.run(scn, domain, phri, None, seed=seed)
            results.append(result)
            rows.append(
                {
                    "velocity": velocity,
                    "attempt": attempt,
                    "wall_s": result.wall_s,
                    "cpu_s": time.process_time() - cpu,
                    "nmse": metrics.nmse(result.final_weights, scn.ground_truth),
                    "load": os.getloadavg()[0],
                }
            )
            print(json.dumps(rows[-1]), flush=True)
        assert np.array_equal(results[0].final_weights, results[1].final_weights)
    return rows


def sweep_rows(sweep: Path) -> dict[int, dict]:
    """pHRI's episodes of a ``qlap compare robosuite/two_block_authors`` sweep, by seed."""
    out = {}
    for r in read_results(sweep / "results.csv"):
        if r.get("method") == "phri" and r.get("status") == "ok":
            out[int(r["seed"])] = {
                "nmse": float(r["nmse"]),
                "weights": [float(r[f"w_{f}"]) for f in FEATURES],
            }
    if not out:
        raise SystemExit(f"{sweep / 'results.csv'}: no finished pHRI episodes")
    return out


def nmse_table(zero: dict[int, dict], measured: dict[int, dict]) -> str:
    per_seed = []
    order = [s for s in AUTHORS_NMSE if s in zero] + [s for s in zero if s not in AUTHORS_NMSE]
    for seed in order:
        r = zero[seed]
        theirs = AUTHORS_NMSE.get(seed)
        diff = r["nmse"] - theirs if theirs is not None else float("nan")
        m = measured.get(seed)
        per_seed.append(
            [
                str(seed),
                f"{theirs:.5f}" if theirs is not None else "—",
                f"{r['nmse']:.5f}",
                f"{diff:+.5f}",
                "yes" if abs(diff) <= TOLERANCE else "**no**",
                ", ".join(f"{x:.3f}" for x in r["weights"]),
                ", ".join(f"{x:g}" for x in AUTHORS_WEIGHTS.get(seed, ())),
            ]
            + ([f"{m['nmse']:.5f}" if m else "—"] if measured else [])
        )
    header = ["seed", "authors' NMSE", "qlap NMSE", "difference", f"within {TOLERANCE:g}"]
    header += ["qlap final θ", "authors' final θ"]
    header += ["qlap, ee_velocity measured"] if measured else []
    return markdown_table(header, per_seed)


def time_table(rows: list[dict]) -> str:
    out = []
    for r in rows:
        what = (
            "first with the seed"
            if r["attempt"] == "first"
            else "again (pre-transport from memory)"
        )
        out.append(
            [
                f"{what}, ee_velocity {r['velocity']}",
                f"{r['wall_s']:.1f}",
                f"{r['cpu_s']:.1f}",
                f"{r['load']:.1f}",
                f"{AUTHORS_SECONDS}" if r["attempt"] == "first" else "—",
                f"{r['nmse']:.5f}",
            ]
        )
    header = ["pHRI episode, 1200 steps", "wall s", "CPU s", "load average", "authors' code, s"]
    header.append("NMSE")
    return markdown_table(header, out)


def versions_table(paths: list[Path], sweep: Path | None) -> str:
    """Per seed and version: NMSE, its difference from the authors', and ΔΦ. ``sweep`` adds
    the installed versions' rows from the check command's results (ΔΦ = (θ − θ⁰)/rate)."""
    # The JSON lines among the script's output (robosuite's notices go to the same file).
    lines = [line for p in paths for line in p.read_text().splitlines()]
    rows = [json.loads(line) for line in lines if line.startswith("{")]
    if sweep is not None:
        import mujoco
        import robosuite

        scn = assemble.scenario(SCENARIO)
        rate = scn.learning.rate("phri")
        for seed, r in sweep_rows(sweep).items():
            dphi = (np.array(r["weights"]) - scn.initial_weights) / rate
            rows.append(
                {"robosuite": robosuite.__version__, "mujoco": mujoco.__version__, "seed": seed}
                | {"nmse": r["nmse"], "dphi": dphi.tolist()}
            )
    order = list(AUTHORS_NMSE)
    rows.sort(key=lambda r: (order.index(r["seed"]) if r["seed"] in order else 99, r["robosuite"]))
    out = [
        [
            "authors' code, robosuite 1.5.1, mujoco 3.3.0",
            "674346514",
            f"{AUTHORS_NMSE[674346514]:.5f}",
            "0",
            "+0.204, -0.308, +0.000, +0.000, +0.088, +0.025, -0.007",
        ]
    ]
    for r in rows:
        theirs = AUTHORS_NMSE.get(r["seed"])
        out.append(
            [
                f"qlap, robosuite {r['robosuite']}, mujoco {r['mujoco']}",
                str(r["seed"]),
                f"{r['nmse']:.5f}",
                f"{r['nmse'] - theirs:+.5f}" if theirs is not None else "—",
                ", ".join(f"{x:+.3f}" for x in r["dphi"]),
            ]
        )
    return markdown_table(["run", "seed", "NMSE", "minus the authors'", "ΔΦ"], out)


RULES = (
    "phri",
    "masked",
    "language-only",
    "quicklap",
    "quicklap-reference",
    "language-only-reference",
    "no-context",
    "oracle",
)


def rules_table(sweep: Path, rules: tuple[str, ...] = RULES) -> str:
    """Every rule's final weights on each paper seed of a pHRI sweep, without simulating again.

    The task has one correction, and until its update every rule's robot runs θ⁰ on the same
    seed, so every rule sees exactly pHRI's ΔΦ (recovered from pHRI's final weights,
    θ = θ⁰ + rate·ΔΦ) with the same words; its final weights are its update of θ⁰ (qlap's own
    ``apply_rule`` with the mock interpreter). NMSE and the per-weight errors depend on the final
    weights only (replay regret would need the episodes, which this table does not claim).
    """
    scn = assemble.scenario(SCENARIO)
    theta0, truth = scn.initial_weights, scn.ground_truth
    rate = scn.learning.rate("phri")
    backend = assemble.backend(scn, "mock")
    unit = truth / np.linalg.norm(truth)
    e0 = theta0 / np.linalg.norm(theta0) - unit
    out = [["θ⁰ (untaught)", "1", f"{metrics.nmse(theta0, truth):.4f}", *(f"{x:+.3f}" for x in e0)]]
    by_seed = sweep_rows(sweep)
    for name in rules:
        upd = assemble.updater(name)
        values, errors = [], []
        for seed, row in by_seed.items():
            dphi = (np.array(row["weights"]) - theta0) / rate
            words = scn.utterances if upd.uses_language else [None]
            interpret = None
            if upd.uses_language:
                interp = Interpreter(backend, scn.features, scn.environment, seed=seed)
                interpret = runner.interpreter_reader(interp)
            for utterance in words:
                correction = Correction(0, 780, 790, dphi, utterance)
                theta = runner.apply_rule(scn, upd, correction, theta0.copy(), interpret).after
                values.append(metrics.nmse(theta, truth))
                errors.append(theta / np.linalg.norm(theta) - unit)
        v = np.array(values)
        sem = v.std(ddof=1) / np.sqrt(len(v)) if len(v) > 1 else 0.0
        cells = [name, str(len(v)), f"{v.mean():.4f} ± {sem:.4f}"]
        out.append(cells + [f"{x:+.3f}" for x in np.mean(errors, axis=0)])
    return markdown_table(["rule", "n", "NMSE (mean ± SEM)", *FEATURES], out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweep", type=Path, help="A compare sweep: pHRI per paper seed.")
    parser.add_argument("--sweep-measured", type=Path, help="The same with ee_velocity measured.")
    parser.add_argument("--time", type=int, metavar="SEED", help="Time two episodes of SEED.")
    parser.add_argument("--versions", nargs="+", type=Path, help="JSON-lines files to tabulate.")
    parser.add_argument("--rules", type=Path, help="A compare sweep folder to tabulate.")
    parser.add_argument("--docs", action="store_true", help="Write into docs/robosuite.md.")
    args = parser.parse_args()
    built = {}
    if args.sweep:
        measured = sweep_rows(args.sweep_measured) if args.sweep_measured else {}
        built["authors-phri"] = nmse_table(sweep_rows(args.sweep), measured)
    if args.time:
        built["authors-time"] = time_table(time_episodes(args.time))
    if args.versions:
        built["authors-versions"] = versions_table(args.versions, args.sweep)
    if args.rules:
        built["authors-rules"] = rules_table(args.rules)
    if not built:
        parser.error("give --sweep, --time, --versions or --rules")
    for name, table in built.items():
        print(table, end="\n\n")
        if args.docs:
            replace_table(name, table, DOCS)


if __name__ == "__main__":
    main()
