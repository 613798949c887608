"""Seconds per 440-step driving episode (pHRI updates), per paper scenario.

    python benchmarks/bench_driving.py [--repeat 3] [--scenario c ...] [--optimizer lbfgs] [--json]

Prints the best and the mean wall time over ``--repeat`` episodes (after one that loads the
compiled planner), plus the final NMSE as a sanity check (the authors' numbers: C 0.6923,
CP 0.5955, CPC-3 0.4496, CPC-4 0.3189).
"""

from __future__ import annotations

import argparse
import json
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


def measure(name: str, repeat: int, optimizer: str | None = None) -> dict[str, float | str]:
    """Best and mean seconds of ``repeat`` episodes of scenario ``name``, and the NMSE."""
    scn = load_scenario(SCENARIOS / f"{name}.yaml")
    domain = DrivingDomain.from_scenario(scn)
    if optimizer:
        planner = replace(domain.config.planner, optimizer=optimizer)
        domain = DrivingDomain(replace(domain.config, planner=planner), scn.feature_names)
    phri = assemble.updater("phri")
    runner.run(scn, domain, phri, None, seed=SEED)  # loads the compiled code
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        result = runner.run(scn, domain, phri, None, seed=SEED)
        times.append(time.perf_counter() - start)
    error = nmse(result.final_weights, scn.ground_truth)
    return {"scenario": scn.name, "best": min(times), "mean": float(np.mean(times)), "nmse": error}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--scenario", nargs="*", default=["c", "cp", "cpc3", "cpc4"])
    parser.add_argument("--optimizer", choices=["sgd", "lbfgs"], default=None)
    parser.add_argument("--json", action="store_true", help="Print the numbers as JSON.")
    args = parser.parse_args()
    results = [measure(name, args.repeat, args.optimizer) for name in args.scenario]
    if args.json:
        print(json.dumps(results))
        return
    print(f"{'scenario':<9} {'best s':>7} {'mean s':>7} {'NMSE':>7}")
    for r in results:
        print(f"{r['scenario']:<9} {r['best']:7.3f} {r['mean']:7.3f} {r['nmse']:7.4f}")


if __name__ == "__main__":
    main()
