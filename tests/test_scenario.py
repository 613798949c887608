"""Scenario files validate on load, and every bad value names the file, the field and the fix."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from qlap_cli import assemble
from qlap_cli.errors import ScenarioError
from qlap_cli.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
C = SCENARIOS / "driving" / "c.yaml"


@pytest.mark.parametrize("path", sorted(SCENARIOS.rglob("*.yaml")), ids=lambda p: p.stem)
def test_every_shipped_scenario_validates(path):
    scn = assemble.scenario(path)
    assert len(scn.initial_weights) == len(scn.features) == len(scn.ground_truth)
    assert scn.utterance


def test_paper_weights_of_c_and_cpc3():
    c = assemble.scenario(C)
    assert c.feature_names == ("speed_desirability", "lane_alignment", "off_road", "cone_distance")
    np.testing.assert_array_equal(c.initial_weights, [10, 2.5, 20, 1])
    np.testing.assert_array_equal(c.ground_truth, [10, 2.5, 20, 40])
    np.testing.assert_array_equal(c.demonstrator, c.ground_truth)
    cpc3 = assemble.scenario("driving/cpc3")
    np.testing.assert_array_equal(cpc3.demonstrator, [10, 2.5, 40, 30, 0, 3])
    np.testing.assert_array_equal(cpc3.ground_truth, [15, 2.5, 20, 40, 50, 3])
    assert cpc3.learning.rate("phri") == 0.5


def test_feature_metadata_needs_no_simulator():
    code = (
        "import sys; from qlap_cli import assemble; s = assemble.scenario('driving/c');"
        "print([f.hazard for f in s.features], "
        "[m for m in ('highway_env', 'qlap_driving.domain') if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[False, False, False, True] []"


def _broken(tmp_path, edit):
    raw = yaml.safe_load(C.read_text())
    edit(raw)
    path = tmp_path / "broken.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


@pytest.mark.parametrize(
    ("edit", "field", "fix"),
    [
        (lambda r: r.update(colour="red"), "colour", "unknown key"),
        (lambda r: r["weights"].update(initial=[1, 2, 3]), "weights.initial", "has 3 weights"),
        (
            lambda r: r["weights"]["initial"].update(cone_distance="big"),
            "weights.initial.cone_distance",
            "must be a number",
        ),
        (
            lambda r: r["weights"]["ground_truth"].update(puddle_distance=1.0),
            "weights.ground_truth.puddle_distance",
            "not a feature",
        ),
        (
            lambda r: r["features"][0].update(name="smell"),
            "features[0].name",
            "not one this domain",
        ),
        (lambda r: r["learning"].update(k="x"), "learning.k", "must be a number"),
        (lambda r: r["episode"].update(windows=[[45, 440]]), "episode.windows[0]", "ends at step"),
        (lambda r: r["features"][1].update(hazard="yes"), "features[1].hazard", "true or false"),
        (
            lambda r: r["example_correction"]["dphi"].update(cone=1.0),
            "example_correction.dphi.cone",
            "not a feature",
        ),
        (lambda r: r.update(example_correction={"dphi": 2}), "example_correction.dphi", "map"),
    ],
)
def test_bad_values_name_file_and_field(tmp_path, edit, field, fix):
    with pytest.raises(ScenarioError) as info:
        assemble.scenario(_broken(tmp_path, edit))
    message = str(info.value)
    assert message.startswith(f"{tmp_path / 'broken.yaml'}: {field}: ")
    assert fix in message
    assert "\n" not in message


def test_an_example_correction_may_leave_features_out(tmp_path):
    scn = assemble.scenario(
        _broken(tmp_path, lambda r: r.update(example_correction={"dphi": {"off_road": -1}}))
    )
    np.testing.assert_array_equal(scn.example_correction, [0.0, 0.0, -1.0, 0.0])


def test_missing_file_and_bad_yaml(tmp_path):
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("features: [\n")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(bad)


def test_unknown_backend_in_the_scenario_names_the_field(tmp_path):
    scn = assemble.scenario(_broken(tmp_path, lambda r: r.update(llm={"backend": "oracle9"})))
    with pytest.raises(ScenarioError) as info:
        assemble.backend(scn)
    assert str(info.value).startswith(f"{tmp_path / 'broken.yaml'}: llm.backend: unknown language")


def test_unknown_domain(tmp_path):
    with pytest.raises(ScenarioError, match="unknown domain 'boats'; choose from"):
        assemble.scenario(_broken(tmp_path, lambda r: r.update(domain="boats")))


def test_scenarios_command_lists_the_builtins():
    import json

    from typer.testing import CliRunner

    from qlap_cli.cli import app

    result = CliRunner().invoke(app, ["scenarios", "--json"])
    assert result.exit_code == 0, result.output
    listed = {row["name"]: row for row in json.loads(result.stdout)}
    assert sorted(listed) == [
        "driving/c",
        "driving/cp",
        "driving/cpc3",
        "driving/cpc4",
        "robosuite/two_block",
        "robosuite/two_block_authors",
        "robosuite/two_block_long",
        "robosuite/two_block_uniform",
    ]
    assert listed["driving/cpc3"]["domain"] == "driving"
    assert "car_distance" in listed["driving/cpc3"]["features"]
    assert listed["robosuite/two_block"]["utterances"][0] == "Avoid the obstacle."


def test_overrides_set_dotted_keys_on_the_yaml_before_validation():
    from qlap_cli.scenario import apply_overrides

    raw = {"learning": {"alpha": 1.0}, "episode": {"steps": 10}}
    out = apply_overrides(raw, [("learning.lr.phri", 2), ("episode.steps", 20)])
    assert out == {"learning": {"alpha": 1.0, "lr": {"phri": 2}}, "episode": {"steps": 20}}
    assert raw == {"learning": {"alpha": 1.0}, "episode": {"steps": 10}}  # a copy
    with pytest.raises(ScenarioError, match="episode.steps: is not a mapping"):
        apply_overrides(raw, [("episode.steps.long", 1)])
    with pytest.raises(ScenarioError, match="not a dotted scenario key"):
        apply_overrides(raw, [("learning..k", 1)])
