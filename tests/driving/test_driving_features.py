"""The six features against the reference values of driving spec §4, for every fidelity variant."""

import math

import numpy as np
import pytest

from qlap_cli.errors import ScenarioError
from qlap_driving.domain import DrivingDomain
from qlap_driving.dynamics import CarState
from qlap_driving.world import CONE_SIZE, FEATURES, parse_world

pytestmark = pytest.mark.driving

NORTH = math.pi / 2
TWO_LANES = {"lanes": [-0.14, 0.0], "lane_width": 0.14, "left_limit": -0.21, "right_limit": 0.07}
THREE_LANES = {**TWO_LANES, "lanes": [-0.14, 0.0, 0.14], "right_limit": 0.21}
FOUR_LANES = {
    "lanes": [-0.1, 0.0, 0.1, 0.2],
    "lane_width": 0.1,
    "left_limit": -0.15,
    "right_limit": 0.25,
}
AUTHORS = {
    "learner_sees_cars": True,  # so that car_distance is visible to these tests
    "planner_friction": 0.0,
    "speed_feature": "northward",
    "lane_feature": "quartic",
    "off_road_feature": "corners",
    "obstacle_lateral": "gap",
    "obstacle_skip_behind": True,
    "car_feature": "symmetric",
}


def _error(field, message):
    return ScenarioError(None, field, message)


def make(road=THREE_LANES, *, cones=(), puddles=(), cars=(), fidelity=AUTHORS, names=FEATURES):
    sim = {
        "road": road,
        "ego": {"x": 0.0},
        "cones": [list(c) for c in cones],
        "puddles": [list(p) for p in puddles],
        "cars": [list(c) for c in cars],
        "jitter": None,
        "fidelity": dict(fidelity),
    }
    return DrivingDomain(parse_world(sim, names, _error), tuple(names))


def feature(domain, name, x, y=0.0, v=0.5, heading=NORTH):
    world = domain.with_ego(domain.reset(0), CarState(x, y, v, heading))
    return float(domain.features(world)[domain.feature_names.index(name)])


CONE_H = CONE_SIZE[1]


@pytest.mark.parametrize(
    ("dx", "rel_y", "expected"),
    [
        (0.0, CONE_H / 2, 0.1156),  # in line and touching
        (0.10, CONE_H / 2, 0.9648),
        (0.14, CONE_H / 2, 0.9957),  # next lane
        (0.0, 0.2, 0.4804),
        (0.0, 0.01, 0.1156),  # alongside: the maximum penalty
    ],
)
def test_cone_distance_reference_values(dx, rel_y, expected):
    d = make(cones=[(0.0, 5.0)])
    assert feature(d, "cone_distance", -dx, 5.0 - rel_y) == pytest.approx(expected, abs=1e-4)


def test_cone_distance_is_one_once_the_centre_has_passed_and_far_ahead():
    d = make(cones=[(0.0, 5.0)])
    assert feature(d, "cone_distance", 0.0, 5.0001) == 1.0
    assert feature(d, "cone_distance", 0.0, 5.0 - 0.4 - CONE_H / 2 - 1e-6) == 1.0


def test_puddle_distance_reference_value():
    d = make(puddles=[(0.0, 5.0)])
    assert feature(d, "puddle_distance", 0.0, 5.0 - 0.021) == pytest.approx(0.1269, abs=1e-4)


def test_the_minimum_over_obstacles_counts():
    d = make(cones=[(0.14, 5.0), (0.0, 5.0)])
    assert feature(d, "cone_distance", 0.0, 5.0 - CONE_H / 2) == pytest.approx(0.1156, abs=1e-4)


@pytest.mark.parametrize(
    ("dx", "dy", "expected"), [(0.0, 0.0, -0.281), (0.10, 0.0, 0.743), (0.14, 0.0, 0.967)]
)
def test_car_distance_reference_values_counting_cars_behind(dx, dy, expected):
    d = make(cars=[(0.0, 3.0, 0.5)])
    assert feature(d, "car_distance", -dx, 3.0 - dy) == pytest.approx(expected, abs=1e-3)
    # |dy|: a car behind counts as much as one ahead.
    assert feature(d, "car_distance", 0.0, 3.2) == pytest.approx(feature(d, "car_distance", 0, 2.8))


def test_car_distance_ahead_variant_clamps_and_ignores_cars_behind():
    d = make(cars=[(0.0, 3.0, 0.5)], fidelity={**AUTHORS, "car_feature": "ahead"})
    assert feature(d, "car_distance", 0.0, 3.2) == 1.0
    on_top = feature(d, "car_distance", 0.0, 2.99)
    assert 0.0 < on_top < 0.5  # clamped at dist = 0 instead of going negative


def test_car_distance_without_other_cars_is_one_and_the_learner_can_be_blind():
    assert feature(make(), "car_distance", 0.0) == 1.0
    blind = make(cars=[(0.0, 3.0, 0.5)], fidelity={**AUTHORS, "learner_sees_cars": False})
    assert feature(blind, "car_distance", 0.0, 3.0) == 1.0


@pytest.mark.parametrize(
    ("road", "x", "expected"),
    [
        (TWO_LANES, 0.0, 0.99713),
        (TWO_LANES, -0.14, 0.99713),
        (TWO_LANES, -0.07, 1.0),
        (THREE_LANES, 0.14, 0.99713),
        (THREE_LANES, 0.0, 1.0),
        (FOUR_LANES, -0.1, 0.92437),
        (FOUR_LANES, 0.2, 0.92437),
        (FOUR_LANES, 0.0, 1.0),
    ],
)
def test_off_road_corner_test_with_buffer(road, x, expected):
    assert feature(make(road), "off_road", x) == pytest.approx(expected, abs=1e-5)


def test_off_road_is_linear_beyond_one_lane_width():
    d = make(TWO_LANES)
    amt = 0.2  # > lane width 0.14
    x = 0.07 - 0.04 - 0.0375 + amt
    assert feature(d, "off_road", x) == pytest.approx(2 - 2 * amt / 0.14)


def test_off_road_paper_variant_tests_the_centre_only():
    d = make(TWO_LANES, fidelity={**AUTHORS, "off_road_feature": "centre"})
    assert feature(d, "off_road", 0.07) == 1.0
    assert feature(d, "off_road", 0.07 + 0.07) == pytest.approx(1 - 0.25)


def test_lane_alignment_quartic_and_clipped_and_paper_quadratic():
    d = make(TWO_LANES)
    assert feature(d, "lane_alignment", -0.14) == 1.0
    assert feature(d, "lane_alignment", 0.035) == pytest.approx(1 - 0.5**4)
    assert feature(d, "lane_alignment", -0.07) == 0.0
    q = make(TWO_LANES, fidelity={**AUTHORS, "lane_feature": "quadratic"})
    assert feature(q, "lane_alignment", 0.035) == pytest.approx(1 - 0.25**2)


def test_speed_desirability_northward_and_paper_speed():
    d = make()
    assert feature(d, "speed_desirability", 0.0, v=0.5) == pytest.approx(1.0)
    assert feature(d, "speed_desirability", 0.0, v=1.0) == pytest.approx(0.0)
    assert feature(d, "speed_desirability", 0.0, v=0.5, heading=0.0) == pytest.approx(0.0)
    p = make(fidelity={**AUTHORS, "speed_feature": "speed"})
    assert feature(p, "speed_desirability", 0.0, v=0.5, heading=0.0) == pytest.approx(1.0)
    assert feature(p, "speed_desirability", 0.0, v=0.25) == pytest.approx(0.75)


def test_paper_lateral_term_uses_the_centre_distance():
    d = make(cones=[(0.0, 5.0)], fidelity={**AUTHORS, "obstacle_lateral": "centre"})
    # 1 - 1·sigmoid(-3·0.1) at dist = 0, dx = 0.1
    want = 1 - 1 / (1 + math.exp(0.3))
    assert feature(d, "cone_distance", -0.1, 5.0 - CONE_H / 2) == pytest.approx(want)


def test_two_sided_obstacles_count_behind():
    d = make(cones=[(0.0, 5.0)], fidelity={**AUTHORS, "obstacle_skip_behind": False})
    ahead = feature(d, "cone_distance", 0.0, 4.8)
    assert feature(d, "cone_distance", 0.0, 5.2) == pytest.approx(ahead)


def test_feature_order_follows_the_scenario():
    names = ("cone_distance", "speed_desirability")
    d = make(cones=[(0.0, 5.0)], names=names)
    world = d.with_ego(d.reset(0), CarState(0.0, 5.0 - CONE_H / 2, 0.5, NORTH))
    np.testing.assert_allclose(d.features(world), [0.1156, 1.0], atol=1e-4)
