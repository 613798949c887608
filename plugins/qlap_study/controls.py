"""From what a person does with a device to a domain's control.

Every input device reports :class:`Axes` in [-1, 1] from the person's point of view
(``forward``: push/accelerate, ``right``: steer or move right, ``up``: lift); a
:class:`ControlMap` turns them into the control the domain's dynamics take.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from qlap_cli.api import QlapError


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

    Full forward/back is ± the planner's control bound; full right turns at ``steer_rate``
    (heading grows to the left, hence the minus). With no forward input the car holds its
    speed (acceleration cancels friction), so a correction that only steers does not also
    teach the robot to slow down.
    """

    size = 2

    def __init__(self, bound: float, friction: float, steer_rate: float | None = None) -> None:
        self.bound = bound
        self.friction = friction
        self.steer_rate = bound if steer_rate is None else steer_rate

    @classmethod
    def for_domain(cls, domain: Any) -> DrivingControls:
        cfg = domain.config
        return cls(cfg.planner.control_bound, cfg.friction)

    @staticmethod
    def dt_of(domain: Any) -> float:
        return float(domain.config.dt)

    def control(self, axes: Axes, world: Any) -> np.ndarray:
        v = float(world.ego.v)
        acc = axes.forward * self.bound if axes.forward else self.friction * v * abs(v)
        return np.array([acc, 0.0 - axes.right * self.steer_rate])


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
