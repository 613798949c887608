"""The gymnasium environment ``qlap/driving-v0`` (plugins/qlap_driving/env.py)."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from qlap_cli.assemble import scenario as load
from qlap_cli.errors import QlapError
from qlap_cli.scenario import parse_scenario
from qlap_driving.domain import DrivingDomain
from qlap_driving.dynamics import CarState

pytest.importorskip("highway_env")
pytestmark = pytest.mark.driving

import gymnasium  # noqa: E402  (after the skip: it comes with highway-env)
from gymnasium.utils.env_checker import check_env  # noqa: E402

from qlap_driving import env as qenv  # noqa: E402

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios" / "driving"


def short_c(steps: int = 120, windows=((45, 55), (85, 95))):
    """Scenario C cut to ``steps`` steps and few windows, to keep the tests fast."""
    raw = yaml.safe_load((SCENARIOS / "c.yaml").read_text(encoding="utf-8"))
    raw["episode"] = {"steps": steps, "windows": [list(w) for w in windows]}
    return parse_scenario(raw)


def make(config=None, render_mode="rgb_array"):
    return gymnasium.make(qenv.ENV_ID, config=config or {}, render_mode=render_mode)


def test_registered_under_our_own_id():
    assert qenv.ENV_ID == "qlap/driving-v0"
    assert gymnasium.spec(qenv.ENV_ID).entry_point == "qlap_driving.env:DrivingEnv"
    qenv.register_env()  # a second call is harmless


def test_reset_and_first_step_follow_our_dynamics():
    scn = load("driving/c")
    domain = DrivingDomain.from_scenario(scn)
    world = domain.reset(scn.seed)
    env = make({"scenario": "driving/c"})
    obs, info = env.reset()
    assert info["ego"] == world.ego == (0.0, -0.5, 0.5, np.float32(np.pi / 2))
    np.testing.assert_allclose(obs[:4], [0.0, -0.5, 0.5, np.pi / 2], rtol=1e-6)
    assert obs.dtype == np.float32 and obs.shape == (4 + len(scn.feature_names),)

    control = domain.plan(world, scn.ground_truth, role="robot")
    obs, reward, terminated, truncated, info = env.step(control)
    expected = domain.step(world, control)
    features = domain.features(expected)
    assert info["ego"] == expected.ego  # exactly: the env steps with DrivingDomain.step
    assert info["step"] == 1
    np.testing.assert_allclose(obs, [*expected.ego, *features], rtol=1e-6, atol=1e-7)
    assert reward == pytest.approx(float(scn.ground_truth @ features))
    assert info["rewards"] == dict(zip(scn.feature_names, features, strict=True))
    assert not terminated and not truncated


def test_highway_objects_mirror_the_world_scaled():
    env = make({"scenario": "driving/cpc3", "scale": 20.0}).unwrapped
    env.reset()
    env.step([0.5, 0.2])
    ego = env.world.ego
    np.testing.assert_allclose(env.vehicle.position, [ego.y * 20, ego.x * 20])
    assert env.vehicle.heading == pytest.approx(np.pi / 2 - ego.heading)
    assert env.vehicle.LENGTH == pytest.approx(0.15 * 20)
    cars = [v for v in env.road.vehicles if v is not env.vehicle]
    np.testing.assert_allclose([c.position for c in cars], env.world.cars[:, [1, 0]] * 20)
    kinds = [type(o).__name__ for o in env.road.objects]
    layout = env.world.layout
    assert kinds == ["Cone"] * len(layout.cones) + ["Puddle"] * len(layout.puddles)
    assert not any(o.solid for o in env.road.objects)  # like Landmarks: never crash a car


def test_truncates_at_the_scenario_length_and_clips_actions():
    env = make({"scenario": short_c(steps=60, windows=[(10, 20)])})
    env.reset()
    for _ in range(59):
        assert env.step([0.0, 0.0])[2:4] == (False, False)
    assert env.step([0.0, 0.0])[2:4] == (False, True)
    a, b = make({"scenario": short_c()}), make({"scenario": short_c()})
    a.reset(), b.reset()
    assert a.step([9.0, -9.0])[4]["ego"] == b.step([1.5, -1.5])[4]["ego"]


def test_weights_seed_and_errors():
    names = load("driving/c").feature_names
    env = make({"weights": {n: i + 1.0 for i, n in enumerate(names)}})
    env.reset()
    _, reward, _, _, info = env.step([0.0, 0.0])
    assert reward == pytest.approx(sum((i + 1) * info["rewards"][n] for i, n in enumerate(names)))
    # reset(seed) picks the obstacle jitter (cones from index 4 on) and later resets keep it.
    env = make().unwrapped
    env.reset(seed=1)
    cones_1 = env.world.layout.cones
    env.reset()
    assert env.world.layout.cones == cones_1
    env.reset(seed=2)
    assert env.world.layout.cones != cones_1
    assert env.world.layout.cones[:4] == cones_1[:4]
    with pytest.raises(QlapError, match="'weights' must be 4 finite numbers"):
        make({"weights": [1.0, 2.0]})
    with pytest.raises(QlapError, match="must give each of"):
        make({"weights": {"speed": 1.0}})
    with pytest.raises(QlapError, match="finite numbers"):
        make({"weights": ["fast", "slow", "left", "right"]})


def test_passes_gymnasiums_env_checker(recwarn):
    env = make({"scenario": short_c()})
    check_env(env.unwrapped)
    # The only complaints are about the spec's action box (±1.5) and the unbounded features.
    for w in recwarn:
        assert "Box" in str(w.message), str(w.message)


def test_render_is_a_frame_of_the_road():
    small = make({"screen_width": 640, "screen_height": 160})
    small.reset()
    assert small.render().shape == (160, 640, 3)
    small.close()
    env = make({"scenario": "driving/c"})
    env.reset()
    frame = env.render()
    assert frame.shape == (200, 800, 3) and frame.dtype == np.uint8
    assert frame.mean() > 40  # not black (SDL's dummy driver would give black frames)
    colors = {tuple(c) for c in frame.reshape(-1, 3)}
    assert qenv.EGO_COLOR in colors
    assert (200, 200, 0) in colors  # the first cone, in highway-env's obstacle yellow
    env.close()


def test_show_replays_a_state_with_a_ghost():
    env = make({"scenario": "driving/cpc3"}).unwrapped
    env.reset()
    domain = env.domain
    world = domain.reset(env.episode_seed)
    for _ in range(30):
        world = domain.step(world, np.zeros(2))
    ego = CarState(0.1, 1.0, 0.5, 1.6)
    env.show(ego, 30, ghost=CarState(0.12, 1.0, 0.5, 1.5))
    assert env.world.ego == ego and env.steps == 30
    np.testing.assert_allclose(env.world.cars, world.cars)
    assert len(env.road.vehicles) == 2 + len(world.cars)
    env.show(ego, 5)  # backwards, without a ghost
    assert env.steps == 5 and len(env.road.vehicles) == 1 + len(world.cars)
