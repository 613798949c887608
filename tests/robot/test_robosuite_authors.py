"""robosuite/two_block_authors: the authors' feature formulas on hand-computed states, their
planner's gradient and model, their phase machine, and the reproduced pHRI episode (one seed,
pinned against the authors' 0.14627)."""

import os
from pathlib import Path

import numpy as np
import pytest

from qlap_cli.errors import ScenarioError
from qlap_robosuite import authors_model as am
from qlap_robosuite.authors_domain import Ego, Phase, advance, direct, parse_settings

pytestmark = pytest.mark.robot

SCENARIO = (
    Path(__file__).resolve().parents[2] / "scenarios" / "robosuite" / "two_block_authors.yaml"
)
MID_JOINTS = 0.5 * (am.JOINT_LOW + am.JOINT_HIGH)
GREEN = np.array((0.05, -0.05, 0.925))


def phi(p, v=(0.0, 0.0, 0.0), q=MID_JOINTS, red=None, green=GREEN):
    p = np.array(p, dtype=float)
    red = p + (0.0, 0.0, -0.1) if red is None else np.array(red, dtype=float)
    return am.features(p, np.array(v, dtype=float), q, red, green)


def test_green_clearance_is_one_minus_exp_of_the_table_plane_distance():
    # 3-4-5: the end effector 5 cm from the green block's centre across the table, 9.5 cm above.
    f = phi(GREEN + (0.03, 0.04, 0.095))
    assert f[0] == pytest.approx(1 - np.exp(-0.15), abs=1e-7)  # 0.139292
    assert phi(GREEN + (0.0, 0.0, 0.3))[0] == pytest.approx(0.0, abs=1e-7)  # height does not count


def test_velocity_peaks_at_0_3_m_s_and_reads_0_549_at_rest():
    assert phi((0, 0, 1.02))[1] == pytest.approx(np.exp(-0.6), abs=1e-7)  # 0.548812
    assert phi((0, 0, 1.02), v=(0.18, 0.24, 0.0))[1] == pytest.approx(1.0)
    assert phi((0, 0, 1.02), v=(0.5, 0.0, 0.0))[1] == pytest.approx(np.exp(-0.4), abs=1e-7)


def test_collision_is_one_beyond_10_cm_and_exponential_inside():
    assert phi(GREEN + (0.06, 0.08, 0.0))[2] == 1.0  # exactly 0.1 away
    assert phi(GREEN + (0.0, 0.0, 0.05))[2] == pytest.approx(np.exp(-0.5), abs=1e-7)


def test_joint_safety_is_one_minus_the_mean_exponential_margin():
    assert phi((0, 0, 1.02))[3] == pytest.approx(1 - np.exp(-2.5), abs=1e-7)  # 0.917915
    at_limit = MID_JOINTS.copy()
    at_limit[0] = am.JOINT_LOW[0]
    expected = 1 - (np.exp(0.0) + 6 * np.exp(-2.5)) / 7
    assert phi((0, 0, 1.02), q=at_limit)[3] == pytest.approx(expected, abs=1e-7)


def test_block_to_zone_uses_the_red_block_and_zone_b_at_0_1_0_3():
    red = am.ZONE_B + (0.06, -0.08, 0.5)  # 10 cm from Zone B in the plane
    assert phi((0, 0, 1.02), red=red)[4] == pytest.approx(np.exp(-0.3), abs=1e-7)


def test_zone_c_clearance_is_three_dimensional_and_height_peaks_at_1_02():
    above_c = am.ZONE_C + (0.0, 0.0, 0.1)
    assert phi(above_c)[5] == pytest.approx(1 - np.exp(-0.3), abs=1e-7)
    assert phi((0, 0, 1.12))[6] == pytest.approx(np.exp(-0.5), abs=1e-7)
    assert phi((0, 0, 1.02))[6] == 1.0


def test_the_planner_model_is_their_damped_step_repeated():
    model = am.Rollout.build(4)
    rng = np.random.default_rng(0)
    U, p, v = rng.uniform(-0.15, 0.15, (4, 3)), np.array((0.1, 0.2, 1.0)), np.array((0.01, 0, 0))
    P = p + model.cp[:, None] * v + model.Mp @ U
    for t in range(4):
        p, v = am.model_step(p, v, U[t], am.PLANNER_DAMPING)
        np.testing.assert_allclose(P[t], p, atol=1e-12)


def test_the_planner_gradient_matches_finite_differences():
    model = am.Rollout.build(8)
    theta = np.array((15.0, 3.0, 1.0, 1.0, 20.0, -10.0, 1.0))
    rng = np.random.default_rng(1)
    U = rng.uniform(-0.15, 0.15, (8, 3))
    p0, red0 = np.array((-0.05, -0.1, 1.01)), np.array((-0.05, -0.1, 0.99))
    args = (model, theta, p0, np.zeros(3), red0, GREEN, MID_JOINTS)
    _, grad = am.objective(U, *args)
    numeric = np.zeros_like(U)
    for i in np.ndindex(U.shape):
        dU = np.zeros_like(U)
        dU[i] = 1e-6
        numeric[i] = (am.objective(U + dU, *args)[0] - am.objective(U - dU, *args)[0]) / 2e-6
    np.testing.assert_allclose(grad, numeric, rtol=1e-5, atol=1e-8)


def test_the_phase_machine_returns_the_old_phases_subgoal_on_a_transition():
    red = np.array((-0.2, -0.3, 0.92))
    ego = Ego(red + (0.05, 0.0, 0.2), np.zeros(3), red)  # 5 cm off in the plane: < 8 cm
    phase, goal, grip = advance(Phase(), ego, 1)
    assert phase.name == "descend"
    np.testing.assert_allclose(goal, red + (0, 0, 0.15))
    assert grip == -1.0
    grasp = Phase("grasp", grasp_start=10)
    assert advance(grasp, ego, 90)[0].name == "grasp"  # 80 steps are not yet "> 80"
    assert advance(grasp, ego, 91)[0].name == "lift"


def test_direct_control_is_a_unit_vector_times_speed_a_tenth_inside_1_cm():
    p = np.zeros(3)
    np.testing.assert_allclose(direct(np.array((0.3, 0.4, 0.0)), p, 0.1), (0.06, 0.08, 0.0))
    np.testing.assert_allclose(direct(np.array((0.005, 0.0, 0.0)), p, 0.1), (0.01, 0.0, 0.0))
    np.testing.assert_allclose(direct(np.array((0.0005, 0.0, 0.0)), p, 0.1), np.zeros(3))


def _error(field, message):
    return ScenarioError("s.yaml", field, message)


def test_a_bad_velocity_option_names_the_field_and_the_choices():
    with pytest.raises(ScenarioError, match=r"simulation\.ee_velocity: .*observed_zero, measured"):
        parse_settings({"ee_velocity": "fast"}, _error)
    assert parse_settings({"ee_velocity": "measured"}, _error).ee_velocity == "measured"


# The reproduction. The authors' values (robosuite_spec.md §14) and qlap's, per simulator
# version (docs/robosuite.md); an episode takes about a minute on a busy machine, so only the
# first paper seed runs unless QLAP_TEST_ALL_SEEDS=1.
AUTHORS_PHRI = {
    674346514: 0.14627,
    471280259: 0.14625,
    690665480: 0.14630,
    328398200: 0.14627,
    995266854: 0.14624,
}
REPRODUCED_PHRI = {
    ("1.5.2", "3.9.0"): {
        674346514: 0.14628773305273302,
        471280259: 0.14626750779557066,
        690665480: 0.14627343313186386,
        328398200: 0.14627720593699012,
        995266854: 0.14623906656835586,
    },
    ("1.5.1", "3.3.0"): {
        674346514: 0.14627326623136733,
        471280259: 0.14625712738989896,
        690665480: 0.14630226713087588,
        328398200: 0.1462768172149648,
        995266854: 0.1462419795419243,
    },
}


@pytest.mark.parametrize("seed", list(AUTHORS_PHRI))
def test_phri_reproduces_the_authors_nmse_on_the_paper_seeds(seed):
    if seed != 674346514 and not os.environ.get("QLAP_TEST_ALL_SEEDS"):
        pytest.skip("one seed by default; QLAP_TEST_ALL_SEEDS=1 runs all five")
    mujoco = pytest.importorskip("mujoco")
    robosuite = pytest.importorskip("robosuite")
    from qlap_cli import assemble, metrics, runner

    scn = assemble.scenario(SCENARIO)
    result = runner.run(scn, assemble.domain(scn), assemble.updater("phri"), None, seed=seed)
    nmse = metrics.nmse(result.final_weights, scn.ground_truth)
    assert abs(nmse - AUTHORS_PHRI[seed]) < 1e-4
    pinned = REPRODUCED_PHRI.get((robosuite.__version__, mujoco.__version__), {})
    if seed in pinned:
        assert nmse == pytest.approx(pinned[seed], abs=1e-9)
    if seed == 674346514:
        # The spec's table (§14): 0.102, 0.846, 1, 1, 20.044, 0.012, 0.996 (three decimals;
        # height within 0.005: it is the simulator version's part, docs/robosuite.md).
        spec = np.array((0.102, 0.846, 1.0, 1.0, 20.044, 0.012, 0.996))
        tolerance = np.array((2e-3, 1e-3, 0.0, 0.0, 1e-3, 1e-3, 5e-3))
        off = np.abs(result.final_weights - spec)
        assert (off <= tolerance).all(), dict(zip(scn.feature_names, off.round(4), strict=True))


def test_fast_step_gives_robosuites_step_to_rounding():
    pytest.importorskip("robosuite")
    from qlap_robosuite.authors_env import AuthorsTwoBlock

    env = AuthorsTwoBlock()
    actions = [np.r_[0.1, -0.05, 0.02, 0, 0, 0, -1.0]] * 4 + [np.r_[0, 0.1, -0.1, 0, 0, 0, 1.0]] * 4
    runs = []
    for step in (env.step, env.fast_step):
        env.reset_seeded(674346514)
        states = []
        for action in actions:
            step(action)
            states.append(np.r_[env.sim.data.qpos, env.sim.data.qvel, env.sim.data.ctrl])
        runs.append(np.array(states))
    # Not bit for bit (numpy's dot products may round differently), but within 1e-12.
    np.testing.assert_allclose(runs[1], runs[0], rtol=0, atol=1e-12)
