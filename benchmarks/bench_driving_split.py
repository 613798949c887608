"""Where one driving episode's time goes: the domain's calls timed one by one.

    python benchmarks/bench_driving_split.py [--repeat 5] [--scenario cpc4] [--optimizer lbfgs]

Wraps the domain so that every call the episode loop makes (plan per role, step, features,
describe, ...) is timed; what is left is the loop itself and the learning update. Prints
the split of the fastest of ``--repeat`` episodes (pHRI updates, the authors' first seed).
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from dataclasses import replace
from pathlib import Path

from qlap_cli import assemble, runner
from qlap_cli.scenario import load_scenario
from qlap_driving.domain import DrivingDomain

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios" / "driving"
SEED = 674346514
CALLS = ("plan", "step", "features", "describe", "step_ego", "ego", "with_ego", "reset")


class TimedDomain:
    """The domain, with the wall time and count of each call kept per name (plan per role)."""

    def __init__(self, domain: DrivingDomain) -> None:
        self._domain = domain
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        for name in CALLS:
            setattr(self, name, self._timed(name, getattr(domain, name)))

    def __getattr__(self, name: str):
        return getattr(self._domain, name)

    def _timed(self, name, inner):
        seconds, calls, clock = self.seconds, self.calls, time.perf_counter

        def timed(*args, **kwargs):
            start = clock()
            out = inner(*args, **kwargs)
            key = f"plan ({kwargs['role']})" if name == "plan" else name
            seconds[key] += clock() - start
            calls[key] += 1
            return out

        return timed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--scenario", default="cpc4")
    parser.add_argument("--optimizer", choices=["sgd", "lbfgs"], default=None)
    args = parser.parse_args()
    scn = load_scenario(SCENARIOS / f"{args.scenario}.yaml")
    domain = DrivingDomain.from_scenario(scn)
    if args.optimizer:
        planner = replace(domain.config.planner, optimizer=args.optimizer)
        domain = DrivingDomain(replace(domain.config, planner=planner), scn.feature_names)
    phri = assemble.updater("phri")
    runner.run(scn, domain, phri, None, seed=SEED)  # imports, compiled code loaded
    best = None
    for _ in range(args.repeat):
        timed = TimedDomain(domain)
        start = time.perf_counter()
        runner.run(scn, timed, phri, None, seed=SEED)
        wall = time.perf_counter() - start
        if best is None or wall < best[0]:
            best = (wall, timed)
    wall, timed = best
    rest = wall - sum(timed.seconds.values())
    print(f"{scn.name}: {wall * 1e3:.1f} ms per episode (best of {args.repeat})")
    print(f"{'part':<22} {'ms':>7} {'share':>6} {'calls':>6} {'µs/call':>8}")
    for key, sec in sorted(timed.seconds.items(), key=lambda kv: -kv[1]):
        n = timed.calls[key]
        print(f"{key:<22} {sec * 1e3:7.2f} {sec / wall:6.1%} {n:6d} {sec / n * 1e6:8.1f}")
    print(f"{'episode loop, update':<22} {rest * 1e3:7.2f} {rest / wall:6.1%}")


if __name__ == "__main__":
    main()
