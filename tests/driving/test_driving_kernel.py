"""The compiled kernel computes exactly what the same code computes as plain Python."""

import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.driving

ROOT = Path(__file__).resolve().parents[2]

# A short CPC-4 episode with one correction (cones, puddles, cars, both roles planning), then
# the objective and gradient of one plan: printed in full precision.
EPISODE = f"""
import hashlib
import numpy as np
from qlap_cli.episode import SimulatedExpert, run_episode
from qlap_cli.scenario import load_scenario
from qlap_driving.domain import DrivingDomain
scn = load_scenario({str(ROOT / "scenarios" / "driving" / "cpc4.yaml")!r})
domain = DrivingDomain.from_scenario(scn)
expert = SimulatedExpert(domain, scn.demonstrator, [(20, 30)], 40)
ep = run_episode(domain, seed=1, initial_weights=scn.initial_weights, steps=40, person=expert,
                 update=lambda c, theta: theta + 0.5 * c.dphi)
world = domain.reset(1)
planner = world.layout.planner
scene = planner.scene(world.ego, world.cars, scn.demonstrator)
value, grad = planner.objective(np.linspace(-1, 1, 10), world.ego, scene, scn.demonstrator)
print(ep.final_weights.tolist(), hashlib.sha256(ep.features.tobytes()).hexdigest())
print(repr(value), grad.tolist())
"""


def run(prelude: str) -> str:
    done = subprocess.run(
        [sys.executable, "-c", prelude + EPISODE], capture_output=True, text=True, check=True
    )
    return done.stdout


def test_plain_python_without_numba_gives_the_compiled_numbers_bit_for_bit():
    compiled = run("")
    plain = run("import sys; sys.modules['numba'] = None\n")
    assert compiled == plain
    assert compiled.count("\n") == 2
