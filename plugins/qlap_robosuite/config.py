"""Settings of the two-block pick-and-place task, read from a scenario's ``simulation:`` block.

Plain data and validation only (no robosuite import), so a bad value fails with a one-line
error naming the field before any simulator starts. Positions are in robosuite's world frame
(metres): the table top is centred at (0, 0, ``TABLE_TOP``), the Panda's base sits at
x = -0.56 facing +x, so +y is the robot's left.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

from qlap_cli.api import ErrorFactory, FieldReader
from qlap_robosuite.feature_names import FEATURES

TABLE_TOP = 0.8  # robosuite's TableArena default table_offset z
TABLE_HALF = 0.4  # half of the 0.8 m x 0.8 m table


@dataclass(frozen=True)
class Disc:
    """A flat circular zone on the table: centre (x, y) and radius."""

    x: float
    y: float
    radius: float


@dataclass(frozen=True)
class Block:
    """A box on the table: centre (x, y) and half-sizes; its centre height is table + half_z."""

    x: float
    y: float
    half_x: float
    half_y: float
    half_z: float


@dataclass(frozen=True)
class Jitter:
    """Seeded uniform offsets (± metres per axis) of the red and green blocks' positions."""

    red_block: float = 0.01
    green_block: float = 0.005


@dataclass(frozen=True)
class Transport:
    """The MPC-planned phase: carried-block centre height above the table, the bound on the
    commanded speed, and how close (xy) to Zone B's centre the block must come before placing."""

    height: float = 0.11
    speed: float = 0.1
    arrive_tolerance: float = 0.015


@dataclass(frozen=True)
class FeatureScales:
    """Distances over which each feature rises from about 0 to 1 (metres, or radians), and
    the table-plane speed (m/s) at which ``velocity`` reaches 1: above the commanded speed's
    bound (the transport speed), so the feature never saturates."""

    green_radius: float = 0.15
    zone_c_radius: float = 0.14
    collision_margin: float = 0.08
    joint_margin: float = 0.8
    target_range: float = 0.4
    height_tolerance: float = 0.1
    velocity_cap: float = 0.15


@dataclass(frozen=True)
class MPCConfig:
    """Receding-horizon planner over the end-effector model (L-BFGS-B, warm-started)."""

    horizon: int = 10
    iterations: int = 30


@dataclass(frozen=True)
class EEModelConfig:
    """The damped second-order end-effector model the MPC plans with.

    ``v' = v + damping * (u - v)``, ``p' = p + dt * v'`` per control step; ``gain`` is the
    steady end-effector speed (m/s) per unit OSC_POSITION action, so action = u / gain.
    Both were fitted to robosuite's Panda (docs/robosuite.md).
    """

    damping: float = 0.55
    gain: float = 0.255


@dataclass(frozen=True)
class TaskConfig:
    control_freq: int = 20
    zone_a: Disc = field(default_factory=lambda: Disc(-0.2, 0.0, 0.05))
    zone_b: Disc = field(default_factory=lambda: Disc(0.12, 0.0, 0.06))
    zone_c: Disc = field(default_factory=lambda: Disc(-0.02, 0.14, 0.06))
    red_block: Block = field(default_factory=lambda: Block(-0.2, 0.0, 0.02, 0.02, 0.02))
    green_block: Block = field(default_factory=lambda: Block(-0.04, -0.03, 0.025, 0.025, 0.03))
    jitter: Jitter = field(default_factory=Jitter)
    transport: Transport = field(default_factory=Transport)
    features: FeatureScales = field(default_factory=FeatureScales)
    mpc: MPCConfig = field(default_factory=MPCConfig)
    ee_model: EEModelConfig = field(default_factory=EEModelConfig)

    @property
    def dt(self) -> float:
        return 1.0 / self.control_freq


SIM_KEYS = tuple(f.name for f in fields(TaskConfig))


def parse_task(raw: Any, feature_names: Sequence[str], error: ErrorFactory) -> TaskConfig:
    """Validate the ``simulation:`` mapping; ``error(field, message)`` builds the exception."""
    p = _Parser(error)
    if isinstance(raw, Mapping) and "blue_area" in raw:
        raise error(
            "simulation.blue_area",
            "is gone: Zone C is the paper's blue region (docs/robosuite.md); drop this key "
            "and place the region with simulation.zone_c",
        )
    sim = p.mapping(raw, "simulation", SIM_KEYS)
    for i, name in enumerate(feature_names):
        if name not in FEATURES:
            raise error(
                f"features[{i}].name",
                f"the robosuite domain cannot compute '{name}'; choose from {', '.join(FEATURES)}",
            )
    d = TaskConfig()
    freq = sim.get("control_freq", d.control_freq)
    if isinstance(freq, bool) or not isinstance(freq, int) or not 5 <= freq <= 100:
        raise error(
            "simulation.control_freq", f"must be a whole number of Hz in 5..100, not {freq!r}"
        )
    zone_a = p.disc(sim.get("zone_a"), "simulation.zone_a", d.zone_a)
    # The red block starts at Zone A's centre, so only its size is set.
    if sim.get("red_block") is not None:
        p.mapping(sim["red_block"], "simulation.red_block", ("half_size",))
    red = p.block(sim.get("red_block"), "simulation.red_block", d.red_block)
    red = Block(zone_a.x, zone_a.y, red.half_x, red.half_y, red.half_z)
    cfg = TaskConfig(
        control_freq=freq,
        zone_a=zone_a,
        zone_b=p.disc(sim.get("zone_b"), "simulation.zone_b", d.zone_b),
        zone_c=p.disc(sim.get("zone_c"), "simulation.zone_c", d.zone_c),
        red_block=red,
        green_block=p.block(sim.get("green_block"), "simulation.green_block", d.green_block),
        jitter=p.dataclass(sim.get("jitter"), "simulation.jitter", d.jitter, minimum=0.0),
        transport=p.dataclass(sim.get("transport"), "simulation.transport", d.transport),
        features=p.dataclass(sim.get("features"), "simulation.features", d.features),
        mpc=p.dataclass(sim.get("mpc"), "simulation.mpc", d.mpc),
        ee_model=p.dataclass(sim.get("ee_model"), "simulation.ee_model", d.ee_model),
    )
    if cfg.ee_model.damping > 1:
        raise error(
            "simulation.ee_model.damping",
            "must be in (0, 1]: the share of the "
            f"velocity error closed per step, not {cfg.ee_model.damping}",
        )
    if cfg.features.velocity_cap <= cfg.transport.speed:
        raise error(
            "simulation.features.velocity_cap",
            f"is {cfg.features.velocity_cap}, but the MPC may command "
            f"{cfg.transport.speed} m/s (simulation.transport.speed), where velocity would "
            "saturate at 1; raise it above that",
        )
    if red.half_x > 0.04 or red.half_y > 0.04:
        raise error(
            "simulation.red_block",
            "is wider than the Panda gripper opens (8 cm); keep half_x and half_y at most 0.04",
        )
    # The carried block must pass over the fixed green block, not into it.
    lowest = red.half_z + 2 * cfg.green_block.half_z + 0.01
    if cfg.transport.height < lowest:
        gap = cfg.transport.height - lowest + 0.01
        raise error(
            "simulation.transport.height",
            f"leaves {gap:+.3f} m between the carried block's bottom and the green block's "
            f"top; raise it to at least {lowest:.3f}",
        )
    return cfg


class _Parser(FieldReader):
    """The shared field checks plus the table's own (places, zones, blocks)."""

    def number(self, value: Any, where: str, *, minimum: float | None = None) -> float:
        # Sizes and gains here are positive unless a lower bound is given.
        return super().number(value, where, minimum=minimum, positive=minimum is None)

    def on_table(self, x: float, y: float, where: str) -> None:
        # Keep things where the Panda reaches them and the table exists.
        if not (-0.3 <= x <= 0.25 and -TABLE_HALF <= y <= TABLE_HALF):
            raise self.error(
                where,
                f"({x}, {y}) is outside the reachable table area; keep x in [-0.3, 0.25] and "
                f"y in [-{TABLE_HALF}, {TABLE_HALF}]",
            )

    def point(self, raw: Mapping[str, Any], default: Any, where: str) -> tuple[float, float]:
        centre = raw.get("center", [default.x, default.y])
        if not isinstance(centre, list) or len(centre) != 2:
            raise self.error(f"{where}.center", f"must be two numbers [x, y], not {centre!r}")
        x, y = (self.number(c, f"{where}.center[{i}]", minimum=-1.0) for i, c in enumerate(centre))
        self.on_table(x, y, f"{where}.center")
        return x, y

    def disc(self, raw: Any, where: str, default: Disc) -> Disc:
        if raw is None:
            return default
        raw = self.mapping(raw, where, ("center", "radius"))
        x, y = self.point(raw, default, where)
        return Disc(x, y, self.number(raw.get("radius", default.radius), f"{where}.radius"))

    def block(self, raw: Any, where: str, default: Block) -> Block:
        if raw is None:
            return default
        raw = self.mapping(raw, where, ("center", "half_size"))
        x, y = self.point(raw, default, where)
        half = raw.get("half_size", [default.half_x, default.half_y, default.half_z])
        if not isinstance(half, list) or len(half) != 3:
            raise self.error(f"{where}.half_size", f"must be three numbers [x, y, z], not {half!r}")
        hx, hy, hz = (self.number(h, f"{where}.half_size[{i}]") for i, h in enumerate(half))
        return Block(x, y, hx, hy, hz)

    def dataclass(self, raw: Any, where: str, default: Any, *, minimum: float | None = None):
        if raw is None:
            return default
        names = [f.name for f in fields(default)]
        raw = self.mapping(raw, where, names)
        values = {}
        for name in names:
            value = raw.get(name, getattr(default, name))
            if isinstance(getattr(default, name), int):
                if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                    raise self.error(
                        f"{where}.{name}", f"must be a whole number of at least 1, not {value!r}"
                    )
                values[name] = value
            else:
                values[name] = self.number(value, f"{where}.{name}", minimum=minimum)
        return type(default)(**values)
