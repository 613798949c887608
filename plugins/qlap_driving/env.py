"""The driving scene as a gymnasium environment drawn by highway-env.

Usage (needs the ``driving`` extra, ``pip install -e ".[driving]"``)::

    import gymnasium
    import qlap_driving.env  # registers "qlap/driving-v0"

    env = gymnasium.make(
        "qlap/driving-v0", config={"scenario": "driving/cp", "seed": 0}, render_mode="rgb_array"
    )
    obs, info = env.reset()
    obs, reward, terminated, truncated, info = env.step([0.0, 0.0])
    frame = env.render()  # (screen_height, screen_width, 3) uint8

Config keys (besides highway-env's rendering keys such as ``screen_width``, ``screen_height``,
``scaling`` and ``centering_position``):

* ``scenario``: a built-in name (``driving/c``), a path to a scenario file, or a loaded
  :class:`qlap_cli.scenario.Scenario`. Default ``driving/c``.
* ``seed``: the obstacle-jitter seed; ``None`` (default) uses the scenario's ``seed``.
  ``reset(seed=s)`` lays the obstacles out with seed ``s`` and later plain ``reset()`` calls
  keep it, so one gymnasium seed is one episode, as ``qlap run --seed s``.
* ``weights``: reward weights, a list in the scenario's feature order or a mapping from
  feature name; ``None`` (default) uses the scenario's ground truth.
* ``scale``: metres per simulator unit for drawing (default 25: 0.14-wide lanes become 3.5 m).

The ego and the other cars move with qlap's own dynamics (:meth:`DrivingDomain.step`); the
highway-env road, vehicles and objects only mirror them for drawing, and highway-env's own
vehicle dynamics and collisions never run. Action ``[acceleration, heading rate]``, clipped to
the scenario planner's control bound (±1.5). Observation ``[x, y, speed, heading, *features]``
(float32, simulator units); ``info`` holds ``step``, ``ego`` (the exact float64 state) and
``rewards`` (the feature values by name, highway-env's convention). Reward
``weights · features`` of the state reached. The episode is truncated after the scenario's
``episode.steps`` steps (a time limit: it never terminates on its own). gymnasium's ``check_env``
passes; it only warns that the action box is not [-1, 1] and the features are unbounded.

Coordinates: our x is lateral (growing to the driver's right) and y longitudinal; highway-env's
X is longitudinal and Y lateral (screen-down is the driver's right), so ``X = y * scale``,
``Y = x * scale`` and its heading is ``pi/2 - heading``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from highway_env.envs.common.abstract import AbstractEnv
from highway_env.envs.common.action import ActionType
from highway_env.envs.common.graphics import EnvViewer
from highway_env.envs.common.observation import ObservationType
from highway_env.road.lane import LineType, StraightLane
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import Landmark, Obstacle, RoadObject

from qlap_cli.api import QlapError, Scenario, build_domain, load_scenario
from qlap_driving.dynamics import CarState
from qlap_driving.world import Obstacle as SceneObstacle

ENV_ID = "qlap/driving-v0"

EGO_COLOR = (50, 200, 0)
CAR_COLOR = (160, 60, 200)
# Translucent (RGBA): highway-env draws vehicles on per-pixel-alpha surfaces.
GHOST_COLOR = (230, 40, 40, 150)


def register_env() -> None:
    """Register ``qlap/driving-v0`` with gymnasium (our own id, not highway-env's registry)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="qlap_driving.env:DrivingEnv")


class Cone(Obstacle):
    """A traffic cone: drawn in highway-env's obstacle yellow, but not solid, so like a
    Landmark it could never crash a car (qlap's features, not collisions, judge closeness)."""

    def __init__(self, road: Road, position: Any, heading: float = 0.0) -> None:
        super().__init__(road, position, heading)
        self.solid = False


class Puddle(Landmark):
    """A puddle, drawn in highway-env's landmark blue."""


class _Observation(ObservationType):
    def space(self) -> spaces.Space:
        n = 4 + len(self.env.scenario.feature_names)
        return spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float32)

    def observe(self) -> np.ndarray:
        env = self.env
        return np.array([*env.world.ego, *env.features], dtype=np.float32)


class _Action(ActionType):
    def space(self) -> spaces.Space:
        bound = self.env.domain.config.planner.control_bound
        return spaces.Box(-bound, bound, shape=(2,), dtype=np.float32)


class _Viewer(EnvViewer):
    def window_position(self) -> np.ndarray:
        # Follow the ego along the road but keep the road centred, so swerves show on screen.
        return np.array([self.env.vehicle.position[0], self.env.road_centre])


class DrivingEnv(AbstractEnv):
    """A qlap driving scenario as a highway-env environment (see the module docstring).

    Besides the gymnasium API it exposes ``scenario``, ``domain`` (the
    :class:`DrivingDomain`), ``world`` (the current :class:`DrivingWorld`), ``features``,
    ``weights``, ``episode_seed`` and ``steps`` (steps taken), and :meth:`show` to replay
    recorded states.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 20}

    def __init__(self, config: dict | None = None, render_mode: str | None = None) -> None:
        self._loaded_for: tuple[Any, Any] | None = None
        self._layout_seed: int | None = None
        super().__init__(config, render_mode)

    @classmethod
    def default_config(cls) -> dict:
        config = super().default_config()
        # Our observation, action and cars replace highway-env's: drop its keys for them.
        for key in ("observation", "action", "other_vehicles_type"):
            config.pop(key)
        config.update(
            {
                "scenario": "driving/c",
                "seed": None,
                "weights": None,
                "scale": 25.0,
                # One action is one of our 0.1-s steps.
                "simulation_frequency": 10,
                "policy_frequency": 10,
                "screen_width": 800,
                "screen_height": 200,
                "scaling": 9.0,
                "centering_position": [0.2, 0.5],
            }
        )
        return config

    # -- highway-env hooks -------------------------------------------------------------

    def define_spaces(self) -> None:
        self._load()
        self.observation_type = _Observation(self)
        self.action_type = _Action(self)
        self.observation_space = self.observation_type.space()
        self.action_space = self.action_type.space()

    def reset(
        self, *, seed: int | None = None, options: dict | None = None
    ) -> tuple[np.ndarray, dict]:
        """Start the episode; ``seed`` also picks the obstacle jitter, kept by later resets."""
        if seed is not None:
            self._layout_seed = seed
        return super().reset(seed=seed, options=options)

    def _reset(self) -> None:
        self._load()
        seed = self._layout_seed
        if seed is None:
            seed = self.config["seed"] if self.config["seed"] is not None else self.scenario.seed
        self.episode_seed = seed
        self.world = self.domain.reset(seed)
        self.features = self.domain.features(self.world)
        self._build_road()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        bound = self.action_space.high
        control = np.clip(np.asarray(action, dtype=float).reshape(2), -bound, bound)
        self.world = self.domain.step(self.world, control)
        self.features = self.domain.features(self.world)
        self._ghost = None  # a replay's ghost has no place in a live episode
        self._sync()
        self.time += self.domain.config.dt
        self.steps += 1
        obs = self.observation_type.observe()
        # The observation has no clock, so the episode's length is a time limit: truncated.
        truncated = self.steps >= self.scenario.episode.steps
        info = self._info(obs, control)
        if self.render_mode == "human":
            self.render()
        return obs, self._reward(control), False, truncated, info

    def _reward(self, action: Any) -> float:
        return float(self.weights @ self.features)

    def _rewards(self, action: Any) -> dict[str, float]:
        names = self.scenario.feature_names
        return {n: float(v) for n, v in zip(names, self.features, strict=True)}

    def _info(self, obs: np.ndarray, action: Any = None) -> dict:
        return {"step": self.steps, "ego": self.world.ego, "rewards": self._rewards(action)}

    def render(self) -> np.ndarray | None:
        if self.render_mode is not None and self.viewer is None:
            self.viewer = _Viewer(self)
        return super().render()

    # -- replaying a recorded episode --------------------------------------------------

    def show(self, ego: CarState, step: int, ghost: CarState | None = None) -> None:
        """Put the ego at ``ego`` after ``step`` steps (the other cars where they are then),
        and draw ``ghost`` (e.g. the robot's counterfactual) as a translucent red car."""
        world, done = self.world, self.steps
        if step < done:
            world, done = self.domain.reset(self.episode_seed), 0
        for _ in range(step - done):
            world = self.domain.step(world, np.zeros(2))
        self.world = self.domain.with_ego(world, ego)
        self.steps = step
        self.features = self.domain.features(self.world)
        self._ghost = ghost
        self._sync()

    # -- internals ---------------------------------------------------------------------

    def _load(self) -> None:
        spec, raw = self.config["scenario"], self.config["weights"]
        # Reload only when the config's values change (configure() replaces them).
        loaded = self._loaded_for
        if loaded is not None and loaded[0] is spec and loaded[1] is raw:
            return
        scn = spec if isinstance(spec, Scenario) else load_scenario(spec)
        if scn.domain != "driving":
            raise QlapError(
                f"{ENV_ID}: scenario {scn.name} is a '{scn.domain}' scenario, not driving"
            )
        self.scenario = scn
        # The registered domain, built and checked as `qlap run` builds it.
        self.domain = build_domain(scn)
        self.weights = _weights(scn, raw)
        self._loaded_for = (spec, raw)

    def _build_road(self) -> None:
        s = self.config["scale"]
        cfg = self.domain.config
        road = cfg.road
        lanes = sorted(road.lanes)
        net = RoadNetwork()
        for i, x in enumerate(lanes):
            edge, stripe, none = LineType.CONTINUOUS_LINE, LineType.STRIPED, LineType.NONE
            sides = (edge if i == 0 else stripe, edge if i == len(lanes) - 1 else none)
            net.add_lane(
                "a",
                "b",
                StraightLane(
                    [road.start_y * s, x * s],
                    [road.end_y * s, x * s],
                    width=road.lane_width * s,
                    line_types=sides,
                    speed_limit=cfg.speed_limit * s,
                ),
            )
        self.road = Road(network=net, np_random=self.np_random)
        self.road_centre = (road.left_limit + road.right_limit) / 2 * s
        for o in self.world.layout.obstacles:
            self.road.objects.append(self._object(o))
        car_len, car_wid = cfg.car_size
        self.vehicle = self._car(EGO_COLOR, car_len, car_wid)
        self._cars = [self._car(CAR_COLOR, car_len, car_wid) for _ in self.world.cars]
        self._ghost_car = self._car(GHOST_COLOR, car_len, car_wid)
        self._ghost: CarState | None = None
        self._sync()

    def _object(self, o: SceneObstacle) -> RoadObject:
        s = self.config["scale"]
        # highway-env draws an object inside a LENGTH x LENGTH square, so a footprint wider
        # than long (a puddle) is drawn turned a quarter with its sides swapped.
        turned = o.width > o.height
        cls = Cone if o.kind == "cone" else Puddle
        obj = cls(self.road, [o.y * s, o.x * s], heading=math.pi / 2 if turned else 0.0)
        length, width = (o.width, o.height) if turned else (o.height, o.width)
        _resize(obj, length * s, width * s)
        return obj

    def _car(self, color: tuple[int, ...], length: float, width: float) -> Vehicle:
        s = self.config["scale"]
        car = Vehicle(self.road, [0.0, 0.0])
        car.color = color
        _resize(car, length * s, width * s)
        return car

    def _sync(self) -> None:
        """Move the highway-env vehicles to the states of our world."""
        _place(self.vehicle, self.world.ego, self.config["scale"])
        for car, row in zip(self._cars, self.world.cars, strict=True):
            _place(car, CarState(*row), self.config["scale"])
        shown = [self.vehicle, *self._cars]
        if self._ghost is not None:
            _place(self._ghost_car, self._ghost, self.config["scale"])
            shown.insert(0, self._ghost_car)  # under the ego where they overlap
        self.road.vehicles = shown


def _weights(scn: Scenario, raw: Any) -> np.ndarray:
    names = scn.feature_names
    if raw is None:
        return np.asarray(scn.ground_truth, dtype=float)
    if isinstance(raw, Mapping):
        if set(raw) != set(names):
            raise QlapError(
                f"{ENV_ID}: config 'weights' must give each of {', '.join(names)} "
                f"(got {', '.join(map(str, raw))})"
            )
        raw = [raw[n] for n in names]
    try:
        weights = np.asarray(raw, dtype=float).ravel()
    except (TypeError, ValueError):
        weights = np.zeros(0)
    if weights.shape != (len(names),) or not np.all(np.isfinite(weights)):
        raise QlapError(
            f"{ENV_ID}: config 'weights' must be {len(names)} finite numbers "
            f"({', '.join(names)}), not {raw!r}"
        )
    return weights


def _resize(obj: RoadObject, length: float, width: float) -> None:
    # Sizes are class attributes read at construction; the diagonal drives collision checks.
    obj.LENGTH = length
    obj.WIDTH = width
    obj.diagonal = math.hypot(length, width)


def _place(car: Vehicle, state: CarState, scale: float) -> None:
    car.position = np.array([state.y * scale, state.x * scale])
    car.heading = math.pi / 2 - state.heading
    car.speed = state.v * scale


register_env()
