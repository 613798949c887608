"""The robosuite domain's ``simulation:`` validation and import weight (no simulator needed)."""

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from qlap_cli.errors import ScenarioError
from qlap_cli.scenario import parse_scenario
from qlap_robosuite.config import FEATURES, TaskConfig, parse_task

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "robosuite" / "two_block.yaml"


def _task(simulation):
    raw = yaml.safe_load(SCENARIO.read_text())
    raw["simulation"] = simulation
    scn = parse_scenario(raw, path=SCENARIO)
    return parse_task(scn.simulation, scn.feature_names, scn.error)


def test_the_shipped_scenario_is_valid_and_uses_the_defaults():
    raw = yaml.safe_load(SCENARIO.read_text())
    assert _task(raw["simulation"]) == TaskConfig()
    assert [f["name"] for f in raw["features"]] == list(FEATURES)


@pytest.mark.parametrize(
    ("simulation", "field", "hint"),
    [
        ({"zone_b": {"radius": -0.1}}, "simulation.zone_b.radius", "positive"),
        ({"zone_c": {"center": [0.9, 0.0]}}, "simulation.zone_c.center", "keep x in"),
        ({"control_freq": True}, "simulation.control_freq", "whole number"),
        ({"mpc": {"horizon": 0}}, "simulation.mpc.horizon", "at least 1"),
        ({"mpc": {"steps": 3}}, "simulation.mpc.steps", "expected one of horizon"),
        ({"transport": {"height": 0.05}}, "simulation.transport.height", "raise it to"),
        ({"ee_model": {"damping": 1.5}}, "simulation.ee_model.damping", "(0, 1]"),
        ({"red_block": {"half_size": [0.05, 0.02, 0.02]}}, "simulation.red_block", "gripper"),
        ({"blue_area": {"size": [0.1]}}, "simulation.blue_area", "Zone C is the paper's blue"),
        (
            {"features": {"velocity_cap": 0.1}},
            "simulation.features.velocity_cap",
            "would saturate at 1",
        ),
        ({"wind": 3}, "simulation.wind", "unknown key"),
    ],
)
def test_a_bad_value_names_its_field_and_the_fix(simulation, field, hint):
    with pytest.raises(ScenarioError) as err:
        _task(simulation)
    assert err.value.field == field
    assert hint in err.value.message
    assert "\n" not in str(err.value)


def test_an_unknown_feature_is_refused_with_the_choices():
    with pytest.raises(ScenarioError, match="choose from green_clearance"):
        parse_task(
            {}, ("green_clearance", "lane_alignment"), lambda f, m: ScenarioError(None, f, m)
        )


def test_the_plugin_module_imports_no_simulator():
    code = (
        "import sys; from typer.testing import CliRunner; from qlap_cli.cli import app;"
        "assert CliRunner().invoke(app, ['plugins', '--json']).exit_code == 0;"
        "import qlap_robosuite.config, qlap_robosuite.features, qlap_robosuite.mpc;"
        "print([m for m in ('robosuite', 'mujoco', 'qlap_robosuite.domain', 'qlap_robosuite.env')"
        " if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
