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


def coast(cars: np.ndarray, dt: float) -> np.ndarray:
    """Other cars (rows of ``[x, y, v, heading]``) one tick later: zero control, no friction."""
    # Plain floats: a scenario has a handful of cars, too few for array calls to pay off.
    rows = [
        (x + math.cos(h) * (v * dt), y + math.sin(h) * (v * dt), v, h)
        for x, y, v, h in cars.tolist()
    ]
    return np.array(rows, dtype=float).reshape(-1, 4)
