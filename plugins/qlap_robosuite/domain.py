"""The robosuite domain: the paper's two-block pick-and-place, driven by the generic episode loop.

``reset`` runs the pre-transport phases (approach, grasp, lift) with direct controllers, so
episode step 1 is the first step of *transport*, the only phase the MPC plans with the learned
weights. Transport ends when the block is over Zone B; place, release and retreat follow with
direct controllers in the remaining steps (``plan`` then returns no command). Step counts are
therefore fixed per scenario and intervention windows in transport are well defined.

A world is an immutable snapshot. Real worlds carry the simulator state they were read from;
the counterfactual robot worlds of an intervention window (``with_ego``) carry only the
end-effector model's state, with the block held at the grasp offset.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from qlap_cli.api import Scenario
from qlap_robosuite.config import TABLE_TOP, TaskConfig, parse_task
from qlap_robosuite.env import Kinematics, QlapTwoBlockPickPlace
from qlap_robosuite.features import FeatureModel, Layout
from qlap_robosuite.mpc import EEModel, Planner

# The paper's phases; ``reset`` runs the first three, ``done`` holds still after release.
PHASES = ("approach", "grasp", "lift", "transport", "place", "release", "done")
TRANSPORT = "transport"

# Direct controllers: proportional gain (1/s), speed bound (m/s) and how near is "there" (m).
P_GAIN = 6.0
APPROACH_SPEED = 0.15
PLACE_SPEED = 0.1
REACHED = 0.004
HOVER = 0.08  # above the block's top before descending onto it
GRASP_STEPS = 12  # gripper closing
RELEASE_STEPS = 10  # gripper opening, before moving up and away
PHASE_LIMIT = 200  # steps before a direct phase counts as stuck
OPEN, CLOSED = -1.0, 1.0


@dataclass(frozen=True)
class EEState:
    """The end-effector model's state (position, velocity) plus the arm's joint angles."""

    p: np.ndarray
    v: np.ndarray
    q: np.ndarray


@dataclass(frozen=True)
class ArmWorld:
    """One instant of an episode.

    ``offset`` is the carried block's centre minus the end effector's, fixed at the end of
    lift. ``sim_state`` (qpos, qvel, time) is ``None`` for a counterfactual world.
    """

    layout: Layout
    model: FeatureModel
    ego: EEState
    block: np.ndarray
    offset: np.ndarray
    phase: str
    phase_step: int
    tick: int
    sim_state: tuple[np.ndarray, np.ndarray, float] | None


class RobosuiteDomain:
    """Implements :class:`qlap_cli.domain.Domain` on a robosuite Panda (OSC_POSITION)."""

    def __init__(self, task: TaskConfig, feature_names: tuple[str, ...]) -> None:
        self.task = task
        self.feature_names = feature_names
        self.ee_model = EEModel(task.dt, task.ee_model.damping, task.mpc.horizon)
        self.planner = Planner(
            self.ee_model, task.mpc.horizon, task.mpc.iterations, task.transport.speed
        )
        self._env = None
        self._kinematics = None
        self._tick = -1
        self._warm: dict[str, np.ndarray] = {}

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> RobosuiteDomain:
        """Build the domain from ``scenario.simulation``, raising a one-line ScenarioError."""
        return cls(
            parse_task(scenario.simulation, scenario.feature_names, scenario.error),
            scenario.feature_names,
        )

    @property
    def control_scale(self) -> np.ndarray:
        """The size of a full control (a Cartesian velocity): the transport speed bound."""
        return np.full(3, self.task.transport.speed)

    def live_scene(self, scenario: Scenario) -> Any:
        """``qlap play``'s picture: robosuite's front camera (qlap_robosuite.live)."""
        from qlap_robosuite.live import RobosuiteScene

        return RobosuiteScene(self, scenario)

    def live_controls(self) -> Any:
        """``qlap play``'s controls: the device's axes as an end-effector velocity."""
        from qlap_robosuite.live import ArmControls

        return ArmControls.for_domain(self)

    # --- the simulator ---------------------------------------------------------------------

    def layout(self, seed: int) -> Layout:
        """The geometry of an episode with ``seed`` (blocks jittered by the seed)."""
        return Layout.from_config(self.task, seed)

    def feature_model(self, layout: Layout) -> FeatureModel:
        return FeatureModel(
            self.feature_names,
            layout,
            self.task.features,
            joint_limits=self.env.joint_limits,
        )

    @property
    def env(self) -> QlapTwoBlockPickPlace:
        """The robosuite environment, built on first use (a few seconds)."""
        if self._env is None:
            self._env = QlapTwoBlockPickPlace(self.task, self.layout(0))
            self._kinematics = Kinematics(self._env)
        return self._env

    def _read(
        self,
        phase: str,
        phase_step: int,
        previous: np.ndarray,
        layout: Layout,
        model: FeatureModel,
        offset: np.ndarray,
    ) -> ArmWorld:
        """The simulator's current state as a world; ``previous`` is the end effector's
        position one step earlier (velocity is the step's displacement over dt, as in the
        model)."""
        env = self.env
        p = env.ee_pos
        state = env.sim.get_state()
        return ArmWorld(
            layout=layout,
            model=model,
            ego=EEState(p, (p - previous) / self.task.dt, env.joint_pos),
            block=env.block_pos,
            offset=offset,
            phase=phase,
            phase_step=phase_step,
            tick=self._tick,
            sim_state=(state.qpos.copy(), state.qvel.copy(), float(state.time)),
        )

    def _actuate(self, u: np.ndarray, grip: float) -> None:
        action = np.clip(np.asarray(u, dtype=float) / self.task.ee_model.gain, -1.0, 1.0)
        self.env.step(np.r_[action, grip])
        self._tick += 1

    def _toward(self, target: np.ndarray, speed: float) -> tuple[np.ndarray, float]:
        """A proportional velocity command toward ``target`` and the remaining distance."""
        err = target - self.env.ee_pos
        return np.clip(P_GAIN * err, -speed, speed), float(np.linalg.norm(err))

    # --- the Domain protocol ---------------------------------------------------------------

    def reset(self, seed: int) -> ArmWorld:
        """Place the blocks for ``seed`` and run approach, grasp and lift."""
        layout = self.layout(seed)
        env = self.env
        env.layout = layout
        env.reset()
        self._tick = 0
        self._warm.clear()
        model = self.feature_model(layout)
        red = layout.red_start
        above = red + [0.0, 0.0, layout.block_half[2] + HOVER]
        self._drive("approach", above, APPROACH_SPEED, OPEN)
        self._drive("approach", red, PLACE_SPEED, OPEN)
        for _ in range(GRASP_STEPS):
            self._actuate(self._toward(red, PLACE_SPEED)[0], CLOSED)
        offset = env.block_pos - env.ee_pos
        lift = np.r_[red[:2] - offset[:2], layout.carry_z - offset[2]]
        previous = self._drive("lift", lift, APPROACH_SPEED, CLOSED)
        if env.block_pos[2] < TABLE_TOP + layout.block_half[2] + 0.02:
            raise RuntimeError("the Panda failed to pick up the red block during lift")
        return self._read(TRANSPORT, 0, previous, layout, model, env.block_pos - env.ee_pos)

    def _drive(self, phase: str, target: np.ndarray, speed: float, grip: float) -> np.ndarray:
        """Run a direct phase until the end effector reaches ``target``; the last position
        before the final step comes back (for the first velocity estimate)."""
        for _ in range(PHASE_LIMIT):
            previous = self.env.ee_pos
            u, left = self._toward(target, speed)
            self._actuate(u, grip)
            if left < REACHED:
                return previous
        raise RuntimeError(f"the {phase} phase did not reach its target in {PHASE_LIMIT} steps")

    def plan(self, world: ArmWorld, weights: np.ndarray, *, role: str) -> np.ndarray:
        if world.phase != TRANSPORT:
            return np.zeros(3)  # direct controllers drive the other phases
        prev = self._warm.get(role)
        start = None if prev is None else np.concatenate((prev[1:], prev[-1:]))
        e = world.ego
        U = self.planner.plan(
            world.model,
            weights,
            e.p,
            e.v,
            e.q,
            self._kinematics.dq_dp(e.q),
            world.offset,
            start,
        )
        self._warm[role] = U
        return U[0].copy()

    def step(self, world: ArmWorld, control: np.ndarray) -> ArmWorld:
        if world.sim_state is None:
            raise ValueError("a counterfactual world has no simulator state; use step_ego")
        env = self.env
        if world.tick != self._tick:
            self._restore(world)
        previous = env.ee_pos
        lay = world.layout
        phase, n = world.phase, world.phase_step + 1
        place = np.r_[
            lay.zone_b[:2] - world.offset[:2],
            TABLE_TOP + lay.block_half[2] + 0.003 - world.offset[2],
        ]
        if phase == TRANSPORT:
            self._actuate(control, CLOSED)
            to_b = np.linalg.norm(env.block_pos[:2] - lay.zone_b[:2])
            if to_b < self.task.transport.arrive_tolerance:
                phase, n = "place", 0
        elif phase == "place":
            u, left = self._toward(place, PLACE_SPEED)
            self._actuate(u, CLOSED)
            if left < REACHED or n >= PHASE_LIMIT:
                phase, n = "release", 0
        elif phase == "release":
            # Open the gripper, then move straight up from the placed block.
            u, left = np.zeros(3), 1.0
            if n > RELEASE_STEPS:
                u, left = self._toward(np.r_[place[:2], lay.carry_z], APPROACH_SPEED)
            self._actuate(u, OPEN)
            if left < REACHED or n >= PHASE_LIMIT:
                phase, n = "done", 0
        else:
            self._actuate(np.zeros(3), OPEN)
        return self._read(phase, n, previous, lay, world.model, world.offset)

    def _restore(self, world: ArmWorld) -> None:
        qpos, qvel, time = world.sim_state
        sim = self.env.sim
        sim.data.qpos[:] = qpos
        sim.data.qvel[:] = qvel
        sim.data.time = time
        sim.forward()
        self._tick = world.tick

    def ego(self, world: ArmWorld) -> EEState:
        return world.ego

    def with_ego(self, world: ArmWorld, ego: EEState) -> ArmWorld:
        # The counterfactual arm still holds the block at the grasp offset.
        return replace(world, ego=ego, block=ego.p + world.offset, sim_state=None)

    def step_ego(self, ego: EEState, control: np.ndarray) -> EEState:
        p, v = self.ee_model.step(ego.p, ego.v, control)
        q = ego.q + self._kinematics.dq_dp(ego.q) @ (p - ego.p)
        return EEState(p, v, q)

    def features(self, world: ArmWorld) -> np.ndarray:
        return world.model.values(world.block, world.ego.v, world.ego.q)[0]

    def describe(self, world: ArmWorld) -> Mapping[str, Any]:
        e, b, lay = world.ego, world.block, world.layout
        return {
            "x": float(e.p[0]),
            "y": float(e.p[1]),
            "z": float(e.p[2]),
            "speed": float(np.linalg.norm(e.v)),
            "block_x": float(b[0]),
            "block_y": float(b[1]),
            "block_z": float(b[2]),
            "green_distance": float(np.linalg.norm(b[:2] - lay.green[:2])),
            "zone_b_distance": float(np.linalg.norm(b[:2] - lay.zone_b[:2])),
            "phase": world.phase,
        }

    def render(self, result: Any, path: Path) -> None:
        """Draw the table from above with the episode's end-effector path (PNG or GIF)."""
        from qlap_robosuite.render import draw

        draw(self.layout(result.seed), result, Path(path))
