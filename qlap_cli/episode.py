"""The generic episode loop: robot MPC, simulated-human interventions, and weight updates.

Step ``k`` (1-based) applies one control and then records the state it reaches (driving spec
§6). Inside an intervention window the expert drives the robot, while a counterfactual robot
rollout runs beside it from the state at the window's start. On the first step after a window
the robot's control is computed with the old weights and applied, and ``update`` is called
with ΔΦ = Φ(human states) − Φ(robot states), each Φ a sum of per-step features over the
window's states. The new weights appear in that step's record.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from qlap_cli.domain import Domain


@dataclass
class Episode:
    """Everything one episode produced; per-step arrays are indexed by ``step - 1``."""

    final_weights: np.ndarray
    weights_per_update: list[np.ndarray] = field(default_factory=list)
    dphi: list[np.ndarray] = field(default_factory=list)
    phi_human: list[np.ndarray] = field(default_factory=list)
    phi_robot: list[np.ndarray] = field(default_factory=list)
    update_steps: list[int] = field(default_factory=list)
    features: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    weights: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    records: list[dict[str, Any]] = field(default_factory=list)
    human_segments: list[list[Mapping[str, Any]]] = field(default_factory=list)
    robot_segments: list[list[Mapping[str, Any]]] = field(default_factory=list)


def run_episode(
    domain: Domain,
    *,
    seed: int,
    initial_weights: np.ndarray,
    expert_weights: np.ndarray,
    steps: int,
    windows: Sequence[tuple[int, int]],
    update: Callable[[int, np.ndarray, np.ndarray], np.ndarray],
    progress: Callable[[int], None] | None = None,
) -> Episode:
    """Run ``steps`` steps from ``domain.reset(seed)``; ``windows`` are 1-based inclusive."""
    _check_windows(windows, steps)
    window_at = {k: i for i, (a, b) in enumerate(windows) for k in range(a, b + 1)}
    update_at = {b + 1: i for i, (_, b) in enumerate(windows)}
    theta = np.array(initial_weights, dtype=float)
    expert = np.array(expert_weights, dtype=float)
    world = domain.reset(seed)
    out = Episode(final_weights=theta)
    feats, weights = [], []
    human: list[Any] = []
    robot: list[Any] = []
    robot_ego = robot_control = None
    for k in range(1, steps + 1):
        index = window_at.get(k)
        if index is not None:
            if k == windows[index][0]:
                human, robot = [], []
                robot_ego = domain.ego(world)
            else:
                robot_ego = domain.step_ego(robot_ego, robot_control)
            robot_world = domain.with_ego(world, robot_ego)
            robot_control = domain.plan(robot_world, theta, role="robot")
            control = domain.plan(world, expert, role="expert")
            human.append(world)
            robot.append(robot_world)
        else:
            control = domain.plan(world, theta, role="robot")
            closed = update_at.get(k)
            if closed is not None:
                theta = _update(domain, out, closed, k, theta, human, robot, update)
        world = domain.step(world, control)
        feats.append(domain.features(world))
        weights.append(theta.copy())
        record = dict(domain.describe(world))
        record.update(step=k, in_window=index is not None)
        out.records.append(record)
        if progress is not None:
            progress(k)
    out.features = np.array(feats)
    out.weights = np.array(weights)
    out.final_weights = theta.copy()
    return out


def _update(
    domain: Domain,
    out: Episode,
    index: int,
    k: int,
    theta: np.ndarray,
    human: list[Any],
    robot: list[Any],
    update: Callable[[int, np.ndarray, np.ndarray], np.ndarray],
) -> np.ndarray:
    phi_h = np.sum([domain.features(w) for w in human], axis=0)
    phi_r = np.sum([domain.features(w) for w in robot], axis=0)
    dphi = phi_h - phi_r
    theta = np.array(update(index, theta.copy(), dphi), dtype=float)
    out.phi_human.append(phi_h)
    out.phi_robot.append(phi_r)
    out.dphi.append(dphi)
    out.weights_per_update.append(theta.copy())
    out.update_steps.append(k)
    out.human_segments.append([dict(domain.describe(w)) for w in human])
    out.robot_segments.append([dict(domain.describe(w)) for w in robot])
    return theta


def _check_windows(windows: Sequence[tuple[int, int]], steps: int) -> None:
    last = 0
    for a, b in windows:
        if not (last < a <= b < steps):
            raise ValueError(
                f"window ({a}, {b}) must start after step {last} (the previous update) and "
                f"end before the last step {steps}, so that its update step {b + 1} exists"
            )
        last = b + 1
