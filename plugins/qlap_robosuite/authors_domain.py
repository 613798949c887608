"""The authors' robosuite experiment as a qlap domain (``robosuite_authors``).

A reproduction of the facts of the MIT-CLEAR-Lab QuickLAP repository's
``robosuite_experiments/`` folder (robosuite_spec.md; their code is not copied): 1200 control
steps at 20 Hz, the arm's own phase machine (approach, descend, grasp, lift, transport,
place_descend, release, retract) with direct control outside transport, their MPC in
transport, and their counterfactual robot in a correction window.

The phase machine is a pure function of a world (:func:`advance`): ``plan`` runs it to choose
the action, ``step`` runs it again on the same world to carry the new phase into the next one,
as their arm's action query does once. Step ``k`` of the generic loop is their arm timestep
``k`` (their counter is incremented at the start of each action query), so their window
``(780, 790)`` is the scenario's ``[780, 790]``.

Defects of their code kept here, each with a named option in ``simulation:`` that corrects it
(docs/robosuite.md):

- ``ee_velocity: observed_zero`` — their observation reads ``robot0_eef_vel``, a key robosuite
  does not have, with a zero fallback: every real state has velocity 0, so the velocity feature
  is a constant 0.549 on real states and the MPC always plans from rest. ``measured`` reads
  MuJoCo's end-effector velocity instead.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from qlap_cli.fields import FieldReader
from qlap_cli.scenario import Scenario
from qlap_robosuite import authors_model as am

EE_VELOCITY = ("observed_zero", "measured")
ROBOT_BOUND, EXPERT_BOUND, APPLIED_BOUND = 0.15, 0.20, 0.15
ROBOT_SPEED, EXPERT_SPEED = 0.1, 0.15  # direct control, in OSC action units
NEAR_GOAL_SPEED = 0.08
GRASP_WAIT, RELEASE_WAIT = 80, 40
OPEN, CLOSED = -1.0, 1.0
# Phases whose controls do not depend on the weights: replayed from memory per seed.
BEFORE_TRANSPORT = ("approach", "descend", "grasp", "lift")
REMEMBERED_SEEDS = 8


@dataclass(frozen=True)
class AuthorsSettings:
    ee_velocity: str = "observed_zero"
    mpc: am.PlannerSettings = am.PlannerSettings()


def parse_settings(raw: Any, error) -> AuthorsSettings:
    """The ``simulation:`` block of a ``robosuite_authors`` scenario."""
    r = FieldReader(error)
    sim = r.mapping(raw if raw is not None else {}, "simulation", ("ee_velocity", "mpc"))
    d = AuthorsSettings()
    vel = r.choice(sim.get("ee_velocity", d.ee_velocity), "simulation.ee_velocity", EE_VELOCITY)
    mpc = sim.get("mpc") or {}
    r.mapping(mpc, "simulation.mpc", ("horizon", "iterations", "learning_rate", "start_noise"))
    m = am.PlannerSettings(
        horizon=r.integer(mpc.get("horizon", d.mpc.horizon), "simulation.mpc.horizon", minimum=1),
        iterations=r.integer(
            mpc.get("iterations", d.mpc.iterations), "simulation.mpc.iterations", minimum=0
        ),
        learning_rate=r.number(
            mpc.get("learning_rate", d.mpc.learning_rate),
            "simulation.mpc.learning_rate",
            positive=True,
        ),
        start_noise=r.number(
            mpc.get("start_noise", d.mpc.start_noise), "simulation.mpc.start_noise", minimum=0.0
        ),
    )
    return AuthorsSettings(ee_velocity=vel, mpc=m)


@dataclass(frozen=True)
class Phase:
    """The arm's phase machine state: the phase, when grasp/release began (arm timestep) and
    the block position stored at the grasp."""

    name: str = "approach"
    grasp_start: int | None = None
    release_start: int | None = None
    grasp_block: np.ndarray | None = None


@dataclass(frozen=True)
class Ego:
    """What the authors' observation says about the arm: end-effector position and velocity
    and the red block (the counterfactual robot carries all three)."""

    p: np.ndarray
    v: np.ndarray
    red: np.ndarray


@dataclass(frozen=True)
class World:
    """One observation plus the phase machine; ``sim_state`` (the simulator's snapshot) is
    ``None`` for a counterfactual."""

    ego: Ego
    q: np.ndarray
    green: np.ndarray
    phase: Phase
    tick: int
    sim_state: tuple[np.ndarray, np.ndarray] | None


def advance(phase: Phase, ego: Ego, timestep: int) -> tuple[Phase, np.ndarray, float]:
    """Their phase machine at arm timestep ``timestep``: the new phase, and the subgoal and
    gripper of the phase it was in (their query returns the old phase's subgoal; whether to
    plan is then decided by the new phase)."""
    p, red, name = ego.p, ego.red, phase.name
    if name == "approach":
        goal, grip = red + (0, 0, 0.15), OPEN
        if np.linalg.norm(p[:2] - red[:2]) < 0.08:
            phase = replace(phase, name="descend")
    elif name == "descend":
        goal, grip = red.copy(), OPEN
        if np.linalg.norm(p - goal) < 0.02:
            phase = replace(phase, name="grasp", grasp_start=timestep, grasp_block=red.copy())
    elif name == "grasp":
        goal, grip = p.copy(), CLOSED
        if timestep - phase.grasp_start > GRASP_WAIT:
            phase = replace(phase, name="lift")
    elif name == "lift":
        goal, grip = phase.grasp_block + (0, 0, 0.20), CLOSED
        if p[2] > phase.grasp_block[2] + 0.15:
            phase = replace(phase, name="transport")
    elif name == "transport":
        goal, grip = am.ZONE_B + (0, 0, 0.15), CLOSED
        if np.linalg.norm(red[:2] - am.ZONE_B[:2]) < 0.10:
            phase = replace(phase, name="place_descend")
    elif name == "place_descend":
        goal, grip = am.ZONE_B + (0, 0, 0.03), CLOSED
        if np.linalg.norm(p - goal) < 0.05:
            phase = replace(phase, name="release", release_start=timestep)
    elif name == "release":
        goal, grip = p.copy(), OPEN
        if timestep - phase.release_start > RELEASE_WAIT:
            phase = replace(phase, name="retract")
    else:
        goal, grip = am.ZONE_B + (0, 0, 0.20), OPEN
    return phase, goal, grip


def direct(goal: np.ndarray, p: np.ndarray, speed: float) -> np.ndarray:
    """Their direct controller: ``speed`` toward ``goal``, a tenth of it inside 1 cm, nothing
    inside 1 mm."""
    d = goal - p
    n = float(np.linalg.norm(d))
    if n > 0.01:
        return d / n * speed
    if n > 0.001:
        return d / n * speed * 0.1
    return np.zeros(3)


class AuthorsDomain:
    """Implements :class:`qlap_cli.domain.Domain` for the authors' experiment."""

    def __init__(self, settings: AuthorsSettings, *, fast: bool = True) -> None:
        self.settings = settings
        self.fast = fast  # AuthorsTwoBlock.fast_step (same bits) instead of robosuite's step
        self.rollout = am.Rollout.build(settings.mpc.horizon)
        self._env = None
        self._tick = -1
        self._rng = np.random.RandomState(0)
        self._cache: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        # Per seed, the steps before transport: {tick: (world, control, next world)}. They
        # are the same for every learner, so a second episode with the seed (the replay, the
        # next rule) takes them from here instead of simulating them again.
        self._before: dict[int, dict[int, tuple[World, bytes, World]]] = {}
        self._seed: int | None = None

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> AuthorsDomain:
        return cls(parse_settings(scenario.simulation, scenario.error))

    @property
    def control_scale(self) -> np.ndarray:
        return np.full(3, APPLIED_BOUND)

    @property
    def env(self):
        if self._env is None:
            from qlap_robosuite.authors_env import AuthorsTwoBlock

            self._env = AuthorsTwoBlock()
        return self._env

    def _read(self, phase: Phase) -> World:
        env = self.env
        v = env.ee_vel if self.settings.ee_velocity == "measured" else np.zeros(3)
        return World(
            ego=Ego(env.ee_pos, v, env.red_pos),
            q=env.joint_pos,
            green=env.green_pos,
            phase=phase,
            tick=self._tick,
            sim_state=env.snapshot(),
        )

    def reset(self, seed: int) -> World:
        """Place the blocks as their run with ``seed`` does; the MPC's random starts then
        come from a generator seeded with ``seed`` again (their arm re-seeds NumPy)."""
        self._rng = np.random.RandomState(seed)
        self._cache.clear()
        self._seed = seed
        remembered = self._before.get(seed)
        if remembered:
            return remembered[0][0]
        if len(self._before) >= REMEMBERED_SEEDS:
            self._before.pop(next(iter(self._before)))
        self._before[seed] = {}
        self.env.reset_seeded(seed)
        self._tick = 0
        return self._read(Phase())

    def plan(self, world: World, weights: np.ndarray, *, role: str) -> np.ndarray:
        expert = role == "expert"
        phase, goal, _ = advance(world.phase, world.ego, world.tick + 1)
        if phase.name == "transport":
            return self._transport(world, goal, weights, role)
        if phase.name in ("grasp", "release"):
            return np.zeros(3)
        return direct(goal, world.ego.p, EXPERT_SPEED if expert else ROBOT_SPEED)

    def _transport(self, world: World, goal: np.ndarray, weights: np.ndarray, role: str):
        e = world.ego
        if np.linalg.norm(e.red[:2] - am.ZONE_B[:2]) < 0.08:  # unreachable: transport ends at 10 cm
            d = goal - e.p
            n = float(np.linalg.norm(d))
            return d / n * NEAR_GOAL_SPEED if n > 0.01 else np.zeros(3)
        bound = EXPERT_BOUND if role == "expert" else ROBOT_BOUND
        key = np.concatenate((e.p, e.v, e.red, world.green))
        cached = self._cache.get(role)
        if cached is not None and np.allclose(key, cached[0]):
            U = cached[1]  # their planner skips a state it has just planned for
        else:
            s = self.settings.mpc
            start = self._rng.uniform(-s.start_noise, s.start_noise, size=s.horizon * 3)
            U = am.plan(
                s, self.rollout, weights, start.reshape(s.horizon, 3), bound,
                e.p, e.v, e.red, world.green, world.q,
            )  # fmt: skip
            self._cache[role] = (key, U)
        if np.isnan(U[0]).any():
            return np.zeros(3)
        return np.clip(np.clip(U[0], -bound, bound), -APPLIED_BOUND, APPLIED_BOUND)

    def step(self, world: World, control: np.ndarray) -> World:
        if world.sim_state is None:
            raise ValueError("a counterfactual world has no simulator state; use step_ego")
        control = np.asarray(control, dtype=float)
        before = self._before.get(self._seed, {})
        known = before.get(world.tick)
        if known is not None and known[0] is world and known[1] == control.tobytes():
            return known[2]
        env = self.env
        if world.tick != self._tick:
            env.restore(world.sim_state)
            self._tick = world.tick
        phase, _, grip = advance(world.phase, world.ego, world.tick + 1)
        action = np.zeros(7)
        action[:3] = control
        action[6] = grip
        if self.fast:
            env.fast_step(action)
        else:
            env.step(action)
        self._tick += 1
        after = self._read(phase)
        if world.phase.name in BEFORE_TRANSPORT and world.tick == len(before):
            before[world.tick] = (world, control.tobytes(), after)
        return after

    def ego(self, world: World) -> Ego:
        return world.ego

    def with_ego(self, world: World, ego: Ego) -> World:
        # Joints and the green block are copied from the real observation.
        return replace(world, ego=ego, sim_state=None)

    def step_ego(self, ego: Ego, control: np.ndarray) -> Ego:
        """Their counterfactual: the model function with its default damping 0.5 (the planner
        uses 0.8), the block keeping its offset to the end effector."""
        p, v = am.model_step(
            ego.p, ego.v, np.asarray(control, dtype=float), am.COUNTERFACTUAL_DAMPING
        )
        return Ego(p, v, p + (ego.red - ego.p))

    def features(self, world: World) -> np.ndarray:
        e = world.ego
        return am.features(e.p, e.v, world.q, e.red, world.green)

    def describe(self, world: World) -> Mapping[str, Any]:
        e = world.ego
        return {
            "x": float(e.p[0]),
            "y": float(e.p[1]),
            "z": float(e.p[2]),
            "speed": float(np.linalg.norm(e.v)),
            "block_x": float(e.red[0]),
            "block_y": float(e.red[1]),
            "block_z": float(e.red[2]),
            "green_distance": float(np.linalg.norm(e.p[:2] - world.green[:2])),
            "zone_b_distance": float(np.linalg.norm(e.red[:2] - am.ZONE_B[:2])),
            "phase": world.phase.name,
        }
