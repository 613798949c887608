"""The MPC: analytic gradients against finite differences, exact repeller filtering, optimisers."""

import math
from dataclasses import replace

import numpy as np
import pytest
from paper_scenarios import SEED, scenario

from qlap_driving import kernel
from qlap_driving.domain import DrivingDomain
from qlap_driving.dynamics import CarState
from qlap_driving.world import PlannerConfig

pytestmark = pytest.mark.driving

VARIANTS = {
    "authors": {},
    "qlap-default": {
        "learner_sees_cars": True,
        "planner_friction": None,
        "car_feature": "ahead",
    },
    "paper": {
        "planner_friction": 0.2,
        "speed_feature": "speed",
        "lane_feature": "quadratic",
        "off_road_feature": "centre",
        "obstacle_lateral": "centre",
        "obstacle_skip_behind": False,
        "car_feature": "ahead",
    },
}


def domain(name: str, **fidelity) -> DrivingDomain:
    scn = scenario(name)
    base = DrivingDomain.from_scenario(scn)
    fid = replace(base.config.fidelity, **fidelity)
    return DrivingDomain(replace(base.config, fidelity=fid), scn.feature_names)


def states(rng, n):
    for _ in range(n):
        yield CarState(
            float(rng.uniform(-0.2, 0.25)),
            float(rng.uniform(1.0, 2.6)),
            float(rng.uniform(0.2, 0.6)),
            NORTH + float(rng.uniform(-0.4, 0.4)),
        )


NORTH = math.pi / 2


@pytest.mark.parametrize("variant", sorted(VARIANTS))
@pytest.mark.parametrize("name", ["c", "cp", "cpc3", "cpc4"])
def test_gradient_matches_central_differences(name, variant):
    d = domain(name, **VARIANTS[variant])
    world = d.reset(SEED)
    planner = world.layout.planner
    scn = scenario(name)
    rng = np.random.default_rng(7)
    for ego, weights in zip(
        states(rng, 8), [scn.initial_weights, scn.demonstrator] * 4, strict=True
    ):
        scene = planner.scene(ego, world.cars, weights)
        u = rng.uniform(-1.5, 1.5, 10)
        _, grad = planner.objective(u, ego, scene, weights)
        eps = 1e-6
        fd = [
            (
                planner.objective(u + e, ego, scene, weights)[0]
                - planner.objective(u - e, ego, scene, weights)[0]
            )
            / (2 * eps)
            for e in np.eye(10) * eps
        ]
        np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("name", ["cp", "cpc4"])
def test_dropping_far_repellers_changes_nothing(name):
    world = domain(name).reset(SEED)
    planner = world.layout.planner
    model = world.layout.model
    weights = scenario(name).demonstrator
    for ego in states(np.random.default_rng(3), 10):
        u = np.random.default_rng(1).uniform(-1.5, 1.5, 10)
        near = planner.scene(ego, world.cars, weights)
        every = planner.scene(ego, world.cars, weights, reach=math.inf)
        nonzero = weights[model.table[kernel.FEATURE].astype(int)] != 0
        assert len(every.columns) == nonzero.sum() > len(near.columns)
        r1, g1 = planner.objective(u, ego, near, weights)
        r2, g2 = planner.objective(u, ego, every, weights)
        assert r1 == pytest.approx(r2, abs=1e-9)
        np.testing.assert_allclose(g1, g2, atol=1e-12)


def test_one_sgd_iteration_is_a_clipped_gradient_step_from_zero():
    d = domain("c")
    world = d.reset(SEED)
    one = replace(d.config.planner, iterations=1)
    d1 = DrivingDomain(replace(d.config, planner=one), d.feature_names)
    w1 = d1.reset(SEED)
    weights = scenario("c").demonstrator
    ego = CarState(-0.009, 1.70, 0.48, 1.585)
    planner = w1.layout.planner
    _, grad = planner.objective(np.zeros(10), ego, planner.scene(ego, w1.cars, weights), weights)
    expected = np.clip(0.03 * np.array(grad), -1.5, 1.5)
    np.testing.assert_allclose(planner.plan(ego, w1.cars, weights).ravel(), expected)
    # The applied control is the plan's first row.
    control = d.plan(d.with_ego(world, ego), weights, role="robot")
    full = world.layout.planner.plan(ego, world.cars, weights)
    np.testing.assert_array_equal(control, full[0])


def test_lbfgs_finds_a_better_plan_than_ten_sgd_steps():
    d = domain("cpc3")
    world = d.reset(SEED)
    strong_cfg = replace(d.config, planner=PlannerConfig(optimizer="lbfgs", iterations=50))
    strong = DrivingDomain(strong_cfg, d.feature_names).reset(SEED).layout.planner
    weights = scenario("cpc3").demonstrator
    for ego in states(np.random.default_rng(5), 4):
        scene = world.layout.planner.scene(ego, world.cars, weights)
        sgd = world.layout.planner.plan(ego, world.cars, weights).ravel()
        best = strong.plan(ego, world.cars, weights).ravel()
        assert np.all(np.abs(best) <= 1.5)
        r_sgd = world.layout.planner.objective(sgd, ego, scene, weights)[0]
        r_best = strong.objective(best, ego, scene, weights)[0]
        assert r_best >= r_sgd - 1e-9


def test_warm_start_shifts_the_previous_plan_per_role_and_reset_forgets_it():
    d = domain("c")
    cfg = replace(d.config, planner=replace(d.config.planner, warm_start=True, iterations=1))
    warm = DrivingDomain(cfg, d.feature_names)
    weights = scenario("c").demonstrator
    world = warm.reset(SEED)
    first = warm.plan(world, weights, role="robot")
    again = warm.plan(world, weights, role="robot")
    assert not np.allclose(first, again)  # the second call starts from the shifted plan
    assert np.allclose(warm.plan(world, weights, role="expert"), first)
    world = warm.reset(SEED)
    np.testing.assert_allclose(warm.plan(world, weights, role="robot"), first)
