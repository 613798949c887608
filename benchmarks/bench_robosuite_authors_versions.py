"""pHRI on robosuite/two_block_authors under whatever robosuite and MuJoCo this Python has.

    PYTHONPATH=.:plugins python benchmarks/bench_robosuite_authors_versions.py [--seeds 5]

Needs only numpy, robosuite and mujoco besides this checkout (no qlap install), so it runs in
a scratch virtualenv with the authors' versions (robosuite 1.5.1, mujoco 3.3.0) as well as in
qlap's own (robosuite 1.5.2, mujoco < 3.10). It drives the same domain through the generic
episode loop with the paper's simulated expert (their demonstrator weights) and pHRI at 0.5,
and prints one JSON line per seed.
"""

from __future__ import annotations

import argparse
import json
import time

import mujoco
import numpy as np
import robosuite

from qlap_cli.episode import SimulatedExpert, run_episode
from qlap_robosuite.authors_domain import AuthorsDomain, AuthorsSettings

PAPER_SEEDS = (674346514, 471280259, 690665480, 328398200, 995266854)
INITIAL = np.array((0.0, 1.0, 1.0, 1.0, 20.0, 0.0, 1.0))
TRUTH = np.array((10.0, 1.0, 2.0, 1.0, 25.0, 2.0, 0.0))
DEMONSTRATOR = np.array((15.0, 3.0, 1.0, 1.0, 20.0, -10.0, 1.0))
RATE = 0.5


def nmse(w: np.ndarray) -> float:
    return float(np.sum((w / np.linalg.norm(w) - TRUTH / np.linalg.norm(TRUTH)) ** 2))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--robosuite-step", action="store_true", help="robosuite's env.step")
    args = parser.parse_args()
    domain = AuthorsDomain(AuthorsSettings(), fast=not args.robosuite_step)
    for seed in PAPER_SEEDS[: args.seeds]:
        started = time.perf_counter()
        expert = SimulatedExpert(domain, DEMONSTRATOR, [(780, 790)], 1200)
        episode = run_episode(
            domain,
            seed=seed,
            initial_weights=INITIAL,
            steps=1200,
            person=expert,
            update=lambda c, theta: theta + RATE * c.dphi,
        )
        row = {
            "robosuite": robosuite.__version__,
            "mujoco": mujoco.__version__,
            "seed": seed,
            "nmse": nmse(episode.final_weights),
            "weights": [round(float(x), 5) for x in episode.final_weights],
            "dphi": [round(float(x), 5) for x in episode.dphi[0]],
            "seconds": round(time.perf_counter() - started, 1),
        }
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
