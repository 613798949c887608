"""`qlap compare` and `qlap report`: the grid, resuming, failures, and the paper's tables."""

import csv
import json
import signal
import subprocess
import sys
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
            "--replay-seeds",
            "1",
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
    # Held-out replays are in every row, and θ*'s replay on a seed is one number for all.
    assert all(r["replay_regret_held_out"] != "" for r in rows)
    assert len({r["replay_oracle_return"] for r in rows if r["seed"] == "3"}) == 1


# Runs `qlap compare` and SIGKILLs its whole process group the moment the Nth finished job's
# rows are on disk, so the kill lands at the same point of the sweep every time.
KILL_AFTER_JOBS = """
import os, signal, sys
from qlap_cli.cli import app
from qlap_cli.sweep import execute

real = execute.sweep
limit = int(sys.argv[1])

def sweep(*args, on_done=None, **kwargs):
    finished = []

    def done(job, rows):
        finished.append(job)
        if len(finished) == limit:
            os.killpg(0, signal.SIGKILL)

    return real(*args, on_done=done, **kwargs)

execute.sweep = sweep
app(["compare", *sys.argv[2:]])
"""


def test_killed_sweep_resumes_to_the_same_results(tmp_path):
    scenario = short_scenario(tmp_path, "cp", steps=120, windows=((20, 30), (50, 60), (80, 90)))
    args = [
        scenario,
        "--methods",
        "phri,masked,language-only,quicklap",
        "--utterances",
        "paper",
        "--seeds",
        "1",
        "--workers",
        "2",
    ]
    # pHRI runs once (its episode reported under the 6 utterances), the three language rules
    # once per utterance: 1 + 3 · 6 = 19 episodes, 24 rows.
    episodes, rows = 19, 24
    whole = tmp_path / "whole"
    result = runner.invoke(app, ["compare", *args, "--out", str(whole)])
    assert result.exit_code == 0 and f"{episodes} episodes run" in result.output
    assert len(read_rows(whole)) == rows

    killed = tmp_path / "killed"
    done_before_kill = 8
    cmd = [sys.executable, "-c", KILL_AFTER_JOBS, str(done_before_kill), *args]
    proc = subprocess.run(
        [*cmd, "--out", str(killed)], capture_output=True, start_new_session=True, timeout=300
    )
    assert proc.returncode == -signal.SIGKILL
    partial = read_rows(killed)
    # Exactly the finished jobs' rows are on disk: one row for a language rule's episode,
    # six for a pHRI episode.
    jobs = {
        (r["method"], r["utterance"] if r["method"] != "phri" else "", r["seed"]) for r in partial
    }
    assert len(jobs) == done_before_kill
    assert len(partial) == sum(6 if method == "phri" else 1 for method, _, _ in jobs)

    resumed = runner.invoke(app, ["compare", *args, "--out", str(killed)])
    assert resumed.exit_code == 0, resumed.output
    ran = episodes - done_before_kill
    assert f"{ran} episodes run, {done_before_kill} already done" in resumed.output

    def table(rows):
        keep = (
            "scenario",
            "method",
            "utterance",
            "seed",
            "status",
            "nmse",
            "nmse_after_1",
            "replay_regret",
            "w_cone_distance",
            "w_puddle_distance",
        )
        return sorted(tuple(r[k] for k in keep) for r in rows)

    assert table(read_rows(killed)) == table(read_rows(whole))


def test_set_adds_a_grid_axis_with_an_overrides_column(tmp_path):
    words = tmp_path / "words.txt"
    words.write_text("Be careful.\nSteer clear of the cone.\n")
    out = tmp_path / "out"
    args = [
        "compare",
        short_scenario(tmp_path),
        "--methods",
        "phri,quicklap",
        "--utterances",
        str(words),
        "--set",
        "learning.lr.phri=0.5,2",
        "--out",
        str(out),
        "--workers",
        "2",
    ]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    # pHRI once per rate, QuickLAP once per rate and utterance.
    assert "6 episodes run" in result.output
    rows = read_rows(out)
    assert len(rows) == 8
    assert list(rows[0])[:6] == ["scenario", "method", "human", "overrides", "utterance", "seed"]
    by = {(r["method"], r["overrides"], r["utterance"]): r for r in rows}
    slow = by[("phri", "learning.lr.phri=0.5", "Be careful.")]
    fast = by[("phri", "learning.lr.phri=2", "Be careful.")]
    # Δθ = lr·ΔΦ: from the same initial weights the rate-2 learner moves four times as far
    # at the first correction (later corrections differ as the robot drives differently).
    assert slow["fingerprint"] != fast["fingerprint"]
    assert float(fast["w_cone_distance"]) > float(slow["w_cone_distance"])
    # QuickLAP has no rate of its own: the phri axis leaves its numbers alone.
    for u in ("Be careful.", "Steer clear of the cone."):
        a = by[("quicklap", "learning.lr.phri=0.5", u)]
        b = by[("quicklap", "learning.lr.phri=2", u)]
        assert a["nmse"] == b["nmse"] and a["replay_regret"] == b["replay_regret"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["labels"] == [
        "phri (learning.lr.phri=0.5)",
        "phri (learning.lr.phri=2)",
        "quicklap (learning.lr.phri=0.5)",
        "quicklap (learning.lr.phri=2)",
    ]
    cells = {(c["method"], c["overrides"]): c for c in summary["by_scenario"]}
    best = {(b["method"], b["metric"]): b for b in summary["best"] if b["scenario"] == "C-short"}
    phri = [cells[("phri", o)] for o in ("learning.lr.phri=0.5", "learning.lr.phri=2")]
    assert best[("phri", "nmse")]["overrides"] == min(phri, key=lambda c: c["nmse"])["overrides"]
    assert best[("phri", "nmse")]["value"] == min(c["nmse"] for c in phri)
    again = runner.invoke(app, args)
    assert "0 episodes run, 6 already done" in again.output
    assert "C-short" in runner.invoke(app, ["report", str(out)]).output


def test_tune_runs_one_rule_at_each_value_beside_the_others_at_their_defaults(tmp_path):
    out = tmp_path / "out"
    result = runner.invoke(
        app,
        [
            "compare",
            short_scenario(tmp_path),
            "--methods",
            "phri,oracle",
            "--tune",
            "phri:learning.lr.phri=0.5,4",
            "--tune-by",
            "replay_regret",
            "--out",
            str(out),
            "--workers",
            "2",
            "--json",
        ],
    )
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert {(r["method"], r["overrides"]) for r in read_rows(out)} == {
        ("phri", "learning.lr.phri=0.5"),
        ("phri", "learning.lr.phri=4"),
        ("oracle", ""),
    }
    tuned = {c["method"]: c for c in summary["tuned"]}
    phri = [c for c in summary["by_scenario"] if c["method"] == "phri"]
    assert tuned["phri"]["replay_regret"] == min(c["replay_regret"] for c in phri)
    assert tuned["oracle"]["overrides"] == "" and tuned["oracle"]["replay_regret"] == 0.0
    assert summary["tune_by"] == "replay_regret"
    assert "Each rule at its setting chosen on reported by replay_regret" in result.stderr


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--set", "learning.lr.phri"], "--set 'learning.lr.phri': expected KEY=V1,V2,..."),
        (
            ["--set", "learning.lr.phri=0.5,fast"],
            "--set learning.lr.phri=fast: ",  # then the file and the loader's own words
        ),
        (["--set", "learning.nope=1"], "learning.nope: unknown key"),
        (["--set", "episode.steps.long=1"], "episode.steps: is not a mapping"),
        (["--set", "episode.windows=[[45,55],[430,440]]"], "episode.windows[1]: ends at step 440"),
        (["--set", "simulation.planner.iterations=many"], "simulation.planner.iterations"),
        (["--tune", "quicklap:learning.k=1,2"], "'quicklap' is not one of --methods (phri)"),
        (["--tune", "learning.k=1,2"], "expected METHOD:KEY=V1,V2,..."),
        (["--tune-by", "speed"], "--tune-by speed: choose one of nmse, replay_regret"),
    ],
)
def test_bad_axes_are_one_line_before_anything_runs(tmp_path, flags, message):
    out = tmp_path / "o"
    result = runner.invoke(
        app, ["compare", "driving/c", "--methods", "phri", *flags, "--out", str(out)]
    )
    assert result.exit_code == 1, result.output
    assert message in result.stderr and result.stderr.count("\n") == 1
    assert not (out / "results.csv").exists()
