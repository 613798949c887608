"""The generic episode loop (driving spec §6) on a toy 1-D domain worked by hand."""

from dataclasses import dataclass, replace

import numpy as np
import pytest

from qlap_cli.episode import SimulatedExpert, run_episode

pytestmark = pytest.mark.driving


@dataclass(frozen=True)
class Toy:
    x: float
    cars: float = 0.0  # "everything else": moves by 10 each step


class ToyDomain:
    """The control is a velocity equal to the first weight; features are [x, 1]."""

    feature_names = ("x", "one")

    def __init__(self):
        self.calls = []

    def reset(self, seed):
        return Toy(0.0)

    def plan(self, world, weights, *, role):
        self.calls.append((role, world))
        return np.array([weights[0]])

    def step(self, world, control):
        return Toy(self.step_ego(world.x, control), world.cars + 10)

    def ego(self, world):
        return world.x

    def with_ego(self, world, ego):
        return replace(world, x=ego)

    def step_ego(self, ego, control):
        return ego + float(control[0])

    def features(self, world):
        return np.array([world.x, 1.0])

    def describe(self, world):
        return {"x": world.x, "cars": world.cars}


def run(domain, *, steps=8, windows=((3, 5),), **kw):
    seen = []
    args = dict(
        seed=0,
        initial_weights=np.array([1.0, 0.0]),
        steps=steps,
        person=SimulatedExpert(domain, np.array([2.0, 0.0]), windows, steps, "Go faster."),
        update=lambda c, theta: theta + c.dphi,
        progress=seen.append,
    )
    args.update(kw)
    return run_episode(domain, **args), seen


def test_loop_by_hand():
    d = ToyDomain()
    ep, seen = run(d)
    # Steps 1-2 robot (v=1): 1, 2. Window 3-5 expert (v=2): 4, 6, 8, counterfactual 2, 3, 4.
    # Step 6: robot control with the OLD weight (v=1) -> 9, then ΔΦ = [12 - 9, 3 - 3].
    np.testing.assert_allclose(ep.features[:, 0], [1, 2, 4, 6, 8, 9, 13, 17])
    np.testing.assert_allclose(ep.dphi, [[3.0, 0.0]])
    np.testing.assert_allclose(ep.phi_human, [[12.0, 3.0]])
    np.testing.assert_allclose(ep.phi_robot, [[9.0, 3.0]])
    np.testing.assert_allclose(ep.weights[:, 0], [1, 1, 1, 1, 1, 4, 4, 4])
    np.testing.assert_allclose(ep.final_weights, [4.0, 0.0])
    np.testing.assert_allclose(ep.weights_per_update, [[4.0, 0.0]])
    assert ep.update_steps == [6]
    assert seen == list(range(1, 9))
    assert [r["in_window"] for r in ep.records] == [False, False, True, True, True] + [False] * 3
    assert [r["step"] for r in ep.records] == list(range(1, 9))
    assert [s["x"] for s in ep.human_segments[0]] == [2.0, 4.0, 6.0]
    assert [s["x"] for s in ep.robot_segments[0]] == [2.0, 3.0, 4.0]
    # The counterfactual robot sees the actual rest of the world, and plans with role "robot".
    assert [s["cars"] for s in ep.robot_segments[0]] == [20.0, 30.0, 40.0]
    roles = [role for role, _ in d.calls]
    assert roles.count("expert") == 3 and len(roles) == 8 + 3


def test_update_receives_the_correction_and_a_copy():
    calls = []

    def update(correction, theta):
        calls.append((correction.index, correction.start, correction.end, correction.words))
        theta[0] = 100.0  # must not leak into the recorded weights before the update
        return theta

    ep, _ = run(ToyDomain(), steps=12, windows=[(2, 3), (6, 8)], update=update)
    assert calls == [(0, 2, 3, "Go faster."), (1, 6, 8, "Go faster.")]
    assert [(c.start, c.end) for c in ep.corrections] == [(2, 3), (6, 8)]
    assert ep.update_steps == [4, 9]
    assert ep.weights[2, 0] == 1.0 and ep.weights[3, 0] == 100.0


@pytest.mark.parametrize("windows", [[(3, 8)], [(0, 2)], [(2, 4), (5, 6)]])
def test_windows_without_room_for_their_update_are_rejected(windows):
    with pytest.raises(ValueError, match="window"):
        run(ToyDomain(), windows=windows)
