"""The interface a domain plugin gives the generic episode loop (:mod:`qlap_cli.episode`).

A domain owns a world: the robot (the "ego") plus everything else in it. The loop never looks
inside a world or an ego state; it only hands them back to the domain. Worlds and egos must be
immutable values: the loop keeps old ones (the correction's states) and steps a copy of the
robot beside the person. ``docs/domains.md`` is the guide; :mod:`qlap_cli.boundary` checks
every answer.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Domain(Protocol):
    """A simulated task that the episode loop can drive.

    ``role`` is ``"robot"`` for the learner's planner and ``"expert"`` for the simulated
    human's; a domain may keep separate planner state (caches, warm starts) per role.
    ``render(result, path)`` is optional: it draws a :class:`qlap_cli.runner.RunResult`.
    ``control_scale`` is optional too: an array, one number per control, saying how large a
    full control is (the ``noisy`` human sizes its noise by it).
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
