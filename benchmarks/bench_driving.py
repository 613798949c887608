"""Seconds per 440-step driving episode (pHRI updates), per paper scenario.

    python benchmarks/bench_driving.py [--repeat 3] [--scenario c ...] [--optimizer lbfgs]

Prints the best and the mean wall time over ``--repeat`` episodes, plus the final NMSE as a
sanity check (the authors' numbers: C 0.6923, CP 0.5955, CPC-3 0.4496, CPC-4 0.3189), and the
best time with the plugin-boundary checks every command runs with (``checked s``: every
``features()`` and ``plan()`` answer checked for shape and finiteness).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from qlap_cli import assemble, runner
from qlap_cli.boundary import DOMAIN_METHODS, CheckedDomain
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
    print(
        f"{'scenario':<9} {'best s':>7} {'mean s':>7} {'NMSE':>7} {'checked s':>9} "
        f"{'checks ms':>9} {'share':>6}"
    )
    for name in args.scenario:
        scn = load_scenario(SCENARIOS / f"{name}.yaml")
        domain = DrivingDomain.from_scenario(scn)
        if args.optimizer:
            planner = replace(domain.config.planner, optimizer=args.optimizer)
            domain = DrivingDomain(replace(domain.config, planner=planner), scn.feature_names)
        phri = assemble.updater("phri")
        checked = CheckedDomain(domain, scn.feature_names, "domain 'driving'")
        times, checked_times = [], []
        for _ in range(args.repeat):
            # Interleaved, so both see the same machine load.
            for dom, into in ((domain, times), (checked, checked_times)):
                start = time.perf_counter()
                result = runner.run(scn, dom, phri, None, seed=SEED)
                into.append(time.perf_counter() - start)
        error = nmse(result.final_weights, scn.ground_truth)
        best, best_checked = min(times), min(checked_times)
        per_episode = _check_cost(domain, checked, scn, phri)
        print(
            f"{scn.name:<9} {best:7.3f} {np.mean(times):7.3f} {error:7.4f} "
            f"{best_checked:9.3f} {1e3 * per_episode:8.2f} {100 * per_episode / best:6.2f}%"
        )


def _check_cost(domain, checked, scn, phri) -> float:
    """Seconds the checks add to one episode: the wrapper's own cost per call (measured on a
    domain that answers instantly with this episode's real values), times the calls an
    episode makes."""
    counts: dict[str, int] = {}

    class Counting:
        def __getattr__(self, name):
            counts[name] = counts.get(name, 0) + 1
            return getattr(domain, name)

    runner.run(scn, Counting(), phri, None, seed=SEED)
    world = domain.reset(SEED)
    answers = {
        "features": domain.features(world),
        "plan": domain.plan(world, scn.initial_weights, role="robot"),
        "describe": domain.describe(world),
    }

    class Instant:
        def __getattr__(self, name):
            value = answers.get(name, world)
            return lambda *args, **kwargs: value

    stub = Instant()
    wrapped = CheckedDomain(stub, scn.feature_names, "stub")
    control = answers["plan"]
    arguments = {
        "plan": ((world, scn.initial_weights), {"role": "robot"}),
        "step": ((world, control), {}),
        "step_ego": ((world, control), {}),
        "with_ego": ((world, world), {}),
        "reset": ((SEED,), {}),
    }
    extra = 0.0
    for name in DOMAIN_METHODS:
        n = counts.get(name, 0)
        args, kwargs = arguments.get(name, ((world,), {}))
        costs = []
        for dom in (stub, wrapped):
            method = getattr(dom, name)
            start = time.perf_counter()
            for _ in range(20_000):
                method(*args, **kwargs)
            costs.append((time.perf_counter() - start) / 20_000)
        extra += (costs[1] - costs[0]) * n
    return extra


if __name__ == "__main__":
    main()
