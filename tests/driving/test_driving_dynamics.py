"""Car dynamics (driving spec §1.2) against hand computation."""

import math

import numpy as np
import pytest

from qlap_driving import dynamics
from qlap_driving.dynamics import CarState

pytestmark = pytest.mark.driving


def test_one_tick_by_hand():
    # a_tot = 1 - 0.2·0.5² = 0.95; d = 0.05 + 0.5·0.95·0.01 = 0.05475 along the OLD heading.
    out = dynamics.step(CarState(0.1, 2.0, 0.5, math.pi / 2), 1.0, 0.5, 0.1, 0.2)
    assert out.x == pytest.approx(0.1 + math.cos(math.pi / 2) * 0.05475, abs=1e-15)
    assert out.y == pytest.approx(2.05475, abs=1e-15)
    assert out.v == pytest.approx(0.595, abs=1e-15)
    assert out.heading == pytest.approx(math.pi / 2 + 0.05, abs=1e-15)


def test_friction_opposes_reverse_motion_and_nothing_is_clipped():
    out = dynamics.step(CarState(0.0, 0.0, -0.5, 0.0), -3.0, 0.0, 0.1, 0.2)
    a_tot = -3.0 + 0.2 * 0.25
    assert out.v == pytest.approx(-0.5 + a_tot * 0.1)
    assert out.x == pytest.approx(-0.05 + 0.5 * a_tot * 0.01)


def test_cruise_speed_settles_below_the_limit_under_friction():
    # Driving spec §1.3: with acc = f·v² the speed holds; the frictionless planner never does that.
    s = CarState(0.0, 0.0, 0.5, math.pi / 2)
    for _ in range(100):
        s = dynamics.step(s, 0.0, 0.0, 0.1, 0.2)
    assert s.v < 0.5


def test_other_cars_coast_at_constant_speed():
    cars = np.array([[0.14, 0.8, 0.45, math.pi / 2], [0.0, -0.2, 0.5, math.pi / 2]])
    out = dynamics.coast(cars, 0.1)
    np.testing.assert_allclose(out[:, 1], [0.845, -0.15])
    np.testing.assert_allclose(out[:, 0], cars[:, 0], atol=1e-15)
    np.testing.assert_array_equal(out[:, 2:], cars[:, 2:])
    assert cars[0, 1] == 0.8  # the input is not modified
