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

from qlap_cli.api import FieldReader

#: The sub-blocks of ``simulation:`` and their keys.
BLOCKS = {
    "obstacle": ("centre", "radius", "jitter"),
    "slow_zone": ("x", "y", "speed_factor"),
    "planner": ("horizon", "headings", "max_turn_deg"),
}
SIMULATION_KEYS = ("dt", "max_speed", "start", "path_half_width", "clearance", *BLOCKS)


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
    blocks = {"": sim}
    for name, keys in BLOCKS.items():
        blocks[name] = read.mapping(sim.get(name, {}), f"simulation.{name}", keys)

    def value(path: str, default: Any) -> tuple[Any, str]:
        block, _, key = path.rpartition(".")
        return blocks[block].get(key, default), f"simulation.{path}"

    def number(path: str, default: float, **limits: Any) -> float:
        return read.number(*value(path, default), **limits)

    def pair(path: str, default: list[float], shape: str, ordered: bool = False) -> tuple:
        lo, hi = read.numbers(*value(path, default), 2, shape)
        if ordered and lo >= hi:
            raise error(f"simulation.{path}", f"must be {shape} with from < to, not {[lo, hi]}")
        return lo, hi

    turn = np.radians(number("planner.max_turn_deg", 75.0, positive=True))
    count = read.integer(*value("planner.headings", 15), minimum=1)
    layout = Layout(
        dt=number("dt", 0.1, positive=True),
        max_speed=number("max_speed", 1.0, positive=True),
        start=pair("start", [0.0, 0.0], "[x, y]"),
        path_half_width=number("path_half_width", 1.0, positive=True),
        clearance=number("clearance", 0.5, positive=True),
        obstacle=pair("obstacle.centre", [3.0, 0.1], "[x, y]"),
        radius=number("obstacle.radius", 0.35, positive=True),
        zone_x=pair("slow_zone.x", [6.0, 8.0], "[from, to]", ordered=True),
        zone_y=pair("slow_zone.y", [-1.5, 0.25], "[from, to]", ordered=True),
        speed_factor=number("slow_zone.speed_factor", 0.3, positive=True),
        horizon=read.integer(*value("planner.horizon", 10), minimum=1),
        headings=np.linspace(-turn, turn, count) if count > 1 else np.zeros(1),
    )
    return Settings(layout, number("obstacle.jitter", 0.1, minimum=0.0))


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
