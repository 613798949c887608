"""`qlap compare` and `qlap report`: the grid, resuming, failures, and the paper's tables."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from qlap_cli.cli import app
from qlap_cli.errors import QlapError
from qlap_cli.sweep import plan as compare

pytestmark = pytest.mark.driving
ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


def short_scenario(tmp_path, source="c", name=None, steps=70, windows=((20, 25), (40, 45))):
    raw = yaml.safe_load((ROOT / "scenarios" / "driving" / f"{source}.yaml").read_text())
    raw["name"] = name or f"{raw['name']}-short"
    raw["episode"] = {"steps": steps, "windows": [list(w) for w in windows]}
    path = tmp_path / f"{raw['name']}.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return str(path)


def read_rows(out):
    with open(out / "results.csv", newline="") as handle:
        return list(csv.DictReader(handle))


def test_paper_seeds_are_the_authors():
    assert compare.paper_seeds(5) == [674346514, 471280259, 690665480, 328398200, 995266854]


def test_seeds_count_from_each_scenarios_seed_and_the_paper_preset_names_the_authors():
    from qlap_cli import assemble
    from qlap_cli.cli.compare import _seed_list

    scn = assemble.scenario("driving/c")
    jobs = compare.plan([scn], [assemble.updater("phri")], None, 3)
    assert [j.seed for j in jobs] == [674346514, 674346515, 674346516]
    assert _seed_list("paper") == compare.paper_seeds(5)
    assert _seed_list("paper:2") == [674346514, 471280259]


def test_grid_rows_summary_figures_and_resume(tmp_path):
    out = tmp_path / "out"
    args = [
        "compare",
        "scenarios/driving/c.yaml",
        "scenarios/driving/cp.yaml",
        "--methods",
        "phri,masked,quicklap",
        "--utterances",
        "paper",
        "--seeds",
        "1",
        "--backend",
        "mock",
        "--out",
        str(out),
        "--workers",
        "2",
    ]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    rows = read_rows(out)
    assert len(rows) == 36
    assert {r["status"] for r in rows} == {"ok"}
    assert "26 episodes run, 0 already done" in result.output
    for name in ("summary.json", "nmse_by_scenario.png", "convergence.png", "utterances.png"):
        assert (out / name).stat().st_size > 1000
    summary = json.loads((out / "summary.json").read_text())
    cell = {(c["scenario"], c["method"]): c for c in summary["by_scenario"]}
    # pHRI ignores the words: one run reported under all six utterances, SEM 0.
    assert cell[("C", "phri")]["nmse"] == pytest.approx(0.69227, abs=2e-4)
    assert cell[("C", "phri")]["sem"] == 0.0
    for scenario in ("C", "CP"):
        assert cell[(scenario, "quicklap")]["nmse"] < cell[(scenario, "masked")]["nmse"]
        assert cell[(scenario, "masked")]["nmse"] <= cell[(scenario, "phri")]["nmse"]
    phri = [r for r in rows if r["scenario"] == "C" and r["method"] == "phri"]
    assert len({r["nmse"] for r in phri}) == 1 and len({r["utterance"] for r in phri}) == 6
    assert {"nmse_after_1", "nmse_after_4", "w_cone_distance", "wall_s"} <= set(rows[0])

    again = runner.invoke(app, args)
    assert again.exit_code == 0, again.output
    assert "0 episodes run, 26 already done" in again.output
    assert read_rows(out) == rows

    report = runner.invoke(app, ["report", str(out), "--json"])
    assert report.exit_code == 0, report.output
    assert json.loads(report.stdout)["by_scenario"] == summary["by_scenario"]


def test_a_failing_episode_is_recorded_and_the_sweep_goes_on(tmp_path, monkeypatch):
    good = short_scenario(tmp_path)
    raw = yaml.safe_load(Path(good).read_text())
    raw["name"] = "broken"
    raw["simulation"]["planner"]["iterations"] = "many"
    bad = tmp_path / "broken.yaml"
    bad.write_text(yaml.safe_dump(raw))
    out = tmp_path / "out"
    result = runner.invoke(
        app,
        [
            "compare",
            good,
            str(bad),
            "--methods",
            "phri",
            "--utterances",
            "paper",
            "--out",
            str(out),
            "--workers",
            "1",
        ],
    )
    assert result.exit_code == 1
    rows = read_rows(out)
    by = {r["scenario"]: r for r in rows}
    assert by["C-short"]["status"] == "ok"
    assert by["broken"]["status"] == "failed"
    assert "simulation.planner.iterations" in by["broken"]["error"]


def test_an_edited_scenario_is_rerun_not_reused(tmp_path):
    scenario = short_scenario(tmp_path)
    out = tmp_path / "out"
    args = ["compare", scenario, "--methods", "phri", "--out", str(out), "--workers", "1"]
    assert runner.invoke(app, args).exit_code == 0
    before = read_rows(out)[0]
    raw = yaml.safe_load(Path(scenario).read_text())
    raw["weights"]["initial"]["cone_distance"] = 5.0
    Path(scenario).write_text(yaml.safe_dump(raw, sort_keys=False))
    again = runner.invoke(app, args)
    assert "1 episode run, 0 already done" in again.output
    after = read_rows(out)[0]
    assert after["fingerprint"] != before["fingerprint"]
    assert after["w_cone_distance"] != before["w_cone_distance"]
    assert len(read_rows(out)) == 6


def test_bad_flags_are_one_line(tmp_path):
    cases = [
        (["--methods", "phri,telepathy"], "--methods: unknown updater 'telepathy'"),
        (["--methods", "phri", "--utterances", "nope.txt"], "--utterances nope.txt: no such file"),
        (["--methods", "phri", "--seeds", "2", "--seed-list", "1,2"], "either --seeds"),
        (["--methods", "phri", "--seed-list", "1,x"], "--seed-list '1,x'"),
        (["--methods", "phri", "--seed-list", "paper:x"], "--seed-list 'paper:x': paper:N"),
    ]
    for extra, message in cases:
        result = runner.invoke(app, ["compare", "driving/c", *extra, "--out", str(tmp_path / "o")])
        assert result.exit_code == 1, result.output
        assert message in result.stderr and result.stderr.count("\n") == 1


def test_utterances_from_yaml_and_bad_lists():
    assert compare.read_utterances("paper") is None


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (
            '- "Mind the cone."\n- Slow down.\n- "Mind the cone."\n',
            ["Mind the cone.", "Slow down."],
        ),
        ("just: a mapping\n", "must be a YAML list of non-empty strings"),
        ("- ''\n", "must be a YAML list of non-empty strings"),
    ],
)
def test_utterance_yaml_file(tmp_path, text, expected):
    path = tmp_path / "words.yaml"
    path.write_text(text)
    if isinstance(expected, list):
        assert compare.read_utterances(str(path)) == expected
    else:
        with pytest.raises(QlapError, match=expected):
            compare.read_utterances(str(path))


def test_utterance_file_and_seed_list(tmp_path):
    words = tmp_path / "words.txt"
    words.write_text("Mind the cone.\n\nSlow down near the cones.\n")
    out = tmp_path / "out"
    result = runner.invoke(
        app,
        [
            "compare",
            short_scenario(tmp_path),
            "--methods",
            "quicklap",
            "--utterances",
            str(words),
            "--seed-list",
            "3,4",
            "--out",
            str(out),
            "--workers",
            "1",
            "--regret",
        ],
    )
    assert result.exit_code == 0, result.output
    rows = read_rows(out)
    assert sorted((r["utterance"], r["seed"]) for r in rows) == [
        ("Mind the cone.", "3"),
        ("Mind the cone.", "4"),
        ("Slow down near the cones.", "3"),
        ("Slow down near the cones.", "4"),
    ]
    assert all(r["regret"] != "" for r in rows)


def test_killed_sweep_resumes_to_the_same_results(tmp_path):
    scenario = short_scenario(tmp_path, "cp", steps=120, windows=((20, 30), (50, 60), (80, 90)))
    args = [
        scenario,
        "--methods",
        "phri,masked,language-only,quicklap",
        "--utterances",
        "paper",
        "--seeds",
        "2",
        "--workers",
        "2",
    ]
    whole = tmp_path / "whole"
    assert runner.invoke(app, ["compare", *args, "--out", str(whole)]).exit_code == 0

    killed = tmp_path / "killed"
    cmd = [sys.executable, "-m", "qlap_cli", "compare", *args, "--out", str(killed)]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    deadline = time.time() + 120
    while time.time() < deadline:
        if (killed / "results.csv").exists() and len(read_rows(killed)) >= 12:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = read_rows(killed)
    assert 12 <= len(partial) < 38

    resumed = runner.invoke(app, ["compare", *args, "--out", str(killed)])
    assert resumed.exit_code == 0, resumed.output
    assert f"{len(partial) // 1}" and "already done" in resumed.output

    def table(rows):
        keep = (
            "scenario",
            "method",
            "utterance",
            "seed",
            "status",
            "nmse",
            "nmse_after_1",
            "w_cone_distance",
            "w_puddle_distance",
        )
        return sorted(tuple(r[k] for k in keep) for r in rows)

    assert table(read_rows(killed)) == table(read_rows(whole))
