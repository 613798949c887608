"""The interface a domain plugin gives the generic episode loop (:mod:`qlap_cli.episode`).

A domain owns a world: the robot (the "ego") plus everything else in it. The loop never looks
inside a world or an ego state; it only hands them back to the domain. Worlds and egos must be
immutable values: the loop keeps old ones (the correction's states) and steps a copy of the
robot beside the person. ``docs/domains.md`` is the guide; :mod:`qlap_cli.boundary` checks
every answer.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class Axes:
    """What a person does with a live input device, each axis in [-1, 1] from their point of
    view: ``forward`` (push, accelerate), ``right`` (steer or move right), ``up`` (lift)."""

    forward: float = 0.0
    right: float = 0.0
    up: float = 0.0

    def active(self, deadzone: float) -> bool:
        """Whether the person is doing anything (any axis beyond ``deadzone``)."""
        return max(abs(self.forward), abs(self.right), abs(self.up)) > deadzone

    def as_dict(self) -> dict[str, float]:
        return {"forward": self.forward, "right": self.right, "up": self.up}


@runtime_checkable
class Domain(Protocol):
    """A simulated task that the episode loop can drive.

    ``role`` is ``"robot"`` for the learner's planner and ``"expert"`` for the simulated
    human's; a domain may keep separate planner state (caches, warm starts) per role.
    ``render(result, path)`` is optional: it draws a :class:`qlap_cli.runner.RunResult`.
    ``control_scale`` is optional too: an array, one number per control, saying how large a
    full control is (the ``noisy`` human sizes its noise by it).

    For ``qlap play`` (docs/domains.md) a domain may offer ``live_scene(scenario)``, an object
    whose ``paint(surface, world, robot_world)`` draws a world on a pygame surface (the robot's
    counterfactual world too, during a correction, else ``None``), and ``live_controls()``,
    an object with ``size`` (numbers per control), ``dt`` (seconds per step) and
    ``control(axes, world)`` turning the person's :class:`Axes` into the domain's control.
    """

    def reset(self, seed: int) -> Any:
        """The initial world for ``seed`` (all randomness of the world comes from it)."""

    def plan(self, world: Any, weights: np.ndarray, *, role: str) -> np.ndarray:
        """The control the MPC applies now, maximising weights·features over its horizon."""

    def step(self, world: Any, control: np.ndarray) -> Any:
        """The world one tick later, the ego driven by ``control`` (real dynamics)."""

    def ego(self, world: Any) -> Any:
        """The ego's state in ``world``."""

    def with_ego(self, world: Any, ego: Any) -> Any:
        """``world`` with the ego replaced by ``ego`` (for the robot's counterfactual plan)."""

    def step_ego(self, ego: Any, control: np.ndarray) -> Any:
        """The ego alone one tick later (the counterfactual rollout beside the human)."""

    def features(self, world: Any) -> np.ndarray:
        """Per-step features the learner and the metrics see: one finite number per name in
        ``scenario.feature_names``, in that order."""

    def describe(self, world: Any) -> Mapping[str, float]:
        """Scalar facts about the ego for the per-step trace (position, speed, heading, ...)."""
