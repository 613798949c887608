"""The ``point`` domain: what qlap's episode loop calls (see qlap's docs/domains.md).

Worlds are frozen dataclasses of floats, so the loop can keep old worlds and step the robot's
counterfactual copy beside the person without one changing the other.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from qlap_cli.api import QlapError, Scenario
from qlap_point import FEATURES
from qlap_point.model import Layout, Settings, features, in_zone, move, parse_settings, select


@dataclass(frozen=True)
class PointState:
    """The robot: position and the velocity it moved with on its last tick."""

    x: float
    y: float
    vx: float = 0.0
    vy: float = 0.0


@dataclass(frozen=True)
class PointWorld:
    layout: Layout
    robot: PointState


class PointDomain:
    """A point robot with a sampling MPC: it tries ``headings`` straight-line moves over
    ``horizon`` ticks and takes the first step of the one with the highest θ·ΣΦ."""

    def __init__(self, settings: Settings, feature_names: tuple[str, ...]) -> None:
        self.settings = settings
        self.feature_names = feature_names

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> PointDomain:
        return cls(parse_settings(scenario.simulation, scenario.error), scenario.feature_names)

    def reset(self, seed: int) -> PointWorld:
        layout = self.settings.layout(seed)
        return PointWorld(layout, PointState(*layout.start))

    def plan(self, world: PointWorld, weights: np.ndarray, *, role: str) -> np.ndarray:
        # Both roles plan the same way; a domain may keep per-role state (warm starts) instead.
        lay = world.layout
        commands = lay.max_speed * np.stack([np.cos(lay.headings), np.sin(lay.headings)], axis=1)
        x = np.full(len(commands), world.robot.x)
        y = np.full(len(commands), world.robot.y)
        score = np.zeros(len(commands))
        for _ in range(lay.horizon):
            x, y, vx, _ = move(lay, x, y, commands)
            score += self._features(lay, x, y, vx) @ np.asarray(weights, dtype=float)
        return commands[int(np.argmax(score))].copy()

    def step(self, world: PointWorld, control: np.ndarray) -> PointWorld:
        return replace(world, robot=self.step_ego(world.robot, control))

    def ego(self, world: PointWorld) -> PointState:
        return world.robot

    def with_ego(self, world: PointWorld, ego: PointState) -> PointWorld:
        return replace(world, robot=ego)

    def step_ego(self, ego: PointState, control: np.ndarray) -> PointState:
        # The seed moves only the obstacle, so the unseeded layout has the episode's dynamics.
        lay = self.settings.raw
        x, y, vx, vy = move(lay, np.array(ego.x), np.array(ego.y), np.asarray(control))
        return PointState(float(x), float(y), float(vx), float(vy))

    def features(self, world: PointWorld) -> np.ndarray:
        r = world.robot
        return self._features(world.layout, np.array(r.x), np.array(r.y), np.array(r.vx))

    def describe(self, world: PointWorld) -> Mapping[str, Any]:
        r = world.robot
        return {
            "x": r.x,
            "y": r.y,
            "speed": float(np.hypot(r.vx, r.vy)),
            "in_zone": bool(in_zone(world.layout, np.array(r.x), np.array(r.y))),
        }

    def render(self, result: Any, path: Path) -> None:
        """``qlap run --render out.png``: the path, the corrections, the obstacle and the zone."""
        if Path(path).suffix.lower() != ".png":
            raise QlapError(f"--render {path}: the point domain draws .png pictures only")
        from qlap_point.render import draw

        draw(self.reset(result.seed).layout, result, Path(path))

    def live_scene(self, scenario: Scenario) -> Any:
        """``qlap play``'s picture of the field (qlap_point.live)."""
        from qlap_point.live import PointScene

        return PointScene(self.settings.raw)

    def live_controls(self) -> Any:
        """``qlap play``'s controls: the arrow keys (or a joystick) as a velocity."""
        from qlap_point.live import PointControls

        lay = self.settings.raw
        return PointControls(lay.max_speed, lay.dt)

    def _features(self, lay: Layout, x: np.ndarray, y: np.ndarray, vx: np.ndarray) -> np.ndarray:
        return select(features(lay, x, y, vx), FEATURES, self.feature_names)
