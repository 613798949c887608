"""Seconds per robosuite two-block episode (QuickLAP, mock backend), after the first.

    python benchmarks/bench_robosuite.py [--repeat 2] [--method quicklap] [--split] [--json]

The first episode of a process also builds the robosuite environment (a few seconds) and, on a
machine's very first run, JIT-compiles robosuite's numba kernels (about 20 s, cached in
``__pycache__`` or ``NUMBA_CACHE_DIR`` afterwards); it is reported separately. ``--split``
then times one more episode part by part: MuJoCo's physics (``sim.step``), the rest of
robosuite's ``env.step`` (its controller, observables), our MPC and the domain's own code.
The sweeps and their tables are ``bench_robosuite_grid.py``'s.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from timing import Stopwatch

from qlap_cli import assemble, runner
from qlap_robosuite.features import FeatureModel

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "robosuite" / "two_block.yaml"
DOMAIN_CALLS = ("reset", "plan", "step", "step_ego", "features", "describe", "with_ego")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--method", default="quicklap")
    parser.add_argument("--split", action="store_true", help="Time one more episode by part.")
    parser.add_argument("--json", action="store_true", help="Print the numbers as JSON.")
    args = parser.parse_args()
    scn = assemble.scenario(SCENARIO)
    upd = assemble.updater(args.method)
    lm = assemble.backend(scn, "mock") if upd.uses_language else None
    start = time.perf_counter()
    domain = assemble.domain(scn)
    first = runner.run(scn, domain, upd, lm)
    first_s = time.perf_counter() - start
    times = []
    for _ in range(args.repeat):
        result = runner.run(scn, domain, upd, lm)
        times.append(result.wall_s)
    same = bool(np.array_equal(result.final_weights, first.final_weights))
    out = {"first": first_s, "best": min(times), "mean": float(np.mean(times)), "same": same}
    if args.split:
        watch = Stopwatch()
        env = domain.env
        for physics in ("step", "step1", "step2", "forward"):
            watch.wrap(env.sim, physics, "MuJoCo physics (sim.step...)")
        watch.wrap(env, "step", "robosuite env.step, less physics")
        watch.wrap(domain.planner, "plan", "MPC optimiser (mpc.py)")
        watch.wrap(FeatureModel, "objective", "MPC objective (features.py)")
        watch.wrap(domain._kinematics, "dq_dp", "arm Jacobian (dq_dp)")
        for name in DOMAIN_CALLS:
            watch.wrap(domain, name, f"domain.{name}, own code")
        start = time.perf_counter()
        again = runner.run(scn, domain, upd, lm)
        wall = time.perf_counter() - start
        assert np.array_equal(again.final_weights, first.final_weights)
        rest = "episode loop, update, language"
        out["split"] = {"wall": wall, "parts": watch.parts(wall, rest)}
    if args.json:
        print(json.dumps(out))
        return
    print(f"first episode (builds the environment): {first_s:6.2f} s")
    print(f"later episodes: best {out['best']:6.2f} s, mean {out['mean']:6.2f} s")
    print(f"{args.method} NMSE {result.as_dict()['nmse']:.4f} (repeatable: {same})")
    if args.split:
        watch.report("one episode, by part", out["split"]["wall"], rest)


if __name__ == "__main__":
    main()
