"""Full 440-step episodes reproduce the authors' reference runs (driving spec §14.1-14.2)."""

import math

import numpy as np
import pytest
from paper_scenarios import ORACLE, SEED, nmse_sum, scenario

from qlap_cli.episode import SimulatedExpert, run_episode
from qlap_driving.domain import DrivingDomain

pytestmark = pytest.mark.driving

# Spec §14.1: naive pHRI (θ += 0.5·ΔΦ), seed 674346514.
REFERENCE = {
    "c": {
        "theta": [9.9914, 1.0619, 19.9822, 4.5707],
        "nmse": 0.69227,
        "paper": 0.6923,
        "dphi": [
            [-0.0099, -1.1234, -0.0122, 2.5181],
            [0.0046, -0.9729, -0.0062, 1.4449],
            [0.0003, -0.5613, -0.0096, 1.8847],
            [-0.0123, -0.2186, -0.0077, 1.2937],
        ],
        "step1": [0.99990, 1.0, 0.99675, 1.0],
    },
    "cp": {
        "theta": [4.9022, 0.4409, 9.9848, 3.1201, -0.5842],
        "nmse": 0.59549,
        "paper": 0.5955,  # this seed; the paper's 5-seed mean is 0.5941
        "dphi": [
            [-0.0513, -1.4641, -0.0266, 2.5978, -3.1806],
            [-0.0119, -1.1494, -0.0027, 1.7369, 0.0123],
            [-0.0307, 1.9365, -0.0011, 0.6896, 0.0],
            [-0.1016, -1.4412, 0.0, 1.2160, 0.0],
        ],
        "step1": [0.99990, 1.0, 0.99693, 1.0, 1.0],
    },
    "cpc3": {
        "theta": [10.1059, 0.8577, 39.9857, 2.8069, 40.0, 2.7394],
        "nmse": 0.44959,
        "paper": 0.4496,
        "dphi": [
            [-0.0135, -2.1488, -0.0230, 2.5771, 0.0, -0.5211],
            [-0.2571, -1.1361, -0.0055, 1.0368, 0.0, 0.0],
            [0.2402, 0.0001, 0.0, 0.0, 0.0, 0.0],
            [0.2421, 0.0002, 0.0, 0.0, 0.0, 0.0],
        ],
        "step1": [0.99970, 1.0, 0.99711, 1.0, 1.0, 1.0],
    },
    "cpc4": {
        "theta": [13.6350, 1.9342, 20.0, 2.6688, 50.0, 2.9298],
        "nmse": 0.31891,
        "paper": 0.3189,
        "dphi": [
            [0.3739, -1.8875, 0.0, 1.1901, 0.0, -0.1404],
            [-3.1480, -0.0030, 0.0, 2.1468, 0.0, 0.0],
            [0.0450, 0.0049, 0.0, 0.0007, 0.0, 0.0],
            [-0.0009, 0.7541, 0.0, 0.0, 0.0, 0.0],
        ],
        "step1": [0.99842, 1.0, 1.0, 1.0, 1.0, 1.0],
    },
}


def episode(name, update, *, seed=SEED, steps=None, windows=None):
    scn = scenario(name)
    domain = DrivingDomain.from_scenario(scn)
    steps = steps or scn.episode.steps
    expert = SimulatedExpert(domain, scn.demonstrator, windows or scn.episode.windows, steps)
    return run_episode(
        domain,
        seed=seed,
        initial_weights=scn.initial_weights,
        steps=steps,
        person=expert,
        update=update,
    )


def phri(correction, theta):
    return theta + 0.5 * correction.dphi


@pytest.fixture(scope="module")
def naive():
    return {name: episode(name, phri) for name in REFERENCE}


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_naive_phri_reproduces_the_authors_run(naive, name):
    ref, ep = REFERENCE[name], naive[name]
    np.testing.assert_allclose(ep.dphi, ref["dphi"], atol=2e-4)
    np.testing.assert_allclose(ep.final_weights, ref["theta"], atol=2e-4)
    nmse = nmse_sum(ep.final_weights, ORACLE[name])
    assert nmse == pytest.approx(ref["nmse"], abs=1e-4)
    assert abs(nmse - ref["paper"]) < 0.02
    np.testing.assert_allclose(ep.features[0], ref["step1"], atol=1e-5)
    assert ep.update_steps == [56, 96, 136, 176]
    # The new weights appear in the record of the update step (loop index t = k - 1).
    np.testing.assert_allclose(ep.weights[55], ep.weights_per_update[0])
    np.testing.assert_allclose(ep.weights[54], scenario(name).initial_weights)
    assert ep.features.shape == ep.weights.shape == (440, len(ref["theta"]))


@pytest.mark.parametrize("name", ["cpc3", "cpc4"])
def test_learning_and_metrics_never_see_the_other_cars(naive, name):
    car = scenario(name).feature_names.index("car_distance")
    assert naive[name].features[:, car].sum() == 440.0
    assert all(d[car] == 0.0 for d in naive[name].dphi)


def test_c_trajectory_samples(naive):
    ep = naive["c"]
    samples = {
        0: (-0.0000, -0.4502, 0.4951, 1.5772),
        10: (-0.0068, 0.0407, 0.4900, 1.5826),
        43: (-0.0084, 1.6548, 0.4828, 1.5847),
        44: (-0.0091, 1.7031, 0.4837, 1.7347),
        54: (-0.1339, 2.2072, 0.4887, 1.5899),
        100: (-0.0056, 4.4607, 0.4899, 1.5754),
        439: (-0.0075, 20.9792, 0.4899, 1.5708),
    }
    for t, want in samples.items():
        r = ep.records[t]
        np.testing.assert_allclose((r["x"], r["y"], r["speed"], r["heading"]), want, atol=1.5e-4)
    assert [r["in_window"] for r in ep.records[43:56]] == [False] + [True] * 11 + [False]
    assert len(ep.human_segments[0]) == len(ep.robot_segments[0]) == 11
    assert ep.human_segments[0][0] == ep.robot_segments[0][0]


def test_c_naive_weights_do_not_depend_on_the_seed(naive):
    other = episode("c", phri, seed=0)
    np.testing.assert_allclose(other.final_weights, naive["c"].final_weights, atol=1e-12)
    assert other.records[439]["y"] == pytest.approx(20.9612, abs=2e-4)


def quicklap_stub(d, cone):
    """Spec §14.2: the authors' formula with a fixed LLM reply (gate and μ on the cone)."""
    gate, mu, conf = np.zeros(d), np.zeros(d), np.full(d, 0.5)
    gate[cone], mu[cone], conf[cone] = 1.0, 5.0, 0.8
    beta = 1.44 * ((1 - conf) / (conf + 1e-4)) ** 2
    w_phi, w_mu = beta / (1 + beta), 1 / (1 + beta)
    return lambda c, theta: theta + gate * (w_phi * c.dphi + w_mu * mu)


@pytest.mark.parametrize(
    ("name", "cone_weights", "nmse"),
    [
        ("c", [5.7951, 10.4900, 15.1234, 19.7421], 0.1133),
        ("cpc3", [5.8000, 10.4513, 15.0385, 19.6258], 0.2091),
    ],
)
def test_quicklap_with_a_stubbed_llm(name, cone_weights, nmse):
    scn = scenario(name)
    cone = scn.feature_names.index("cone_distance")
    ep = episode(name, quicklap_stub(len(scn.feature_names), cone))
    np.testing.assert_allclose([w[cone] for w in ep.weights_per_update], cone_weights, atol=2e-4)
    others = np.delete(ep.final_weights, cone)
    np.testing.assert_array_equal(others, np.delete(scn.initial_weights, cone))
    assert nmse_sum(ep.final_weights, ORACLE[name]) == pytest.approx(nmse, abs=1e-4)


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_short_episode(name):
    ep = episode(name, phri, steps=40, windows=[(10, 20)])
    d = len(scenario(name).feature_names)
    assert ep.features.shape == (40, d) and np.all(np.isfinite(ep.features))
    assert ep.update_steps == [21] and len(ep.dphi) == 1
    assert ep.records[-1]["y"] > 1.0
    assert math.isfinite(ep.records[-1]["min_obstacle_distance"])
