"""``qlap play`` for driving: the scene drawn with pygame, top-down, the car driving up the
screen (north).

Our own drawing in highway-env's colours: grey road, white edge lines, dashed lane
dividers, yellow-orange cones, blue puddles, purple cars, the green ego, and during a
correction the robot's counterfactual as a translucent red car; and the controls a person's
device axes become (:class:`DrivingControls`). DrivingDomain offers both as ``live_scene`` and
``live_controls`` (docs/domains.md).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from qlap_cli.api import Axes

SCALE = 330.0  # pixels per simulator unit: a 0.14-wide lane is 46 px
EGO_AT = 0.85  # the ego's height on the panel (fraction from the top): more road ahead

VERGE = (96, 140, 72)
ROAD = (100, 100, 100)
LINE = (245, 245, 245)
CONE = (255, 160, 0)
PUDDLE = (60, 130, 200)
CAR = (160, 60, 200)
EGO = (50, 200, 0)
GHOST = (230, 40, 40, 140)


class DrivingScene:
    def __init__(self, domain: Any, scenario: Any) -> None:
        import pygame

        self.pg = pygame
        self.cfg = domain.config
        self.font = pygame.font.Font(None, 22)

    def paint(self, surface: Any, world: Any, robot_world: Any | None) -> None:
        pg = self.pg
        road = self.cfg.road
        width, height = surface.get_size()
        ego = world.ego
        middle = (road.left_limit + road.right_limit) / 2

        def at(x: float, y: float) -> tuple[float, float]:
            return width / 2 + (x - middle) * SCALE, height * EGO_AT - (y - ego.y) * SCALE

        surface.fill(VERGE)
        left, _ = at(road.left_limit, 0)
        right, _ = at(road.right_limit, 0)
        pg.draw.rect(surface, ROAD, (left, 0, right - left, height))
        for x in (left, right):
            pg.draw.line(surface, LINE, (x, 0), (x, height), 3)
        lanes = sorted(road.lanes)
        top_y = ego.y + height * EGO_AT / SCALE
        dash = 0.12
        for a, b in zip(lanes, lanes[1:], strict=False):
            sx, _ = at((a + b) / 2, 0)
            y = math.floor((ego.y - height / SCALE) / (2 * dash)) * 2 * dash
            while y < top_y:
                _, y0 = at(0, y)
                _, y1 = at(0, y + dash)
                pg.draw.line(surface, LINE, (sx, y0), (sx, y1), 2)
                y += 2 * dash
        for o in world.layout.obstacles:
            cx, cy = at(o.x, o.y)
            w, h = o.width * SCALE, o.height * SCALE
            if not -h < cy < height + h:
                continue
            rect = pg.Rect(0, 0, w, h)
            rect.center = (cx, cy)
            if o.kind == "cone":
                pg.draw.rect(surface, CONE, rect, border_radius=3)
                pg.draw.line(surface, LINE, rect.midleft, rect.midright, 3)
            else:
                pg.draw.ellipse(surface, PUDDLE, rect)
        length, wide = self.cfg.car_size
        for x, y, _, heading in world.cars:
            self._car(surface, at, x, y, heading, length, wide, CAR)
        if robot_world is not None:
            layer = pg.Surface((width, height), pg.SRCALPHA)
            r = robot_world.ego
            self._car(layer, at, r.x, r.y, r.heading, length, wide, GHOST)
            surface.blit(layer, (0, 0))
        self._car(surface, at, ego.x, ego.y, ego.heading, length, wide, EGO)
        speed = f"speed {ego.v:.2f} (limit {self.cfg.speed_limit:.2f})"
        surface.blit(self.font.render(speed, True, LINE), (10, height - 26))

    def _car(self, surface: Any, at: Any, x: float, y: float, heading: float,
             length: float, wide: float, colour: tuple[int, ...]) -> None:  # fmt: skip
        c, s = math.cos(heading), math.sin(heading)
        corners = []
        for u, v in ((1, 1), (1, -1), (-1, -1), (-1, 1)):
            # u along the heading, v to its left
            dx = c * u * length / 2 - s * v * wide / 2
            dy = s * u * length / 2 + c * v * wide / 2
            corners.append(at(x + dx, y + dy))
        self.pg.draw.polygon(surface, colour, corners)
        nose = at(x + c * length * 0.4, y + s * length * 0.4)
        self.pg.draw.circle(surface, (20, 20, 20), nose, 3)


#: Live steering at full deflection (rad/s): 0.5 turns the car ~29° a second.
LIVE_STEER_RATE = 0.5
#: How far from the road's direction a live driver may point the car (rad, 30°).
MAX_TURN = math.radians(30)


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
        dt: float = 0.1,
    ) -> None:
        self.dt = dt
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
                   road_heading=float(cfg.ego.heading), dt=float(cfg.dt))  # fmt: skip

    def control(self, axes: Axes, world: Any) -> np.ndarray:
        v = float(world.ego.v)
        acc = axes.forward * self.bound if axes.forward else self.friction * v * abs(v)
        rate = 0.0 - axes.right * self.steer_rate
        if self.road_heading is not None:
            off = float(world.ego.heading) - self.road_heading
            if abs(off) >= self.max_turn and rate * off > 0:
                rate = 0.0  # already pointing max_turn off the road: no further
        return np.array([acc, rate])
