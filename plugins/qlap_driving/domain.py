"""The driving domain: the paper's highway scenarios as a pure-numpy simulation."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from qlap_cli.scenario import Scenario
from qlap_driving import dynamics, kernel
from qlap_driving.dynamics import CarState
from qlap_driving.features import FeatureModel
from qlap_driving.planner import Planner
from qlap_driving.world import FEATURES, Obstacle, WorldConfig, parse_world


@dataclass(frozen=True)
class Layout:
    """The fixed geometry of one episode (obstacles after the seed's jitter)."""

    config: WorldConfig
    obstacles: tuple[Obstacle, ...]
    model: FeatureModel
    planner: Planner

    @property
    def cones(self) -> tuple[Obstacle, ...]:
        return tuple(o for o in self.obstacles if o.kind == "cone")

    @property
    def puddles(self) -> tuple[Obstacle, ...]:
        return tuple(o for o in self.obstacles if o.kind == "puddle")


@dataclass(frozen=True)
class DrivingWorld:
    """One instant: the ego, the other cars (rows ``[x, y, v, heading]``) and the step count."""

    layout: Layout
    ego: CarState
    cars: np.ndarray
    step: int = 0


class DrivingDomain:
    """Implements :class:`qlap_cli.domain.Domain` for lanes, cones, puddles and other cars."""

    def __init__(self, config: WorldConfig, feature_names: tuple[str, ...]) -> None:
        unknown = [n for n in feature_names if n not in FEATURES]
        if unknown:
            raise ValueError(f"unknown driving features {unknown}; choose from {FEATURES}")
        self.config = config
        self.feature_names = tuple(feature_names)
        self._warm: dict[str, np.ndarray] = {}

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> DrivingDomain:
        """Build the domain from ``scenario.simulation``, raising a one-line ScenarioError."""
        config = parse_world(scenario.simulation, scenario.feature_names, scenario.error)
        return cls(config, scenario.feature_names)

    @property
    def control_scale(self) -> np.ndarray:
        """The size of a full control (acceleration, turn rate): the planner's bound."""
        return np.full(2, self.config.planner.control_bound)

    def layout(self, seed: int) -> Layout:
        """The geometry of an episode with ``seed`` (for drawing, or to inspect the jitter)."""
        cfg = self.config
        obstacles = cfg.obstacles(seed)
        model = FeatureModel(self.feature_names, cfg, obstacles)
        planner = Planner(model, cfg.planner, dt=cfg.dt, friction=cfg.planner_friction)
        return Layout(cfg, obstacles, model, planner)

    def reset(self, seed: int) -> DrivingWorld:
        cfg = self.config
        self._warm.clear()
        heading = _float32 if cfg.fidelity.float32_headings else float
        cars = np.array(
            [(c.x, c.y, c.speed, heading(c.heading)) for c in cfg.other_cars(seed)], dtype=float
        )
        ego = CarState(cfg.ego.x, cfg.ego.y, cfg.ego.speed, heading(cfg.ego.heading))
        return DrivingWorld(self.layout(seed), ego, cars.reshape(-1, 4))

    def plan(self, world: DrivingWorld, weights: np.ndarray, *, role: str) -> np.ndarray:
        weights = np.asarray(weights, dtype=float)
        start = None
        if self.config.planner.warm_start and role in self._warm:
            prev = self._warm[role]
            start = np.concatenate((prev[1:], prev[-1:])).ravel()
        plan = world.layout.planner.plan(world.ego, world.cars, weights, start)
        if self.config.planner.warm_start:
            self._warm[role] = plan
        return plan[0].copy()

    def step(self, world: DrivingWorld, control: np.ndarray) -> DrivingWorld:
        return DrivingWorld(
            world.layout,
            self.step_ego(world.ego, control),
            dynamics.coast(world.cars, self.config.dt),
        )

    def ego(self, world: DrivingWorld) -> CarState:
        return world.ego

    def with_ego(self, world: DrivingWorld, ego: CarState) -> DrivingWorld:
        return replace(world, ego=ego)

    def step_ego(self, ego: CarState, control: np.ndarray) -> CarState:
        acc, rate = np.asarray(control, dtype=float).tolist()
        return dynamics.step(ego, acc, rate, self.config.dt, self.config.friction)

    def features(self, world: DrivingWorld) -> np.ndarray:
        with_cars = self.config.fidelity.learner_sees_cars
        return world.layout.model.values(world.ego, world.cars, with_cars=with_cars)

    def render(self, result: Any, path: Path) -> None:
        """Draw an episode (``qlap run --render``): PNG overview, or a GIF that follows the car."""
        from qlap_driving.render import render_episode

        render_episode(self, result, path)

    def describe(self, world: DrivingWorld) -> Mapping[str, Any]:
        e = world.ego
        model = world.layout.model
        # Centre distance to the nearest cone or puddle (the authors' "min_cone_distance").
        nearest = kernel.nearest(float(e.x), float(e.y), model.static_x, model.static_y)
        return {
            "x": e.x,
            "y": e.y,
            "speed": e.v,
            "heading": e.heading,
            "min_obstacle_distance": nearest,
        }


def _float32(angle: float) -> float:
    # The authors' TF graph holds pi/2 as float32 (a hair past north); at exactly north the
    # car box's corners tie and the first planned step turns differently.
    return float(np.float32(angle))
