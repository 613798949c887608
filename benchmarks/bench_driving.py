"""Seconds per 440-step driving episode (pHRI updates), per paper scenario.

    python benchmarks/bench_driving.py [--repeat 3] [--scenario c ...] [--optimizer lbfgs] [--json]

Prints the best and the mean wall time over ``--repeat`` episodes (after one that loads the
compiled planner), plus the final NMSE as a sanity check (the authors' numbers: C 0.6923,
CP 0.5955, CPC-3 0.4496, CPC-4 0.3189), and the best time with the plugin-boundary checks
every command runs with (``checked s``: every ``features()`` and ``plan()`` answer checked for
shape and finiteness).
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

import qlap_cli
from qlap_cli import assemble, runner
from qlap_cli.metrics import nmse
from qlap_cli.scenario import load_scenario
from qlap_driving.domain import DrivingDomain

try:
    from qlap_cli.boundary import DOMAIN_METHODS, CheckedDomain
except ImportError:  # an older revision (performance_table.py --before) has no checks to time
    CheckedDomain = None

# The scenarios shipped with the code under test (an older tree under performance_table --before).
SCENARIOS = Path(qlap_cli.__file__).resolve().parents[1] / "scenarios" / "driving"
SEED = 674346514


def measure(name: str, repeat: int, optimizer: str | None = None) -> dict[str, float | str]:
    """Best and mean seconds of ``repeat`` episodes of scenario ``name`` (bare and checked),
    the NMSE, and the seconds the checks add to one episode."""
    scn = load_scenario(SCENARIOS / f"{name}.yaml")
    domain = DrivingDomain.from_scenario(scn)
    if optimizer:
        planner = replace(domain.config.planner, optimizer=optimizer)
        domain = DrivingDomain(replace(domain.config, planner=planner), scn.feature_names)
    phri = assemble.updater("phri")
    runner.run(scn, domain, phri, None, seed=SEED)  # loads the compiled code
    runs = {"best": [domain]}
    if CheckedDomain is not None:
        runs["checked"] = [CheckedDomain(domain, scn.feature_names, "domain 'driving'")]
    times = {key: [] for key in runs}
    for _ in range(repeat):
        # Interleaved, so both see the same machine load.
        for key, (dom,) in runs.items():
            start = time.perf_counter()
            result = runner.run(scn, dom, phri, None, seed=SEED)
            times[key].append(time.perf_counter() - start)
    out = {
        "scenario": scn.name,
        "best": min(times["best"]),
        "mean": float(np.mean(times["best"])),
        "nmse": nmse(result.final_weights, scn.ground_truth),
    }
    if CheckedDomain is not None:
        out["checked"] = min(times["checked"])
        out["checks"] = _check_cost(domain, runs["checked"][0], scn, phri)
    return out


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
    print(
        f"{'scenario':<9} {'best s':>7} {'mean s':>7} {'NMSE':>7} {'checked s':>9} "
        f"{'checks ms':>9} {'share':>6}"
    )
    for r in results:
        checks = ""
        if "checked" in r:
            share = 100 * r["checks"] / r["best"]
            checks = f" {r['checked']:9.3f} {1e3 * r['checks']:8.2f} {share:6.2f}%"
        print(f"{r['scenario']:<9} {r['best']:7.3f} {r['mean']:7.3f} {r['nmse']:7.4f}{checks}")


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
