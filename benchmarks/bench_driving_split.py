"""Where one driving episode's time goes: every call of the episode loop to the domain timed.

    python benchmarks/bench_driving_split.py [--repeat 5] [--scenario cpc4] [--optimizer lbfgs]
                                             [--json]

What no domain call covers is the episode loop itself and the learning update. Prints the
split of the fastest of ``--repeat`` episodes (pHRI updates, the authors' first seed).
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

from timing import Stopwatch

import qlap_cli
from qlap_cli import assemble, runner
from qlap_cli.scenario import load_scenario
from qlap_driving.domain import DrivingDomain

# The scenarios shipped with the code under test (an older tree under performance_table --before).
SCENARIOS = Path(qlap_cli.__file__).resolve().parents[1] / "scenarios" / "driving"
SEED = 674346514
CALLS = ("plan", "step", "features", "describe", "step_ego", "ego", "with_ego", "reset")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--scenario", default="cpc4")
    parser.add_argument("--optimizer", choices=["sgd", "lbfgs"], default=None)
    parser.add_argument("--json", action="store_true", help="Print the split as JSON.")
    args = parser.parse_args()
    scn = load_scenario(SCENARIOS / f"{args.scenario}.yaml")
    base = DrivingDomain.from_scenario(scn)
    config = base.config
    if args.optimizer:
        config = replace(config, planner=replace(config.planner, optimizer=args.optimizer))
    phri = assemble.updater("phri")
    runner.run(scn, DrivingDomain(config, scn.feature_names), phri, None, seed=SEED)  # warm up
    best = None
    for _ in range(args.repeat):
        domain = DrivingDomain(config, scn.feature_names)
        watch = Stopwatch()
        for name in CALLS:
            label = (lambda *a, role, **k: f"plan ({role})") if name == "plan" else None
            watch.wrap(domain, name, label)
        start = time.perf_counter()
        runner.run(scn, domain, phri, None, seed=SEED)
        wall = time.perf_counter() - start
        if best is None or wall < best[0]:
            best = (wall, watch)
    wall, watch = best
    rest = "episode loop, update"
    if args.json:
        print(json.dumps({"scenario": scn.name, "wall": wall, "parts": watch.parts(wall, rest)}))
        return
    watch.report(f"{scn.name} episode (best of {args.repeat})", wall, rest)


if __name__ == "__main__":
    main()
