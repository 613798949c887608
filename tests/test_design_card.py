"""The commands of the design card, as typed: `qlap parse "Steer clear of the cone"`,
`qlap run`, `qlap compare --methods phri --seeds 1` — defaults a newcomer can rely on."""

import csv
import json
from dataclasses import replace

import numpy as np
import pytest
from typer.testing import CliRunner

import qlap_point
from qlap_cli import assemble, runner
from qlap_cli.cli import app
from qlap_cli.scenario import EpisodeSpec
from qlap_cli.testing import registered

pytestmark = pytest.mark.driving
cli = CliRunner()


def test_parse_as_typed_reads_the_words_in_driving_c_first_correction():
    result = cli.invoke(app, ["parse", "Steer clear of the cone", "--json"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert out["context"] == {
        "scenario": "driving/c",
        "scenario_given": False,
        "dphi_source": "example_correction",
    }
    scn = assemble.scenario("driving/c")
    assert list(out["dphi"].values()) == scn.example_correction.tolist()
    assert out["delta"]["phri"]["cone_distance"] == pytest.approx(
        0.5 * out["dphi"]["cone_distance"]
    )
    assert out["delta"]["quicklap"]["cone_distance"] > out["delta"]["phri"]["cone_distance"] > 0
    table = cli.invoke(app, ["parse", "Steer clear of the cone"])
    assert table.stdout.startswith(
        "scenario driving/c (the default; choose with --scenario) · ΔΦ from its "
        "example_correction, the first correction of its own episode"
    )


def test_the_default_scenario_is_configurable_and_dphi_overrides_the_example(monkeypatch):
    monkeypatch.setenv("QLAP_DEFAULT_SCENARIO", "driving/cp")
    args = ["parse", "Avoid the puddle.", "--dphi", "puddle_distance=1", "--json"]
    out = json.loads(cli.invoke(app, args).stdout)
    assert out["context"]["scenario"] == "driving/cp" and out["scenario"] == "CP"
    assert out["context"]["dphi_source"] == "--dphi"
    assert out["dphi"] == {**dict.fromkeys(out["features"], 0.0), "puddle_distance": 1.0}


def test_every_shipped_example_correction_is_its_scenarios_first_correction():
    with registered(qlap_point):
        names = [n for n in assemble.registered_scenarios() if not n.startswith("robosuite/")]
        checked = []
        for name in names:
            scn = assemble.scenario(name)
            if scn.example_correction is None:
                continue
            # Its own episode up to the step after the first correction (the rest cannot
            # change it), at the scenario's seed; the first ΔΦ is the same for every rule.
            first = scn.episode.windows[0]
            short = replace(scn, episode=EpisodeSpec(steps=first[1] + 1, windows=(first,)))
            result = runner.run(short, assemble.domain(short), assemble.updater("phri"), None)
            np.testing.assert_allclose(scn.example_correction, result.episode.dphi[0], rtol=1e-12)
            checked.append(name)
    assert checked == [
        "driving/c",
        "driving/cp",
        "driving/cpc3",
        "driving/cpc4",
        "point/slow-zone",
    ]


def test_run_with_no_scenario_runs_the_default_and_says_so():
    result = cli.invoke(app, ["run", "--method", "phri", "--json"])
    assert result.exit_code == 0, result.output
    assert result.stderr == "no scenario given: running driving/c (name one to choose another)\n"
    out = json.loads(result.stdout)
    assert out["scenario"] == "C" and out["nmse"] == pytest.approx(0.69227, abs=2e-4)


def test_compare_as_typed_runs_the_four_driving_scenarios(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = cli.invoke(app, ["compare", "--methods", "phri", "--seeds", "1"])
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith(
        "no scenario given: running driving/c, driving/cp, driving/cpc3, driving/cpc4 "
        "(name scenarios to choose others)\n4 episodes run"
    )
    with open(tmp_path / "qlap-results" / "results.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    nmse = {r["scenario"]: round(float(r["nmse"]), 4) for r in rows}
    # The authors' first-seed pHRI numbers (the scenarios' own seed is their first seed).
    assert nmse == {"C": 0.6923, "CP": 0.5955, "CPC-3": 0.4496, "CPC-4": 0.3189}
    assert {r["seed"] for r in rows} == {"674346514"}
