"""``qlap play`` for the point robot: the field from above, and the arrow keys as a velocity.

qlap's play window asks a domain for these two through its optional ``live_scene`` and
``live_controls`` methods (qlap's docs/domains.md); pygame is imported only when a window
opens.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from qlap_cli.api import Axes
from qlap_point.model import Layout

BACKGROUND = (238, 238, 230)
PATH = (210, 225, 240)
ZONE = (200, 161, 101)
OBSTACLE = (214, 39, 40)
ROBOT = (31, 119, 180)
GHOST = (230, 40, 40, 150)
TEXT = (40, 40, 40)
MARGIN = 40  # pixels around the field


class PointScene:
    """The whole field scaled to the window: the path band (|y| ≤ path half width), the slow
    zone, the obstacle, the robot and, during a correction, where the robot would be."""

    def __init__(self, layout: Layout) -> None:
        import pygame

        self.pg = pygame
        self.layout = layout
        self.font = pygame.font.Font(None, 24)

    def paint(self, surface: Any, world: Any, robot_world: Any | None) -> None:
        pg, lay = self.pg, world.layout
        width, height = surface.get_size()
        (zx0, zx1), (zy0, zy1) = lay.zone_x, lay.zone_y
        x_lo, x_hi = min(lay.start[0], zx0) - 1.0, max(zx1, lay.obstacle[0]) + 1.5
        y_half = max(lay.path_half_width, abs(zy0), abs(zy1)) + 0.5
        scale = min((width - 2 * MARGIN) / (x_hi - x_lo), (height - 2 * MARGIN) / (2 * y_half))

        def at(x: float, y: float) -> tuple[float, float]:
            return MARGIN + (x - x_lo) * scale, height / 2 - y * scale

        surface.fill(BACKGROUND)
        left, top = at(x_lo, lay.path_half_width)
        pg.draw.rect(
            surface, PATH, (left, top, (x_hi - x_lo) * scale, 2 * lay.path_half_width * scale)
        )
        zl, zt = at(zx0, zy1)
        pg.draw.rect(surface, ZONE, (zl, zt, (zx1 - zx0) * scale, (zy1 - zy0) * scale))
        pg.draw.circle(surface, OBSTACLE, at(*lay.obstacle), lay.radius * scale)
        r = world.robot
        pg.draw.circle(surface, ROBOT, at(r.x, r.y), max(6, 0.12 * scale))
        if robot_world is not None:
            layer = pg.Surface((width, height), pg.SRCALPHA)
            g = robot_world.robot
            pg.draw.circle(layer, GHOST, at(g.x, g.y), max(6, 0.12 * scale))
            surface.blit(layer, (0, 0))
        label = f"x {r.x:.2f}  y {r.y:+.2f}  speed {float(np.hypot(r.vx, r.vy)):.2f}"
        surface.blit(self.font.render(label, True, TEXT), (MARGIN, height - MARGIN + 8))


class PointControls:
    """The person's axes as the commanded velocity ``[vx, vy]``: right moves along the path
    (+x), forward moves up the screen (+y); full deflection is the robot's top speed."""

    size = 2

    def __init__(self, max_speed: float, dt: float) -> None:
        self.max_speed = max_speed
        self.dt = dt

    def control(self, axes: Axes, world: Any) -> np.ndarray:
        return self.max_speed * np.array([axes.right, axes.forward], dtype=float)
