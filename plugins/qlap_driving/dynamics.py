"""Car dynamics (driving spec §1): state [x, y, v, heading], control [acc, heading rate].

One tick of length dt with friction f::

    a_tot  = acc - f * v * |v|
    d      = v*dt + a_tot*dt^2/2
    x, y  += (cos, sin)(heading) * d          # the OLD heading moves the car
    v     += a_tot*dt
    heading += rate*dt

Nothing is clipped: speed may go negative and is not capped.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from qlap_driving.kernel import njit


class CarState(NamedTuple):
    x: float
    y: float
    v: float
    heading: float


def step(state: CarState, acc: float, rate: float, dt: float, friction: float) -> CarState:
    """The car one tick later (plain floats: this is called a few times per step)."""
    x, y, v, h = state
    a_tot = acc - friction * v * abs(v)
    d = v * dt + 0.5 * a_tot * dt * dt
    return CarState(x + math.cos(h) * d, y + math.sin(h) * d, v + a_tot * dt, h + rate * dt)


@njit(cache=True)
def coast(cars: np.ndarray, dt: float) -> np.ndarray:
    """Other cars (rows of ``[x, y, v, heading]``) one tick later: zero control, no friction."""
    out = np.empty_like(cars)
    for i in range(cars.shape[0]):
        x, y, v, h = cars[i, 0], cars[i, 1], cars[i, 2], cars[i, 3]
        d = v * dt
        out[i, 0] = x + math.cos(h) * d
        out[i, 1] = y + math.sin(h) * d
        out[i, 2] = v
        out[i, 3] = h
    return out
