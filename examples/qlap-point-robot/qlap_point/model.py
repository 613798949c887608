"""The point robot's world as pure numpy: its settings, its dynamics and its features.

The robot drives along +x from ``start``. A round obstacle sits near its path and a slow
zone (a rectangle of mud) lies across it further on; inside the zone the robot moves at
``speed_factor`` of what it commands.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from qlap_cli.fields import FieldReader

SIMULATION_KEYS = (
    "dt",
    "max_speed",
    "start",
    "path_half_width",
    "clearance",
    "obstacle",
    "slow_zone",
    "planner",
)


@dataclass(frozen=True)
class Layout:
    """Everything fixed during an episode; ``obstacle`` is already moved by the seed."""

    dt: float
    max_speed: float
    start: tuple[float, float]
    path_half_width: float
    clearance: float
    obstacle: tuple[float, float]
    radius: float
    zone_x: tuple[float, float]
    zone_y: tuple[float, float]
    speed_factor: float
    horizon: int
    headings: np.ndarray


@dataclass(frozen=True)
class Settings:
    """The scenario's ``simulation:`` block, validated; :meth:`layout` applies a seed."""

    raw: Layout
    jitter: float

    def layout(self, seed: int) -> Layout:
        # The seed moves the obstacle sideways, so seeds differ the way the paper's cones do.
        shift = np.random.default_rng(seed).uniform(-self.jitter, self.jitter)
        x, y = self.raw.obstacle
        return replace(self.raw, obstacle=(x, y + float(shift)))


def parse_settings(raw: Any, error: Callable[[str | None, str], Exception]) -> Settings:
    """Read ``simulation:``; a bad value raises ``error(field, message)`` (one line)."""
    read = FieldReader(error)
    sim = read.mapping(raw, "simulation", SIMULATION_KEYS)
    obstacle = read.mapping(
        sim.get("obstacle", {}), "simulation.obstacle", ("centre", "radius", "jitter")
    )
    zone = read.mapping(
        sim.get("slow_zone", {}), "simulation.slow_zone", ("x", "y", "speed_factor")
    )
    planner = read.mapping(
        sim.get("planner", {}), "simulation.planner", ("horizon", "headings", "max_turn_deg")
    )
    zone_x = read.numbers(zone.get("x", [6.0, 8.0]), "simulation.slow_zone.x", 2, "[from, to]")
    zone_y = read.numbers(zone.get("y", [-1.5, 0.25]), "simulation.slow_zone.y", 2, "[from, to]")
    for name, (lo, hi) in (("x", zone_x), ("y", zone_y)):
        if lo >= hi:
            raise error(
                f"simulation.slow_zone.{name}", f"must be [from, to] with from < to, not {[lo, hi]}"
            )
    turn = np.radians(
        read.number(
            planner.get("max_turn_deg", 75.0), "simulation.planner.max_turn_deg", positive=True
        )
    )
    count = read.integer(planner.get("headings", 15), "simulation.planner.headings", minimum=1)
    layout = Layout(
        dt=read.number(sim.get("dt", 0.1), "simulation.dt", positive=True),
        max_speed=read.number(sim.get("max_speed", 1.0), "simulation.max_speed", positive=True),
        start=tuple(read.numbers(sim.get("start", [0.0, 0.0]), "simulation.start", 2, "[x, y]")),
        path_half_width=read.number(
            sim.get("path_half_width", 1.0), "simulation.path_half_width", positive=True
        ),
        clearance=read.number(sim.get("clearance", 0.5), "simulation.clearance", positive=True),
        obstacle=tuple(
            read.numbers(
                obstacle.get("centre", [3.0, 0.1]), "simulation.obstacle.centre", 2, "[x, y]"
            )
        ),
        radius=read.number(
            obstacle.get("radius", 0.35), "simulation.obstacle.radius", positive=True
        ),
        zone_x=tuple(zone_x),
        zone_y=tuple(zone_y),
        speed_factor=read.number(
            zone.get("speed_factor", 0.3), "simulation.slow_zone.speed_factor", positive=True
        ),
        horizon=read.integer(planner.get("horizon", 10), "simulation.planner.horizon", minimum=1),
        headings=np.linspace(-turn, turn, count) if count > 1 else np.zeros(1),
    )
    jitter = read.number(obstacle.get("jitter", 0.1), "simulation.obstacle.jitter", minimum=0.0)
    return Settings(layout, jitter)


def in_zone(layout: Layout, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    (x0, x1), (y0, y1) = layout.zone_x, layout.zone_y
    return (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)


def move(
    layout: Layout, x: np.ndarray, y: np.ndarray, command: np.ndarray
) -> tuple[np.ndarray, ...]:
    """One tick: the commanded velocity (clipped to ``max_speed``), slowed in the zone.

    ``command`` has shape (..., 2); returns the new x, y and the velocity actually moved.
    """
    command = np.asarray(command, dtype=float)
    speed = np.linalg.norm(command, axis=-1)
    scale = np.minimum(1.0, layout.max_speed / np.maximum(speed, 1e-12))
    factor = np.where(in_zone(layout, x, y), layout.speed_factor, 1.0)
    vx = command[..., 0] * scale * factor
    vy = command[..., 1] * scale * factor
    return x + layout.dt * vx, y + layout.dt * vy, vx, vy


def features(layout: Layout, x: np.ndarray, y: np.ndarray, vx: np.ndarray) -> np.ndarray:
    """The four features at states (arrays of any one shape), stacked on the last axis.

    ``progress`` = vx / max_speed; ``path`` = 1 − (y / half width)², floored at 0;
    ``obstacle_clearance`` and ``zone_clearance`` = 1 − exp(−(gap / clearance)²), the gap being
    the distance to the obstacle's edge or to the zone (0 inside either).
    """
    ox, oy = layout.obstacle
    edge = np.maximum(np.hypot(x - ox, y - oy) - layout.radius, 0.0)
    (x0, x1), (y0, y1) = layout.zone_x, layout.zone_y
    gap = np.hypot(
        np.maximum.reduce([x0 - x, np.zeros_like(x), x - x1]),
        np.maximum.reduce([y0 - y, np.zeros_like(y), y - y1]),
    )
    return np.stack(
        [
            vx / layout.max_speed,
            np.maximum(0.0, 1.0 - (y / layout.path_half_width) ** 2),
            1.0 - np.exp(-((edge / layout.clearance) ** 2)),
            1.0 - np.exp(-((gap / layout.clearance) ** 2)),
        ],
        axis=-1,
    )


def select(values: np.ndarray, names: Sequence[str], wanted: Sequence[str]) -> np.ndarray:
    """The columns of ``values`` (last axis ordered as ``names``) in the order ``wanted``."""
    return values[..., [list(names).index(n) for n in wanted]]
