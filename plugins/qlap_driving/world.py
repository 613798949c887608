"""World geometry and settings of the driving domain, read from a scenario's ``simulation:`` block.

Everything here is plain data: lanes, road edges, obstacles, other cars, their sizes, the
planner settings and the fidelity options that pick between the paper's formulas and the
authors' code. :func:`parse_world` validates the mapping with one-line errors naming the field.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from qlap_cli.api import ErrorFactory, FieldReader, short
from qlap_driving.feature_names import FEATURES

# Hard-coded object sizes of the authors' CarWorld: [w, h]; w is the x-extent of cones and
# puddles, and the length (along the heading) of a car.
CONE_SIZE = (0.056116666666666676, 0.07)
PUDDLE_SIZE = (0.07, 0.042)
CAR_SIZE = (0.15, 0.075)

OPTIMIZERS = ("sgd", "lbfgs")


@dataclass(frozen=True)
class Road:
    """Straight lanes along +y, ``lanes`` giving each median's x.

    The features treat lanes as infinite; ``start_y`` and ``end_y`` only bound the drawing.
    """

    lanes: tuple[float, ...]
    lane_width: float
    left_limit: float
    right_limit: float
    off_road_buffer: float = 0.04
    start_y: float = -5.0
    end_y: float = 20.0


@dataclass(frozen=True)
class EgoStart:
    x: float
    y: float = -0.5
    speed: float = 0.5
    heading: float = math.pi / 2


@dataclass(frozen=True)
class Obstacle:
    """A cone or puddle: centre (x, y) and axis-aligned size (width along x, height along y)."""

    kind: str
    x: float
    y: float
    width: float
    height: float


@dataclass(frozen=True)
class OtherCar:
    """A car driving at constant speed along +y (the authors' FixedVelocityCar)."""

    x: float
    y: float
    speed: float
    heading: float = math.pi / 2


@dataclass(frozen=True)
class Jitter:
    """Seeded uniform jitter of obstacle centres (Python ``random``, x then y per obstacle).

    ``x`` and ``y`` are the full widths of the uniform ranges centred on the listed position.
    """

    cones_from: int = 4
    puddles_from: int = 2
    x: float = 0.01
    y: float = 0.1


@dataclass(frozen=True)
class RandomLayout:
    """Independent replicates (``simulation.layout``): every obstacle moved by the seed.

    After the authors' jitter, a ``numpy.random.default_rng(seed)`` draws, for each cone and
    then each puddle in list order, its lane (uniform over ``road.lanes`` when ``lanes``; the
    obstacle keeps its offset from its nearest lane median), then a uniform shift of width
    ``x`` across and ``y`` along the road; then, for each other car, a uniform shift of width
    ``car_y`` of its starting y. Positions are clipped to the road's edges.
    """

    lanes: bool = True
    x: float = 0.02
    y: float = 0.6
    car_y: float = 0.2


@dataclass(frozen=True)
class PlannerConfig:
    """The receding-horizon MPC: ``sgd`` is the authors' optimiser, ``lbfgs`` a stronger one.

    ``iterations`` are SGD steps of size ``learning_rate``, or L-BFGS-B's maximum iterations;
    ``warm_start`` starts each plan from the previous one (per role) shifted by a step.
    """

    optimizer: str = "sgd"
    horizon: int = 5
    iterations: int = 10
    learning_rate: float = 0.03
    control_bound: float = 1.5
    warm_start: bool = False


@dataclass(frozen=True)
class Fidelity:
    """Switches between the paper's description and what the authors' code does.

    Defaults keep the authors' tuned feature shapes but fix what contradicts the code's own
    intent (cars invisible to learning, a frictionless planner, car repulsion from behind).
    The shipped paper scenarios set every switch to the authors' behaviour; see
    docs/paper-vs-code.md.
    """

    learner_sees_cars: bool = True
    planner_friction: float | None = None
    float32_headings: bool = False
    speed_feature: str = "northward"
    lane_feature: str = "quartic"
    off_road_feature: str = "corners"
    obstacle_lateral: str = "gap"
    obstacle_skip_behind: bool = True
    car_feature: str = "ahead"


CHOICES = {
    "speed_feature": ("northward", "speed"),
    "lane_feature": ("quartic", "quadratic"),
    "off_road_feature": ("corners", "centre"),
    "obstacle_lateral": ("gap", "centre"),
    "car_feature": ("symmetric", "ahead"),
}


@dataclass(frozen=True)
class WorldConfig:
    road: Road
    ego: EgoStart
    cones: tuple[tuple[float, float], ...] = ()
    puddles: tuple[tuple[float, float], ...] = ()
    cars: tuple[OtherCar, ...] = ()
    cone_size: tuple[float, float] = CONE_SIZE
    puddle_size: tuple[float, float] = PUDDLE_SIZE
    car_size: tuple[float, float] = CAR_SIZE
    jitter: Jitter | None = field(default_factory=Jitter)
    layout: RandomLayout | None = None
    dt: float = 0.1
    friction: float = 0.2
    speed_limit: float = 0.5
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    fidelity: Fidelity = field(default_factory=Fidelity)

    @property
    def planner_friction(self) -> float:
        """Friction the MPC's prediction assumes (the real world's unless set explicitly)."""
        f = self.fidelity.planner_friction
        return self.friction if f is None else f

    def obstacles(self, seed: int) -> tuple[Obstacle, ...]:
        """Cones then puddles, jittered for ``seed`` exactly as the authors' ``setup_world``."""
        cones = [list(c) for c in self.cones]
        puddles = [list(p) for p in self.puddles]
        if self.jitter is not None:
            rnd = random.Random(seed)
            for group, first in (
                (cones, self.jitter.cones_from),
                (puddles, self.jitter.puddles_from),
            ):
                for pos in group[first:]:
                    pos[0] += self.jitter.x * rnd.random() - self.jitter.x / 2
                    pos[1] += self.jitter.y * rnd.random() - self.jitter.y / 2
        if self.layout is not None:
            rng = np.random.default_rng(seed)
            cones, puddles = (_randomise(rng, g, self.layout, self.road) for g in (cones, puddles))
        return tuple(Obstacle("cone", x, y, *self.cone_size) for x, y in cones) + tuple(
            Obstacle("puddle", x, y, *self.puddle_size) for x, y in puddles
        )

    def other_cars(self, seed: int) -> tuple[OtherCar, ...]:
        """The other cars at the start of an episode with ``seed`` (moved by ``layout``)."""
        if self.layout is None or not self.cars:
            return self.cars
        rng = np.random.default_rng(seed)
        for group in (self.cones, self.puddles):  # the same draws as obstacles(), then the cars'
            _randomise(rng, [list(p) for p in group], self.layout, self.road)
        shifts = rng.uniform(-0.5, 0.5, len(self.cars)) * self.layout.car_y
        return tuple(replace(c, y=c.y + float(d)) for c, d in zip(self.cars, shifts, strict=True))


def _randomise(
    rng: np.random.Generator, group: list[list[float]], layout: RandomLayout, road: Road
) -> list[list[float]]:
    """``group``'s [x, y] centres moved as :class:`RandomLayout` says, drawing from ``rng``."""
    lanes = np.asarray(road.lanes)
    out = []
    for x, y in group:
        nearest = lanes[np.argmin(np.abs(lanes - x))]
        lane = lanes[rng.integers(len(lanes))] if layout.lanes else nearest
        dx, dy = rng.uniform(-0.5, 0.5, 2) * (layout.x, layout.y)
        new_x = float(np.clip(lane + (x - nearest) + dx, road.left_limit, road.right_limit))
        out.append([new_x, float(y + dy)])
    return out


SIM_KEYS = (
    "dt",
    "friction",
    "speed_limit",
    "road",
    "ego",
    "sizes",
    "cones",
    "puddles",
    "cars",
    "jitter",
    "layout",
    "planner",
    "fidelity",
)
ROAD_KEYS = (
    "lanes",
    "lane_width",
    "left_limit",
    "right_limit",
    "off_road_buffer",
    "start_y",
    "end_y",
)
EGO_KEYS = ("x", "y", "speed", "heading_deg")
SIZE_KEYS = ("cone", "puddle", "car")
JITTER_KEYS = ("cones_from", "puddles_from", "x", "y")
LAYOUT_KEYS = ("randomise", "lanes", "x", "y", "car_y")
#: ``layout: paper`` keeps the listed positions (and the authors' jitter); ``random`` moves
#: every obstacle by the seed at :class:`RandomLayout`'s defaults.
LAYOUTS = ("paper", "random")
PLANNER_KEYS = (
    "optimizer",
    "horizon",
    "iterations",
    "learning_rate",
    "control_bound",
    "warm_start",
)
FIDELITY_KEYS = (
    "learner_sees_cars",
    "planner_friction",
    "float32_headings",
    "speed_feature",
    "lane_feature",
    "off_road_feature",
    "obstacle_lateral",
    "obstacle_skip_behind",
    "car_feature",
)


def parse_world(raw: Any, feature_names: Sequence[str], error: ErrorFactory) -> WorldConfig:
    """Validate the ``simulation:`` mapping; ``error(field, message)`` builds the exception."""
    p = _Parser(error)
    sim = p.mapping(raw, "simulation", SIM_KEYS)
    for i, name in enumerate(feature_names):
        if name not in FEATURES:
            raise error(
                f"features[{i}].name",
                f"the driving domain cannot compute '{name}'; choose from {', '.join(FEATURES)}",
            )
    road = _road(p, p.required(sim, "road", "simulation"))
    ego_raw = p.mapping(p.required(sim, "ego", "simulation"), "simulation.ego", EGO_KEYS)
    ego = EgoStart(
        x=p.number(p.required(ego_raw, "x", "simulation.ego"), "simulation.ego.x"),
        y=p.number(ego_raw.get("y", -0.5), "simulation.ego.y"),
        speed=p.number(ego_raw.get("speed", 0.5), "simulation.ego.speed"),
        heading=math.radians(
            p.number(ego_raw.get("heading_deg", 90.0), "simulation.ego.heading_deg")
        ),
    )
    p.on_road(ego.x, road, "simulation.ego.x")
    sizes = p.mapping(sim.get("sizes", {}), "simulation.sizes", SIZE_KEYS)
    cone_size, puddle_size, car_size = (
        tuple(p.point(sizes.get(k, default), f"simulation.sizes.{k}", positive=True))
        for k, default in (("cone", CONE_SIZE), ("puddle", PUDDLE_SIZE), ("car", CAR_SIZE))
    )
    cones = tuple(p.points(sim.get("cones", []), "simulation.cones", road))
    puddles = tuple(p.points(sim.get("puddles", []), "simulation.puddles", road))
    cars = []
    for i, item in enumerate(p.sequence(sim.get("cars", []), "simulation.cars")):
        where = f"simulation.cars[{i}]"
        x, y, v = p.numbers(item, where, 3, "[x, y, speed]")
        p.on_road(x, road, f"{where}[0]")
        cars.append(OtherCar(x, y, v))
    return WorldConfig(
        road=road,
        ego=ego,
        cones=cones,
        puddles=puddles,
        cars=tuple(cars),
        cone_size=cone_size,
        puddle_size=puddle_size,
        car_size=car_size,
        jitter=_jitter(p, sim.get("jitter", {})),
        layout=_layout(p, sim.get("layout", "paper")),
        dt=p.number(sim.get("dt", 0.1), "simulation.dt", positive=True),
        friction=p.number(sim.get("friction", 0.2), "simulation.friction", minimum=0.0),
        speed_limit=p.number(sim.get("speed_limit", 0.5), "simulation.speed_limit", positive=True),
        planner=_planner(p, sim.get("planner", {})),
        fidelity=_fidelity(p, sim.get("fidelity", {})),
    )


def _road(p: _Parser, raw: Any) -> Road:
    where = "simulation.road"
    r = p.mapping(raw, where, ROAD_KEYS)
    lanes = p.sequence(p.required(r, "lanes", where), f"{where}.lanes")
    if not lanes:
        raise p.error(f"{where}.lanes", "must list at least one lane median x, e.g. [-0.14, 0.0]")
    road = Road(
        lanes=tuple(p.number(x, f"{where}.lanes[{i}]") for i, x in enumerate(lanes)),
        lane_width=p.number(
            p.required(r, "lane_width", where), f"{where}.lane_width", positive=True
        ),
        left_limit=p.number(p.required(r, "left_limit", where), f"{where}.left_limit"),
        right_limit=p.number(p.required(r, "right_limit", where), f"{where}.right_limit"),
        off_road_buffer=p.number(r.get("off_road_buffer", 0.04), f"{where}.off_road_buffer"),
        start_y=p.number(r.get("start_y", -5.0), f"{where}.start_y"),
        end_y=p.number(r.get("end_y", 20.0), f"{where}.end_y"),
    )
    if road.right_limit <= road.left_limit:
        raise p.error(
            f"{where}.right_limit", "must be greater than left_limit (x grows to the right)"
        )
    if road.end_y <= road.start_y:
        raise p.error(f"{where}.end_y", "must be greater than start_y (cars drive along +y)")
    for i, x in enumerate(road.lanes):
        p.on_road(x, road, f"{where}.lanes[{i}]")
    ordered = sorted(road.lanes)
    if any(b - a < road.lane_width - 1e-9 for a, b in zip(ordered, ordered[1:], strict=False)):
        raise p.error(
            f"{where}.lanes", "lanes overlap; space the medians at least lane_width apart"
        )
    return road


def _jitter(p: _Parser, raw: Any) -> Jitter | None:
    if raw is None:
        return None
    where = "simulation.jitter"
    j = p.mapping(raw, where, JITTER_KEYS)
    d = Jitter()
    return Jitter(
        cones_from=p.integer(j.get("cones_from", d.cones_from), f"{where}.cones_from", minimum=0),
        puddles_from=p.integer(
            j.get("puddles_from", d.puddles_from), f"{where}.puddles_from", minimum=0
        ),
        x=p.number(j.get("x", d.x), f"{where}.x", minimum=0.0),
        y=p.number(j.get("y", d.y), f"{where}.y", minimum=0.0),
    )


def _layout(p: _Parser, raw: Any) -> RandomLayout | None:
    where = "simulation.layout"
    if isinstance(raw, str):
        return RandomLayout() if p.choice(raw, where, LAYOUTS) == "random" else None
    if not isinstance(raw, dict):
        raise p.error(
            where,
            f"must be paper, random or a mapping with keys {', '.join(LAYOUT_KEYS)}, "
            f"not {short(raw)}",
        )
    c = p.mapping(raw, where, LAYOUT_KEYS)
    if not p.boolean(c.get("randomise", True), f"{where}.randomise"):
        return None
    d = RandomLayout()
    return RandomLayout(
        lanes=p.boolean(c.get("lanes", d.lanes), f"{where}.lanes"),
        x=p.number(c.get("x", d.x), f"{where}.x", minimum=0.0),
        y=p.number(c.get("y", d.y), f"{where}.y", minimum=0.0),
        car_y=p.number(c.get("car_y", d.car_y), f"{where}.car_y", minimum=0.0),
    )


def _planner(p: _Parser, raw: Any) -> PlannerConfig:
    where = "simulation.planner"
    c = p.mapping(raw, where, PLANNER_KEYS)
    d = PlannerConfig()
    optimizer = p.choice(c.get("optimizer", d.optimizer), f"{where}.optimizer", OPTIMIZERS)
    return PlannerConfig(
        optimizer=optimizer,
        horizon=p.integer(c.get("horizon", d.horizon), f"{where}.horizon", minimum=1),
        iterations=p.integer(c.get("iterations", d.iterations), f"{where}.iterations", minimum=1),
        learning_rate=p.number(
            c.get("learning_rate", d.learning_rate), f"{where}.learning_rate", positive=True
        ),
        control_bound=p.number(
            c.get("control_bound", d.control_bound), f"{where}.control_bound", positive=True
        ),
        warm_start=p.boolean(c.get("warm_start", d.warm_start), f"{where}.warm_start"),
    )


def _fidelity(p: _Parser, raw: Any) -> Fidelity:
    where = "simulation.fidelity"
    f = p.mapping(raw, where, FIDELITY_KEYS)
    d = Fidelity()
    friction = f.get("planner_friction", d.planner_friction)
    kwargs: dict[str, Any] = {
        "learner_sees_cars": p.boolean(
            f.get("learner_sees_cars", d.learner_sees_cars), f"{where}.learner_sees_cars"
        ),
        "planner_friction": None
        if friction is None
        else p.number(friction, f"{where}.planner_friction", minimum=0.0),
        "float32_headings": p.boolean(
            f.get("float32_headings", d.float32_headings), f"{where}.float32_headings"
        ),
        "obstacle_skip_behind": p.boolean(
            f.get("obstacle_skip_behind", d.obstacle_skip_behind), f"{where}.obstacle_skip_behind"
        ),
    }
    for key, options in CHOICES.items():
        kwargs[key] = p.choice(f.get(key, getattr(d, key)), f"{where}.{key}", options)
    return Fidelity(**kwargs)


class _Parser(FieldReader):
    """The shared field checks plus the road's own (points on the road)."""

    def point(self, value: Any, where: str, *, positive: bool = False) -> list[float]:
        if not isinstance(value, list | tuple) or len(value) != 2:
            raise self.error(where, f"must be 2 numbers [x, y], not {short(value)}")
        return [self.number(x, f"{where}[{i}]", positive=positive) for i, x in enumerate(value)]

    def points(self, value: Any, where: str, road: Road) -> list[tuple[float, float]]:
        out = []
        for i, item in enumerate(self.sequence(value, where)):
            x, y = self.numbers(item, f"{where}[{i}]", 2, "[x, y]")
            self.on_road(x, road, f"{where}[{i}]")
            out.append((x, y))
        return out

    def on_road(self, x: float, road: Road, where: str) -> None:
        if not road.left_limit <= x <= road.right_limit:
            raise self.error(
                where,
                f"x = {x} is off the road; keep it within "
                f"[{road.left_limit}, {road.right_limit}] (simulation.road left/right_limit)",
            )
