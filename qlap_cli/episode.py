"""The generic episode loop: robot MPC, a person's corrections, and weight updates.

Step ``k`` (1-based) applies one control and then records the state it reaches (driving spec
§6). At every step the :class:`Person` is asked first whether they take over; consecutive steps
in which they do form one correction. While they correct, their control drives the robot and a
counterfactual robot rollout runs beside it from the state at the correction's start. On the
first step after a correction the robot's control is computed with the old weights and applied,
and ``update`` is called with the :class:`Correction`: ΔΦ = Φ(human states) − Φ(robot states),
each Φ a sum of per-step features over the correction's states, and the person's words. The
new weights appear in that step's record. A correction still going on at the last step is never
applied.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from qlap_cli.domain import Domain


class Person(Protocol):
    """Whoever corrects the robot: a simulated human, a script, or someone at the keyboard."""

    def act(self, step: int, world: Any) -> np.ndarray | None:
        """The control the person applies at ``step`` (1-based), or ``None`` when not correcting."""

    def says(self, index: int, dphi: np.ndarray) -> str | None:
        """The words that go with correction ``index`` (0-based), ``None`` for silence."""


@dataclass(frozen=True)
class Correction:
    """One finished correction, as the update rule receives it (steps 1-based, inclusive)."""

    index: int
    start: int
    end: int
    dphi: np.ndarray
    words: str | None


class SimulatedExpert:
    """The paper's simulated human: in fixed windows, drives with ``weights`` through the
    domain's own planner (``role="expert"``), and says ``utterance`` about every correction."""

    def __init__(
        self,
        domain: Domain,
        weights: np.ndarray,
        windows: Sequence[tuple[int, int]],
        steps: int,
        utterance: str | None = None,
    ) -> None:
        check_windows(windows, steps)
        self.domain = domain
        self.weights = np.array(weights, dtype=float)
        self.windows = tuple((int(a), int(b)) for a, b in windows)
        self.utterance = utterance
        self._window_at = {k: i for i, (a, b) in enumerate(self.windows) for k in range(a, b + 1)}

    def window(self, step: int) -> int | None:
        """The index of the window ``step`` lies in, or ``None`` outside every window."""
        return self._window_at.get(step)

    def act(self, step: int, world: Any) -> np.ndarray | None:
        if step not in self._window_at:
            return None
        return self.domain.plan(world, self.weights, role="expert")

    def says(self, index: int, dphi: np.ndarray) -> str | None:
        return self.utterance


class Bystander:
    """Someone who never corrects or speaks: the robot runs on its weights alone (a replay)."""

    def act(self, step: int, world: Any) -> np.ndarray | None:
        return None

    def says(self, index: int, dphi: np.ndarray) -> str | None:
        return None


@dataclass(frozen=True)
class Moment:
    """What an observer of the loop (a window, a recorder) sees after step ``step``.

    ``weights`` are the weights after this step's update, if it had one; ``robot_world`` is,
    during a correction, the robot's counterfactual world at the start of the step.
    """

    step: int
    world: Any
    weights: np.ndarray
    correcting: bool
    robot_world: Any | None = None


@dataclass
class Episode:
    """Everything one episode produced; per-step arrays are indexed by ``step - 1``."""

    final_weights: np.ndarray
    weights_per_update: list[np.ndarray] = field(default_factory=list)
    dphi: list[np.ndarray] = field(default_factory=list)
    phi_human: list[np.ndarray] = field(default_factory=list)
    phi_robot: list[np.ndarray] = field(default_factory=list)
    update_steps: list[int] = field(default_factory=list)
    corrections: list[Correction] = field(default_factory=list)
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
    steps: int,
    person: Person,
    update: Callable[[Correction, np.ndarray], np.ndarray],
    progress: Callable[[int], None] | None = None,
    observe: Callable[[Moment], None] | None = None,
) -> Episode:
    """Run ``steps`` steps from ``domain.reset(seed)``, ``person`` correcting; ``observe``
    is shown every step's :class:`Moment`."""
    theta = np.array(initial_weights, dtype=float)
    world = domain.reset(seed)
    out = Episode(final_weights=theta)
    feats, weights = [], []
    human: list[Any] = []
    robot: list[Any] = []
    start = 0
    robot_ego = robot_control = robot_world = None
    for k in range(1, steps + 1):
        control = person.act(k, world)
        correcting = control is not None
        if correcting:
            if not human:
                start = k
                robot_ego = domain.ego(world)
            else:
                robot_ego = domain.step_ego(robot_ego, robot_control)
            robot_world = domain.with_ego(world, robot_ego)
            robot_control = domain.plan(robot_world, theta, role="robot")
            human.append(world)
            robot.append(robot_world)
        else:
            control = domain.plan(world, theta, role="robot")
            if human:
                theta = _update(domain, person, out, (start, k - 1), theta, human, robot, update)
                human, robot = [], []
        world = domain.step(world, control)
        feats.append(domain.features(world))
        weights.append(theta.copy())
        record = dict(domain.describe(world))
        record.update(step=k, in_window=correcting)
        out.records.append(record)
        if progress is not None:
            progress(k)
        if observe is not None:
            observe(Moment(k, world, theta.copy(), correcting, robot_world if correcting else None))
    out.features = np.array(feats)
    out.weights = np.array(weights)
    out.final_weights = theta.copy()
    return out


def _update(
    domain: Domain,
    person: Person,
    out: Episode,
    steps: tuple[int, int],
    theta: np.ndarray,
    human: list[Any],
    robot: list[Any],
    update: Callable[[Correction, np.ndarray], np.ndarray],
) -> np.ndarray:
    phi_h = np.sum([domain.features(w) for w in human], axis=0)
    phi_r = np.sum([domain.features(w) for w in robot], axis=0)
    dphi = phi_h - phi_r
    index = len(out.corrections)
    correction = Correction(index, steps[0], steps[1], dphi, person.says(index, dphi.copy()))
    theta = np.array(update(correction, theta.copy()), dtype=float)
    out.corrections.append(correction)
    out.phi_human.append(phi_h)
    out.phi_robot.append(phi_r)
    out.dphi.append(dphi)
    out.weights_per_update.append(theta.copy())
    out.update_steps.append(steps[1] + 1)
    out.human_segments.append([dict(domain.describe(w)) for w in human])
    out.robot_segments.append([dict(domain.describe(w)) for w in robot])
    return theta


def check_windows(windows: Sequence[tuple[int, int]], steps: int) -> None:
    """Raise ``ValueError`` unless each window ends before the next starts and leaves its
    update step (the step after it) inside the episode."""
    last = 0
    for a, b in windows:
        if not (last < a <= b < steps):
            raise ValueError(
                f"window ({a}, {b}) must start after step {last} (the previous update) and "
                f"end before the last step {steps}, so that its update step {b + 1} exists"
            )
        last = b + 1
