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
