"""The robosuite domain: features on hand-placed states, the phase machine, the EE model, and a
short episode with one correction. One environment is built for the whole module."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("robosuite")
pytestmark = pytest.mark.robot

from qlap_cli import assemble, runner  # noqa: E402
from qlap_cli.scenario import EpisodeSpec  # noqa: E402
from qlap_robosuite.config import TABLE_TOP  # noqa: E402
from qlap_robosuite.domain import PHASES  # noqa: E402
from qlap_robosuite.features import FeatureModel  # noqa: E402

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "robosuite" / "two_block.yaml"
SEED = 3


@pytest.fixture(scope="module")
def scn():
    return assemble.scenario(SCENARIO)


@pytest.fixture(scope="module")
def domain(scn):
    return assemble.domain(scn)


@pytest.fixture(scope="module")
def start(domain):
    """The first transport world of seed ``SEED``."""
    return domain.reset(SEED)


@pytest.fixture(scope="module")
def model(domain, start) -> FeatureModel:
    return start.model


def phi(model, block, vel=(0.0, 0.0, 0.0), q=None):
    q = model.lo + 0.5 * (model.hi - model.lo) if q is None else q
    return dict(zip(model.names, model.values(np.array(block), np.array(vel), q)[0], strict=True))


def test_clearances_rise_from_zero_over_the_obstacle_to_one_far_away(model):
    lay = model.layout
    over_green = np.r_[lay.green[:2], lay.carry_z]
    assert phi(model, over_green)["green_clearance"] == pytest.approx(0.0, abs=1e-3)
    away = over_green + [0.0, 0.16, 0.0]
    assert phi(model, away)["green_clearance"] == pytest.approx(1.0)
    steps = [phi(model, over_green + [0.0, d, 0.0])["green_clearance"] for d in (0.03, 0.08, 0.12)]
    assert steps == sorted(steps) and 0 < steps[0] < steps[-1] < 1
    in_c = np.r_[lay.zone_c[:2], lay.carry_z]
    assert phi(model, in_c)["zone_c_clearance"] == pytest.approx(0.0, abs=1e-3)
    assert phi(model, in_c + [0.0, 0.15, 0.0])["zone_c_clearance"] == pytest.approx(1.0)


def test_collision_safety_is_zero_in_contact_and_one_with_room(model):
    lay = model.layout
    resting = np.r_[lay.zone_b[:2], TABLE_TOP + lay.block_half[2]]
    assert phi(model, resting)["collision_safety"] == pytest.approx(0.0, abs=1e-6)
    margin = model.scales.collision_margin
    assert phi(model, resting + [0, 0, margin + 0.001])["collision_safety"] == pytest.approx(1.0)
    # 2 cm above the green block's top: closer to it than to the table; S(0.02 / 0.08).
    just_above = np.r_[lay.green[:2], lay.green[2] + lay.green_half[2] + lay.block_half[2] + 0.02]
    x = 0.02 / margin  # (the gap's smoothing at zero takes 0.1 mm off it: 2e-3 below)
    assert phi(model, just_above)["collision_safety"] == pytest.approx(
        3 * x**2 - 2 * x**3, abs=2e-3
    )
    # The margin is one the arm can approach over open table too: carried 2 cm below the
    # transport height, the block's 7 cm of gap to the table is inside it.
    carried = np.r_[lay.zone_b[:2], lay.carry_z - 0.02]
    assert phi(model, carried)["collision_safety"] < 1.0


def test_speed_goal_height_and_joint_margins(model):
    lay = model.layout
    at_b = np.r_[lay.zone_b[:2], lay.carry_z]
    f = phi(model, at_b)
    assert f["block_to_target_zone"] == pytest.approx(1.0, abs=1e-3)
    assert f["height_maintain"] == pytest.approx(1.0)
    assert f["velocity"] == pytest.approx(0.0, abs=1e-3)
    assert f["joint_safety"] == pytest.approx(1.0)
    far = at_b - [model.scales.target_range, 0.0, model.scales.height_tolerance]
    assert phi(model, far)["block_to_target_zone"] == pytest.approx(0.0, abs=1e-3)
    assert phi(model, far)["height_maintain"] == pytest.approx(0.0)
    # Speed across the table over the velocity cap (0.15 m/s, above the 0.1 m/s the MPC may
    # command, so the feature never saturates in transport); climbing is not speed.
    cap = model.scales.velocity_cap
    assert phi(model, at_b, vel=(0.0, 0.05, 0.0))["velocity"] == pytest.approx(0.05 / cap, abs=1e-3)
    assert phi(model, at_b, vel=(0.06, 0.08, 0.0))["velocity"] == pytest.approx(0.1 / cap, abs=1e-3)
    assert phi(model, at_b, vel=(0.0, 0.0, 0.1))["velocity"] == pytest.approx(0.0, abs=1e-3)
    assert phi(model, at_b, vel=(0.2, 0.2, 0.0))["velocity"] == pytest.approx(1.0)
    at_limit = model.lo + 0.5 * (model.hi - model.lo)
    at_limit[3] = model.hi[3]
    assert phi(model, at_b, q=at_limit)["joint_safety"] == pytest.approx(0.0)


def test_objective_gradient_matches_finite_differences(model, rng):
    w = model.full_weights(np.array([10.0, 1, 2, 1, 25, 2, 3]))
    lay = model.layout
    B = np.r_[lay.green[:2], lay.carry_z] + rng.uniform(-0.06, 0.06, (5, 3))
    V = rng.uniform(-0.08, 0.08, (5, 3))
    Q = model.lo + rng.uniform(0.05, 0.3, (5, 7)) * (model.hi - model.lo)
    _, gB, gV, gQ = model.objective(B, V, Q, w)
    for X, g in ((B, gB), (V, gV), (Q, gQ)):
        num = np.zeros_like(X)
        for idx in np.ndindex(X.shape):
            d = np.zeros_like(X)
            d[idx] = 1e-7
            hi = model.objective(*[Y + d if Y is X else Y for Y in (B, V, Q)], w)[0]
            lo = model.objective(*[Y - d if Y is X else Y for Y in (B, V, Q)], w)[0]
            num[idx] = (hi - lo) / 2e-7
        np.testing.assert_allclose(g, num, atol=1e-4 * max(1.0, np.abs(num).max()))


def test_reset_has_lifted_the_block_and_the_ee_model_tracks_robosuite(domain, start):
    assert start.phase == "transport"
    assert start.block[2] > TABLE_TOP + start.layout.block_half[2] + 0.05
    np.testing.assert_allclose(start.block, start.ego.p + start.offset)
    world, ego = start, start.ego
    command = np.array([0.08, 0.04, 0.0])
    for _ in range(8):
        world = domain.step(world, command)
        ego = domain.step_ego(ego, command)
    # The damped second-order model the MPC plans with stays within a centimetre of the arm.
    assert np.linalg.norm(world.ego.p - ego.p) < 0.01
    assert np.abs(world.ego.q - ego.q).max() < 0.1  # radians; OSC lets the wrist drift a little
    # ... so the counterfactual robot's features (what ΔΦ subtracts) stay within 0.06 of the
    # real arm's, each on its [0, 1] scale (velocity and joint_safety differ most, ~0.04).
    modelled = domain.features(domain.with_ego(world, ego))
    assert np.abs(domain.features(world) - modelled).max() < 0.06
    assert world.phase == "transport"
    # Stepping an older world restores its simulator state first.
    first = domain.step(start, command)
    domain.step(first, command)
    again = domain.step(start, command)
    np.testing.assert_allclose(again.ego.p, first.ego.p, atol=1e-4)


def test_phases_lift_carry_and_place_the_block_without_corrections(domain, scn):
    world = domain.reset(SEED)
    phases, heights, gaps = [], [], []
    for _ in range(scn.episode.steps):
        world = domain.step(world, domain.plan(world, scn.initial_weights, role="robot"))
        phases.append(world.phase)
        heights.append(world.block[2])
        gaps.append(domain.describe(world)["green_distance"])
    order = list(dict.fromkeys(phases))
    assert order == ["transport", "place", "release", "done"] == list(PHASES[3:])
    carried = np.array(heights)[np.array(phases) == "transport"]
    assert carried.min() > TABLE_TOP + 0.08  # carried the whole way, never dropped
    lay = world.layout
    assert np.linalg.norm(world.block[:2] - lay.zone_b[:2]) < lay.zone_b[2] / 2
    assert world.block[2] == pytest.approx(TABLE_TOP + lay.block_half[2], abs=0.005)
    assert world.ego.p[2] > world.block[2] + 0.05  # let go and moved away
    # The untaught robot skims the green block (what the human will correct), and every
    # intervention window falls inside transport.
    assert min(gaps) < 0.06
    assert phases.index("place") > scn.episode.windows[-1][1]


def test_a_short_episode_with_one_correction(domain, scn, tmp_path):
    short = replace(scn, episode=EpisodeSpec(steps=26, windows=((14, 23),)))
    upd = assemble.updater("quicklap")
    lm = assemble.backend(short, "mock")
    result = runner.run(short, domain, upd, lm, utterance="Avoid the obstacle.", seed=SEED)
    ep = result.episode
    names = list(short.feature_names)
    green = names.index("green_clearance")
    assert ep.update_steps == [24]
    assert ep.dphi[0][green] > 0  # the human steered away from the green block
    assert [r["in_window"] for r in ep.records].count(True) == 10
    assert all(r["phase"] == "transport" for r in ep.records)
    assert len(ep.human_segments[0]) == len(ep.robot_segments[0]) == 10
    delta = result.final_weights - short.initial_weights
    assert delta[green] > ep.dphi[0][green]  # the words add to what the nudge showed
    assert np.abs(np.delete(delta, green)).max() < 1e-3
    again = runner.run(short, domain, upd, lm, utterance="Avoid the obstacle.", seed=SEED)
    np.testing.assert_array_equal(again.episode.features, ep.features)  # deterministic
    png = tmp_path / "episode.png"
    domain.render(result, png)
    assert png.stat().st_size > 10_000


def test_every_feature_moves_in_some_correction_of_a_phri_run(domain, scn):
    # The task tests the method, not the layout: no feature is inert. Each feature's ΔΦ is
    # clearly non-zero (above 0.005 on a sum over 10 steps) in at least one correction, and
    # the detour round the green block is paid for in Zone C clearance.
    result = runner.run(scn, domain, assemble.updater("phri"), None)
    dphi = np.array(result.episode.dphi)
    assert dphi.shape == (4, 7)
    moved = np.abs(dphi).max(axis=0)
    assert dict(zip(scn.feature_names, moved > 0.005, strict=True)) == dict.fromkeys(
        scn.feature_names, True
    )
    names = list(scn.feature_names)
    assert dphi[:, names.index("green_clearance")].max() > 0.5
    assert dphi[:, names.index("zone_c_clearance")].min() < -0.3
