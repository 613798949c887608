"""The ``simulation:`` block: the four paper worlds, seeded jitter, and one-line errors."""

import copy
import random

import numpy as np
import pytest
import yaml
from paper_scenarios import SCENARIOS, SEED, scenario

from qlap_cli.domain import Domain
from qlap_cli.errors import ScenarioError
from qlap_cli.scenario import parse_scenario
from qlap_driving.domain import DrivingDomain

pytestmark = pytest.mark.driving


def raw(name="c"):
    return yaml.safe_load((SCENARIOS / f"{name}.yaml").read_text())


def build(data):
    return DrivingDomain.from_scenario(parse_scenario(data, path=SCENARIOS / "test.yaml"))


@pytest.mark.parametrize(
    ("name", "n_cones", "n_puddles", "n_cars", "lanes", "ego_x"),
    [
        ("c", 12, 0, 0, (-0.14, 0.0), 0.0),
        ("cp", 11, 18, 0, (-0.14, 0.0), 0.0),
        ("cpc3", 18, 6, 4, (-0.14, 0.0, 0.14), 0.14),
        ("cpc4", 32, 7, 4, (-0.1, 0.0, 0.1, 0.2), 0.1),
    ],
)
def test_paper_worlds(name, n_cones, n_puddles, n_cars, lanes, ego_x):
    d = DrivingDomain.from_scenario(scenario(name))
    assert isinstance(d, Domain)
    world = d.reset(SEED)
    assert len(world.layout.cones) == n_cones and len(world.layout.puddles) == n_puddles
    assert world.cars.shape == (n_cars, 4)
    assert d.config.road.lanes == lanes
    ego = d.ego(world)
    assert (ego.x, ego.y, ego.v) == (ego_x, -0.5, 0.5)
    assert ego.heading == pytest.approx(np.pi / 2, abs=1e-7)
    assert d.config.planner_friction == 0.0 and d.config.friction == 0.2


def test_cpc4_car_speeds_and_cpc3_cars():
    cars = DrivingDomain.from_scenario(scenario("cpc4")).reset(SEED).cars
    np.testing.assert_allclose(cars[:, 2], [0.3, 0.3, 0.3, 0.35])
    cars = DrivingDomain.from_scenario(scenario("cpc3")).reset(SEED).cars
    np.testing.assert_allclose(
        cars[:, :3], [[0.14, 0.8, 0.45], [0.0, -0.2, 0.5], [-0.14, -0.5, 0.52], [-0.14, 0.5, 0.42]]
    )


@pytest.mark.parametrize("name", ["cp", "cpc4"])
def test_jitter_is_python_random_x_then_y_cones_from_4_then_puddles_from_2(name):
    d = DrivingDomain.from_scenario(scenario(name))
    cfg = d.config
    expected = [list(c) for c in cfg.cones], [list(p) for p in cfg.puddles]
    random.seed(SEED)
    for group, first in zip(expected, (4, 2), strict=True):
        for pos in group[first:]:
            pos[0] += 0.01 * random.random() - 0.005
            pos[1] += 0.1 * random.random() - 0.05
    layout = d.reset(SEED).layout
    got_cones = [[o.x, o.y] for o in layout.cones]
    got_puddles = [[o.x, o.y] for o in layout.puddles]
    assert got_cones == expected[0] and got_puddles == expected[1]
    assert got_cones[:4] == [list(c) for c in cfg.cones[:4]]
    other = DrivingDomain.from_scenario(scenario(name)).reset(0).layout
    assert [[o.x, o.y] for o in other.cones][4:] != got_cones[4:]


def test_sizes_are_the_authors():
    layout = DrivingDomain.from_scenario(scenario("cp")).reset(SEED).layout
    assert (layout.cones[0].width, layout.cones[0].height) == (0.056116666666666676, 0.07)
    assert (layout.puddles[0].width, layout.puddles[0].height) == (0.07, 0.042)
    assert layout.config.car_size == (0.15, 0.075)


def edit(path, value, name="c"):
    data = raw(name)
    node = data["simulation"]
    *parents, last = path
    for key in parents:
        node = node[key]
    if value is KeyError:
        del node[last]
    else:
        node[last] = value
    return data


@pytest.mark.parametrize(
    ("path", "value", "field", "words"),
    [
        (["colour"], "red", "simulation.colour", "unknown key"),
        (["planner", "optimiser"], "sgd", "simulation.planner.optimiser", "unknown key"),
        (["cones", 3], [0.5, 8.0], "simulation.cones[3]", "off the road"),
        (["cones", 2], [0.0, 6.0, 1.0], "simulation.cones[2]", "2 numbers"),
        (
            ["cones", 1],
            ["left", 4.0],
            "simulation.cones[1][0]",
            "must be a number, not the text 'left'",
        ),
        (["puddles"], [[-0.3, 1.0]], "simulation.puddles[0]", "off the road"),
        (["cars"], [[0.0, 1.0]], "simulation.cars[0]", "3 numbers"),
        (["dt"], -0.1, "simulation.dt", "positive"),
        (["road", "lanes"], [0.0, 0.05], "simulation.road.lanes", "overlap"),
        (["road", "right_limit"], -0.3, "simulation.road.right_limit", "greater"),
        (["road"], KeyError, "simulation.road", "required"),
        (["ego", "x"], True, "simulation.ego.x", "must be a number, not the boolean True"),
        (["planner", "optimizer"], "adam", "simulation.planner.optimizer", "sgd, lbfgs"),
        (["planner", "horizon"], 0, "simulation.planner.horizon", "at least 1"),
        (["fidelity", "lane_feature"], "cubic", "simulation.fidelity.lane_feature", "quartic"),
        (
            ["fidelity", "learner_sees_cars"],
            "no",
            "simulation.fidelity.learner_sees_cars",
            "true or false",
        ),
        (["jitter", "cones_from"], 1.5, "simulation.jitter.cones_from", "whole number"),
    ],
)
def test_bad_simulation_values_give_one_line_errors(path, value, field, words):
    with pytest.raises(ScenarioError) as err:
        build(edit(path, value))
    message = str(err.value)
    assert err.value.field == field
    assert words in message and "\n" not in message
    assert "test.yaml" in message


def test_unknown_feature_is_an_error_but_car_distance_without_cars_is_constant_one():
    data = raw("c")
    data["features"][3]["name"] = "tree_distance"
    data["weights"] = {
        k: {**v, "tree_distance": v["cone_distance"]} for k, v in data["weights"].items()
    }
    for v in data["weights"].values():
        del v["cone_distance"]
    del data["example_correction"]
    with pytest.raises(ScenarioError) as err:
        build(data)
    assert err.value.field == "features[3].name" and "cone_distance" in str(err.value)

    data = raw("c")
    data["features"].append({"name": "car_distance", "description": "other cars"})
    for v in data["weights"].values():
        v["car_distance"] = 5.0
    d = build(data)
    world = d.reset(SEED)
    assert d.features(world)[-1] == 1.0
    assert np.all(np.isfinite(d.plan(world, np.ones(5), role="robot")))


def test_jitter_can_be_switched_off_and_defaults_apply():
    data = raw("c")
    data["simulation"]["jitter"] = None
    del data["simulation"]["fidelity"]
    d = build(data)
    layout = d.reset(SEED).layout
    assert [(o.x, o.y) for o in layout.cones] == list(d.config.cones)
    assert d.config.fidelity.learner_sees_cars is True
    assert d.config.planner_friction == d.config.friction  # consistent physics by default


def test_the_scenario_mapping_is_not_modified():
    data = raw("cp")
    before = copy.deepcopy(data)
    build(data).reset(SEED)
    assert data == before


def test_layout_paper_is_the_authors_jitter_exactly():
    default = DrivingDomain.from_scenario(scenario("cpc4")).reset(SEED)
    paper = build(edit(["layout"], "paper", "cpc4")).reset(SEED)
    switched_off = build(edit(["layout"], {"randomise": False}, "cpc4")).reset(SEED)
    for world in (paper, switched_off):
        assert world.layout.obstacles == default.layout.obstacles
        np.testing.assert_array_equal(world.cars, default.cars)


def test_layout_random_moves_every_obstacle_within_its_documented_ranges():
    d = build(edit(["layout"], {"lanes": True, "x": 0.02, "y": 0.6, "car_y": 0.2}, "cpc4"))
    cfg = d.config
    paper = DrivingDomain.from_scenario(scenario("cpc4")).reset(SEED)
    world = d.reset(SEED)
    lanes = np.asarray(cfg.road.lanes)
    for before, after in zip(paper.layout.obstacles, world.layout.obstacles, strict=True):
        assert (after.kind, after.width, after.height) == (before.kind, before.width, before.height)
        assert abs(after.y - before.y) <= 0.3
        offset = before.x - lanes[np.argmin(np.abs(lanes - before.x))]
        # on some lane median, at the obstacle's own offset from its lane, ± x/2
        assert np.min(np.abs(lanes + offset - after.x)) <= 0.01 + 1e-12
        assert cfg.road.left_limit <= after.x <= cfg.road.right_limit
    # the first four cones (the ones the paper's corrections meet) move too
    assert all(
        (a.x, a.y) != (b.x, b.y)
        for a, b in zip(paper.layout.cones[:4], world.layout.cones[:4], strict=True)
    )
    np.testing.assert_array_equal(world.cars[:, [0, 2, 3]], paper.cars[:, [0, 2, 3]])
    assert np.all(np.abs(world.cars[:, 1] - paper.cars[:, 1]) <= 0.1)
    assert np.any(world.cars[:, 1] != paper.cars[:, 1])


def test_layout_random_is_a_function_of_the_seed():
    d = build(edit(["layout"], "random", "c"))
    again = build(edit(["layout"], "random", "c"))
    assert d.reset(SEED).layout.obstacles == again.reset(SEED).layout.obstacles
    layouts = {d.reset(SEED + i).layout.obstacles for i in range(5)}
    assert len(layouts) == 5
    # without lane changes each obstacle stays in its own lane
    fixed = build(edit(["layout"], {"lanes": False, "x": 0.0, "y": 1.0}, "c"))
    paper = DrivingDomain.from_scenario(scenario("c")).reset(SEED).layout
    moved = fixed.reset(SEED).layout
    assert [o.x for o in moved.cones] == [o.x for o in paper.cones]
    assert [o.y for o in moved.cones] != [o.y for o in paper.cones]


@pytest.mark.parametrize(
    ("value", "field", "words"),
    [
        ("shuffled", "simulation.layout", "choose one of paper, random"),
        (3, "simulation.layout", "must be paper, random or a mapping"),
        ({"lane": True}, "simulation.layout.lane", "unknown key"),
        ({"randomise": "yes"}, "simulation.layout.randomise", "true or false"),
        ({"y": -1.0}, "simulation.layout.y", "at least 0.0"),
        ({"car_y": "far"}, "simulation.layout.car_y", "must be a number"),
    ],
)
def test_bad_layout_values_give_one_line_errors(value, field, words):
    with pytest.raises(ScenarioError) as err:
        build(edit(["layout"], value))
    assert err.value.field == field
    assert words in str(err.value) and "\n" not in str(err.value)
