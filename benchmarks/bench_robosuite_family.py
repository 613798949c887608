"""qlap's two_block over a declared family of initial weights, so no single start decides.

    python benchmarks/bench_robosuite_family.py [--random 3] [--spread 3.0] [--utterances 6]
        [--methods phri,masked,language-only,quicklap] [--docs]

The family (every member keeps two_block's table, human, windows and θ*):

- ``paper-style``: two_block's own θ⁰ (1, 2, 1, 1, 25, 1, 2), a robot tuned for an empty table;
- ``uniform``: every weight 1 (two_block_uniform);
- ``random-k`` (k = 1..K): θ⁰ = max(θ* + spread·ε, 0), ε ~ N(0, I) from
  ``numpy.random.default_rng(k)``, around θ* with the stated spread (weights units).

For each member the table shows θ⁰, its NMSE before any correction, the largest single
weight's share of that NMSE, and each rule's final NMSE on the scenario's seed (the language
rules: mean ± SEM over the utterances; pHRI reads no words and runs once). ``--docs`` writes it
between the ``robosuite-family`` markers in docs/robosuite.md.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from readme_tables import ROOT, markdown_table, replace_table

from qlap_cli import assemble, metrics, runner

SCENARIO = ROOT / "scenarios" / "robosuite" / "two_block.yaml"
DOCS = ROOT / "docs" / "robosuite.md"


def family(truth: np.ndarray, paper: np.ndarray, k: int, spread: float) -> dict[str, np.ndarray]:
    members = {"paper-style": paper, "uniform": np.ones_like(truth)}
    for i in range(1, k + 1):
        eps = np.random.default_rng(i).standard_normal(len(truth))
        members[f"random-{i}"] = np.round(np.maximum(truth + spread * eps, 0.0), 2)
    return members


def share(theta: np.ndarray, truth: np.ndarray) -> np.ndarray:
    e = (theta / np.linalg.norm(theta) - truth / np.linalg.norm(truth)) ** 2
    return e / e.sum()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--random", type=int, default=3)
    parser.add_argument("--spread", type=float, default=3.0)
    parser.add_argument("--utterances", type=int, default=6)
    parser.add_argument("--methods", default="phri,masked,language-only,quicklap")
    parser.add_argument("--docs", action="store_true")
    args = parser.parse_args()
    base = assemble.scenario(SCENARIO)
    names = base.feature_names
    truth = base.ground_truth
    methods = args.methods.split(",")
    domain = assemble.domain(base)
    rows, out = [], []
    started = time.perf_counter()
    for member, theta0 in family(truth, base.initial_weights, args.random, args.spread).items():
        overrides = tuple(
            (f"weights.initial.{n}", float(v)) for n, v in zip(names, theta0, strict=True)
        )
        scn = assemble.scenario(SCENARIO, overrides)
        s = share(theta0, truth)
        cells = [
            member,
            ", ".join(f"{x:g}" for x in theta0),
            f"{metrics.nmse(theta0, truth):.4f}",
            f"{s.max():.0%} ({names[int(s.argmax())]})",
        ]
        for method in methods:
            upd = assemble.updater(method)
            lm = assemble.backend(scn, "mock") if upd.uses_language else None
            words = scn.utterances[: args.utterances] if upd.uses_language else [None]
            values = []
            for utterance in words:
                result = runner.run(scn, domain, upd, lm, utterance=utterance)
                values.append(metrics.nmse(result.final_weights, truth))
                row = {"member": member, "method": method, "utterance": utterance}
                row.update(nmse=values[-1], weights=result.final_weights.tolist())
                rows.append(row)
                print(json.dumps(rows[-1]), flush=True)
            v = np.array(values)
            sem = v.std(ddof=1) / np.sqrt(len(v)) if len(v) > 1 else 0.0
            cells.append(f"{v.mean():.4f} ± {sem:.4f}" if len(v) > 1 else f"{v[0]:.4f}")
        out.append(cells)
    table = markdown_table(["θ⁰", "weights", "NMSE before", "largest share", *methods], out)
    print(table)
    print(f"total {time.perf_counter() - started:.0f} s")
    if args.docs:
        replace_table("robosuite-family", table, DOCS)


if __name__ == "__main__":
    main()
