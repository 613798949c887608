"""A third-party domain (examples/qlap-point-robot) through every command, and resumed sweeps
that see code: editing a plugin's source or upgrading it reruns what it touched."""

import csv
import json
import sys
import textwrap

import pytest
from typer.testing import CliRunner

import qlap_point
from qlap_cli import assemble, hookimpl, provenance
from qlap_cli.cli import app
from qlap_cli.testing import registered

cli = CliRunner()


@pytest.fixture(autouse=True)
def point_plugin():
    with registered(qlap_point):
        yield


def rows_of(out):
    with open(out / "results.csv", newline="") as handle:
        return list(csv.DictReader(handle))


def test_the_domain_and_its_scenario_are_listed():
    plugins = {p["name"]: p for p in json.loads(cli.invoke(app, ["plugins", "--json"]).stdout)}
    assert plugins["qlap_point"]["domains"] == ["point"]
    assert plugins["qlap_point"]["scenarios"] == ["point/slow-zone"]
    scenarios = {s["name"]: s for s in json.loads(cli.invoke(app, ["scenarios", "--json"]).stdout)}
    assert scenarios["point/slow-zone"]["plugin"] == "qlap_point"
    assert scenarios["point/slow-zone"]["features"] == list(qlap_point.FEATURES)


def test_parse_reads_words_in_the_plugins_own_correction():
    args = ["parse", "Keep away from the crate.", "-s", "point/slow-zone", "--json"]
    out = json.loads(cli.invoke(app, args).stdout)
    assert out["context"]["dphi_source"] == "example_correction"
    assert out["gate"]["obstacle_clearance"] == 1.0 and out["gate"]["zone_clearance"] == 0.0
    assert (
        out["delta"]["quicklap"]["obstacle_clearance"] > out["delta"]["phri"]["obstacle_clearance"]
    )


def test_compare_runs_its_seeds_from_the_scenarios_own(tmp_path):
    words = tmp_path / "words.txt"
    words.write_text("Stay out of the mud.\nCareful.\n")
    out = tmp_path / "out"
    args = ["compare", "point/slow-zone", "--methods", "phri,quicklap", "--seeds", "2"]
    result = cli.invoke(app, [*args, "--utterances", str(words), "--out", str(out)])
    assert result.exit_code == 0, result.output
    rows = rows_of(out)
    assert {r["status"] for r in rows} == {"ok"} and len(rows) == 8
    assert {r["seed"] for r in rows} == {"7", "8"}  # the scenario's seed 7, then 8
    assert "6 episodes run" in result.output  # pHRI once per seed, quicklap per utterance


def test_force_reruns_everything(tmp_path):
    out = tmp_path / "out"
    args = ["compare", "point/slow-zone", "--methods", "phri", "--out", str(out)]
    assert "1 episode run" in cli.invoke(app, args).output
    assert "0 episodes run, 1 already done" in cli.invoke(app, args).output
    assert "1 episode run, 0 already done" in cli.invoke(app, [*args, "--force"]).output


@pytest.fixture
def editable_plugin(tmp_path, monkeypatch):
    """A plugin whose domain module lives in tmp_path, to be edited between sweeps."""
    source = tmp_path / "qlap_tmp_domain.py"
    source.write_text(
        textwrap.dedent(
            """
            from qlap_point.domain import PointDomain

            class Tweaked(PointDomain):
                GAIN = 1.0

                def features(self, world):
                    return self.GAIN * super().features(world)
            """
        )
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(sys, "dont_write_bytecode", True)

    class Plugin:
        @hookimpl
        def register_domains(self, register):
            register("tweaked", "qlap_tmp_domain:Tweaked", features=qlap_point.FEATURES)

    raw = assemble.resolve_scenario_path("point/slow-zone").read_text()
    scenario = tmp_path / "tweaked.yaml"
    scenario.write_text(raw.replace("domain: point", "domain: tweaked"))
    with registered(Plugin(), "tweaking"):
        yield source, str(scenario)
    sys.modules.pop("qlap_tmp_domain", None)


def test_editing_a_plugins_domain_reruns_its_episodes(editable_plugin, tmp_path):
    source, scenario = editable_plugin
    out = tmp_path / "out"
    args = ["compare", scenario, "--methods", "phri", "--out", str(out), "--workers", "1"]
    assert "1 episode run" in cli.invoke(app, args).output
    before = rows_of(out)[0]
    assert "0 episodes run, 1 already done" in cli.invoke(app, args).output
    source.write_text(source.read_text().replace("GAIN = 1.0", "GAIN = 2.0  # doubled"))
    # The domain check imported the module into this process; a new `qlap` process (as a user
    # reruns it) imports the edited source, so the test forgets the module the same way.
    sys.modules.pop("qlap_tmp_domain", None)
    again = cli.invoke(app, args)
    assert "1 episode run, 0 already done" in again.output, again.output
    after = rows_of(out)[0]
    assert after["fingerprint"] != before["fingerprint"]
    assert after["w_obstacle_clearance"] != before["w_obstacle_clearance"]


def test_the_fingerprint_follows_rules_backends_and_plugin_versions(monkeypatch):
    quicklap = assemble.updater("quicklap")
    base = provenance.code_fingerprint("point", quicklap, "mock")
    assert base == provenance.code_fingerprint("point", quicklap, "mock")
    assert base != provenance.code_fingerprint("driving", quicklap, "mock")
    # masked's code is quicklap's package (the method's name enters the job's fingerprint).
    assert base == provenance.code_fingerprint("point", assemble.updater("masked"), "mock")
    assert base != provenance.code_fingerprint("point", quicklap, None)
    # A composed rule is fingerprinted through to the rule it is made of.
    from qlap_cli import rules

    assert {
        m
        for fn in provenance._functions(rules.scaled("quicklap", 0.5, name="h").delta)
        for m in provenance._modules_of(fn)
    } == {"qlap_cli.rules", "qlap_updaters.updates"}
    # Upgrading the domain's plugin changes it too.
    from dataclasses import replace

    from qlap_cli import plugins

    about = plugins.info("qlap_point")
    monkeypatch.setitem(plugins._infos, "qlap_point", replace(about, version="9.9"))
    assert base != provenance.code_fingerprint("point", quicklap, "mock")
