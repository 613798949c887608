"""From what a person does with a device to a domain's control.

Every input device reports :class:`Axes` in [-1, 1] from the person's point of view
(``forward``: push/accelerate, ``right``: steer or move right, ``up``: lift); a
:class:`ControlMap` turns them into the control the domain's dynamics take.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from qlap_cli.errors import QlapError

#: Live steering at full deflection (rad/s): 0.5 turns the car ~29° a second.
LIVE_STEER_RATE = 0.5
#: How far from the road's direction a live driver may point the car (rad, 30°).
MAX_TURN = math.radians(30)


@dataclass(frozen=True)
class Axes:
    forward: float = 0.0
    right: float = 0.0
    up: float = 0.0

    def active(self, deadzone: float) -> bool:
        """Whether the person is doing anything (any axis beyond ``deadzone``)."""
        return max(abs(self.forward), abs(self.right), abs(self.up)) > deadzone

    def as_dict(self) -> dict[str, float]:
        return {"forward": self.forward, "right": self.right, "up": self.up}


class ControlMap(Protocol):
    size: int

    def control(self, axes: Axes, world: Any) -> np.ndarray:
        """The domain control for ``axes`` in ``world`` (all zero axes: the neutral input)."""


class DrivingControls:
    """Driving: ``[acceleration, heading rate]``.

    Full forward/back is ± the planner's control bound. Full right turns at ``steer_rate``
    (heading grows to the left, hence the minus): live, a gentle :data:`LIVE_STEER_RATE`, so
    a held key changes lanes instead of spinning the car. Steering further stops once the
    car points ``max_turn`` away from the road's direction, so the car stays on the road
    and in view. With no forward input the car holds its speed (acceleration cancels
    friction), so a correction that only steers does not also teach the robot to slow down.
    """

    size = 2

    def __init__(
        self,
        bound: float,
        friction: float,
        steer_rate: float | None = None,
        *,
        road_heading: float | None = None,
        max_turn: float = MAX_TURN,
    ) -> None:
        self.bound = bound
        self.friction = friction
        self.steer_rate = bound if steer_rate is None else steer_rate
        self.road_heading = road_heading
        self.max_turn = max_turn

    @classmethod
    def for_domain(cls, domain: Any) -> DrivingControls:
        cfg = domain.config
        bound = cfg.planner.control_bound
        return cls(bound, cfg.friction, min(bound, LIVE_STEER_RATE),
                   road_heading=float(cfg.ego.heading))  # fmt: skip

    @staticmethod
    def dt_of(domain: Any) -> float:
        return float(domain.config.dt)

    def control(self, axes: Axes, world: Any) -> np.ndarray:
        v = float(world.ego.v)
        acc = axes.forward * self.bound if axes.forward else self.friction * v * abs(v)
        rate = 0.0 - axes.right * self.steer_rate
        if self.road_heading is not None:
            off = float(world.ego.heading) - self.road_heading
            if abs(off) >= self.max_turn and rate * off > 0:
                rate = 0.0  # already pointing max_turn off the road: no further
        return np.array([acc, rate])


class ArmControls:
    """The robosuite arm: end-effector velocity ``[vx, vy, vz]`` (m/s, world frame).

    Seen from robosuite's front camera, the robot faces the person: pushing forward moves the
    hand away from the person (towards the robot's base, −x), right is the robot's left (+y).
    Full deflection is the transport speed bound.
    """

    size = 3

    def __init__(self, speed: float) -> None:
        self.speed = speed

    @classmethod
    def for_domain(cls, domain: Any) -> ArmControls:
        return cls(domain.task.transport.speed)

    @staticmethod
    def dt_of(domain: Any) -> float:
        return float(domain.task.dt)

    def control(self, axes: Axes, world: Any) -> np.ndarray:
        return self.speed * np.array([-axes.forward, axes.right, axes.up])


MAPS = {"driving": DrivingControls, "robosuite": ArmControls}
SIZES = {name: cls.size for name, cls in MAPS.items()}


def step_seconds(domain_name: str, domain: Any) -> float | None:
    """Seconds of one step of a built-in domain (the real-time pace), ``None`` if unknown."""
    cls = MAPS.get(domain_name)
    return None if cls is None else cls.dt_of(domain)


def control_map(domain_name: str, domain: Any) -> ControlMap:
    """The control map of a built-in domain, or a one-line error for others."""
    cls = MAPS.get(domain_name)
    if cls is None:
        raise QlapError(
            f"--input: live input has no control mapping for the '{domain_name}' domain; "
            f"use --input script:FILE (domains with one: {', '.join(MAPS)})"
        )
    return cls.for_domain(domain)
