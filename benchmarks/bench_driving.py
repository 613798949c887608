"""Seconds per 440-step driving episode (pHRI updates), per paper scenario.

    python benchmarks/bench_driving.py [--repeat 3] [--scenario c ...] [--optimizer lbfgs]

Prints the best and the mean wall time over ``--repeat`` episodes, plus the final NMSE as a
sanity check (the authors' numbers: C 0.6923, CP 0.5955, CPC-3 0.4496, CPC-4 0.3189).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from qlap_cli import assemble, runner
from qlap_cli.metrics import nmse
from qlap_cli.scenario import load_scenario
from qlap_driving.domain import DrivingDomain

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios" / "driving"
SEED = 674346514


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--scenario", nargs="*", default=["c", "cp", "cpc3", "cpc4"])
    parser.add_argument("--optimizer", choices=["sgd", "lbfgs"], default=None)
    args = parser.parse_args()
    print(f"{'scenario':<9} {'best s':>7} {'mean s':>7} {'NMSE':>7}")
    for name in args.scenario:
        scn = load_scenario(SCENARIOS / f"{name}.yaml")
        domain = DrivingDomain.from_scenario(scn)
        if args.optimizer:
            planner = replace(domain.config.planner, optimizer=args.optimizer)
            domain = DrivingDomain(replace(domain.config, planner=planner), scn.feature_names)
        phri = assemble.updater("phri")
        times = []
        for _ in range(args.repeat):
            start = time.perf_counter()
            result = runner.run(scn, domain, phri, None, seed=SEED)
            times.append(time.perf_counter() - start)
        error = nmse(result.final_weights, scn.ground_truth)
        print(f"{scn.name:<9} {min(times):7.3f} {np.mean(times):7.3f} {error:7.4f}")


if __name__ == "__main__":
    main()
