"""The point robot: its maths at hand-placed states, its planner, its immutable worlds, its
settings errors, and one episode through qlap's own command line."""

import json
from dataclasses import replace
from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest

import qlap_point
from qlap_cli.api import (
    EpisodeSpec,
    ScenarioError,
    build_domain,
    evaluate,
    invoke,
    load_scenario,
    registered,
)
from qlap_point.domain import PointState
from qlap_point.model import features, move, parse_settings

SCENARIO = Path(str(files("qlap_point.scenarios") / "slow-zone.yaml"))


@pytest.fixture(autouse=True)
def plugin():
    with registered(qlap_point):
        yield


@pytest.fixture
def domain():
    return build_domain(load_scenario("point/slow-zone"))


@pytest.fixture
def layout(domain):
    return domain.settings.raw  # the obstacle where the file puts it, no seed's shift


def at(layout, x, y, vx=0.0):
    names = ("progress", "path", "obstacle_clearance", "zone_clearance")
    values = features(layout, np.array(x), np.array(y), np.array(vx))
    return dict(zip(names, values.tolist(), strict=True))


def test_features_at_hand_placed_states(layout):
    ox, oy = layout.obstacle
    on_edge = at(layout, ox, oy + layout.radius, vx=0.5)
    assert on_edge["obstacle_clearance"] == 0.0
    assert on_edge["progress"] == 0.5  # vx / max_speed
    assert on_edge["path"] == pytest.approx(1 - (oy + layout.radius) ** 2)
    # One clearance length from the edge: 1 − e^(−1).
    clear = at(layout, ox, oy + layout.radius + layout.clearance)
    assert clear["obstacle_clearance"] == pytest.approx(1 - np.exp(-1))
    x0, x1 = layout.zone_x
    y0, y1 = layout.zone_y
    assert at(layout, (x0 + x1) / 2, (y0 + y1) / 2)["zone_clearance"] == 0.0
    above = at(layout, (x0 + x1) / 2, y1 + layout.clearance)
    assert above["zone_clearance"] == pytest.approx(1 - np.exp(-1))
    assert at(layout, 0.0, 2 * layout.path_half_width)["path"] == 0.0  # floored at 0


def test_the_slow_zone_slows_and_speed_is_clipped(layout):
    x0, y0 = layout.zone_x[0] + 0.1, 0.0
    _, _, vx, vy = move(layout, np.array(x0), np.array(y0), np.array([1.0, 0.0]))
    assert (float(vx), float(vy)) == (layout.speed_factor, 0.0)
    x, _, vx, _ = move(layout, np.array(0.0), np.array(0.0), np.array([3.0, 0.0]))
    assert float(vx) == layout.max_speed and float(x) == pytest.approx(layout.dt)


def test_the_planner_goes_straight_when_only_progress_counts(domain):
    world = domain.reset(7)
    control = domain.plan(world, np.array([1.0, 0.0, 0.0, 0.0]), role="robot")
    np.testing.assert_allclose(control, [1.0, 0.0], atol=1e-12)


def test_the_planner_steers_around_the_obstacle_when_it_matters(domain):
    world = domain.with_ego(domain.reset(7), PointState(2.0, 0.0))
    control = domain.plan(world, np.array([1.0, 0.0, 50.0, 0.0]), role="expert")
    assert abs(control[1]) > 0.3  # turns off the straight line into the obstacle


def test_worlds_are_values(domain):
    world = domain.reset(7)
    moved = domain.step(world, np.array([1.0, 0.0]))
    assert world.robot == PointState(0.0, 0.0)  # the old world is untouched
    assert domain.step(world, np.array([1.0, 0.0])) == moved
    assert domain.reset(7).layout.obstacle != domain.reset(8).layout.obstacle  # the seed moves it


def test_bad_settings_name_the_field():
    def error(field, message):
        return ScenarioError(SCENARIO, field, message)

    with pytest.raises(ScenarioError, match=r"simulation.slow_zone.x: must be \[from, to\]"):
        parse_settings({"slow_zone": {"x": [8.0, 6.0]}}, error)
    with pytest.raises(ScenarioError, match="simulation.planner.speed: unknown key"):
        parse_settings({"planner": {"speed": 2}}, error)


def test_one_episode_through_the_command_line(tmp_path):
    png = tmp_path / "episode.png"
    result = invoke(["run", "point/slow-zone", "--method", "phri", "--json", "--render", str(png)])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert out["domain"] == "point" and len(out["corrections"]) == 2
    dphi = dict(zip(out["features"], out["dphi_per_update"][0], strict=True))
    assert dphi["obstacle_clearance"] > 0  # the person steered away from the obstacle
    truth = np.array(list(out["ground_truth"].values()))
    first = np.array(out["weights_per_update"][0])
    initial = np.array(list(out["weights_initial"].values()))
    # pHRI: θ₁ = θ₀ + lr·ΔΦ with the scenario's lr.phri.
    np.testing.assert_allclose(first, initial + 0.5 * np.array(out["dphi_per_update"][0]))
    assert truth.shape == first.shape and png.stat().st_size > 10_000


def test_an_episode_is_deterministic(domain):
    scn = load_scenario("point/slow-zone")
    short = replace(scn, episode=EpisodeSpec(steps=30, windows=((15, 27),)))
    first = evaluate(short, "phri", domain=domain, replay=False)
    again = evaluate(short, "phri", domain=domain, replay=False)
    np.testing.assert_array_equal(first.episode.features, again.episode.features)
    assert first.episode.features.shape == (30, 4)


def test_live_play_gets_a_velocity_from_the_arrows_and_a_picture(domain):
    from qlap_cli.api import Axes

    controls = domain.live_controls()
    assert (controls.size, controls.dt) == (2, 0.1)
    world = domain.reset(7)
    # Forward is up the screen (+y), right is along the path (+x), full deflection top speed 1.
    np.testing.assert_array_equal(controls.control(Axes(forward=1.0), world), [0.0, 1.0])
    np.testing.assert_array_equal(controls.control(Axes(right=-0.5), world), [-0.5, 0.0])
    pygame = pytest.importorskip("pygame")
    from qlap_point.live import ROBOT, PointScene

    pygame.font.init()
    surface = pygame.Surface((640, 400))
    scene = domain.live_scene(load_scenario("point/slow-zone"))
    assert isinstance(scene, PointScene)
    scene.paint(surface, world, None)
    # The robot starts at (0, 0): the centre line, 1 unit in from the field's left end.
    scale = min((640 - 80) / (8.5 + 1.0 + 1.5), (400 - 80) / (2 * 2.0))
    assert tuple(surface.get_at((round(40 + 1.0 * scale), 200)))[:3] == ROBOT
