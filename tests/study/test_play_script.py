"""`qlap play` with a scripted person, headless, and `qlap replay` of its session."""

import csv
import json

import numpy as np
import pytest
from study_helpers import short_scenario, write_script
from typer.testing import CliRunner

from qlap_cli.cli import app

pytestmark = pytest.mark.driving
runner = CliRunner()
WORDS = ((40, "Steer clear of the cone."), (90, "Keep away from the cones!"))


def play(*args):
    return runner.invoke(app, ["play", *args])


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    """The issue's scripted person on the full driving/c: two corrections, words for each."""
    tmp = tmp_path_factory.mktemp("play")
    script = write_script(tmp / "two.jsonl", [(45, 55), (85, 95)], WORDS)
    out = tmp / "session"
    result = play(
        "driving/c", "--method", "quicklap", "--input", f"script:{script}", "--headless",
        "--out", str(out),
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    return out, json.loads((out / "session.json").read_text())


def test_two_scripted_corrections_make_two_updates_with_their_words(session):
    out, data = session
    assert data["kind"] == "qlap-session" and data["method"] == "quicklap"
    assert len(data["weights_per_update"]) == len(data["dphi_per_update"]) == 2
    assert data["corrections"] == [
        {"steps": [45, 55], "words": "Steer clear of the cone."},
        {"steps": [85, 95], "words": "Keep away from the cones!"},
    ]
    assert [(u["step"], u["source"], u["correction"]) for u in data["utterances"]] == [
        (40, "script", 1),
        (90, "script", 2),
    ]
    assert [c["step"] for c in data["controls"]] == [*range(45, 56), *range(85, 96)]
    assert data["controls"][0]["control"] == [0.0, 1.0]
    stages = [(c["update"], c["stage"]) for c in data["language_calls"]]
    assert stages == [(1, "attention"), (1, "preference"), (2, "attention"), (2, "preference")]
    assert [p["update"] for p in data["pauses"]] == [1, 2]
    gate = data["interpretations"][0]["gate"]
    assert gate["cone_distance"] == 1.0 and data["fallbacks"] == []
    # The words raised the cone weight; the trace has a row per step with the weights.
    assert data["final_weights"]["cone_distance"] > data["weights_initial"]["cone_distance"]
    rows = list(csv.DictReader((out / "trace.csv").open()))
    assert len(rows) == 440 and rows[55]["theta_cone_distance"] != rows[54]["theta_cone_distance"]
    assert (out / "scenario.yaml").is_file()


def test_replay_reproduces_the_live_rule_exactly_and_gives_phri(session):
    out, data = session
    result = runner.invoke(app, ["replay", str(out), "--methods", "phri,quicklap", "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    rows = {r["method"]: r for r in report["methods"]}
    assert rows["quicklap"]["final_weights"] == data["final_weights"]
    assert rows["quicklap"]["weights_per_update"] == data["weights_per_update"]
    assert rows["quicklap"]["interpretations_reused"] == 2
    # pHRI at the scenario's rate 0.5: θ0 + 0.5·ΔΦ1 + 0.5·ΔΦ2.
    names = data["features"]
    theta0 = np.array([data["weights_initial"][n] for n in names])
    d1, d2 = (np.array(d) for d in data["dphi_per_update"])
    expected = theta0 + 0.5 * d1 + 0.5 * d2
    assert [rows["phri"]["final_weights"][n] for n in names] == list(expected)
    assert json.loads((out / "replay.json").read_text()) == report


def test_replaying_other_language_rules_reinterprets_the_words(session):
    out, _ = session
    result = runner.invoke(app, ["replay", str(out), "--methods", "no-context,masked", "--json"])
    assert result.exit_code == 0, result.output
    rows = {r["method"]: r for r in json.loads(result.stdout)["methods"]}
    assert rows["no-context"]["interpretations_reused"] == 0
    assert rows["masked"]["interpretations_reused"] == 0
    assert rows["masked"]["final_weights"]["cone_distance"] > 1.0


def test_a_silent_correction_leaves_the_physical_step_in_charge(tmp_path):
    scenario = short_scenario(tmp_path)
    script = write_script(tmp_path / "silent.jsonl", [(20, 25)])
    out = tmp_path / "s"
    result = play(str(scenario), "--input", f"script:{script}", "--headless", "--out", str(out))
    assert result.exit_code == 0, result.output
    data = json.loads((out / "session.json").read_text())
    assert data["fallbacks"] == [] and data["utterances"] == []
    assert data["status"] == "ok"
    (silence,) = data["interpretations"]
    assert silence["trace"] == {"silence": True} and set(silence["gate"].values()) == {1.0}
    # quicklap reads silence as gate 1, confidence 0, μ 0: the step w_φ·ΔΦ with w_φ ≈ α = 1.
    names = data["features"]
    moved = [data["final_weights"][n] - data["weights_initial"][n] for n in names]
    np.testing.assert_allclose(moved, data["dphi_per_update"][0], rtol=1e-6)
    replayed = runner.invoke(app, ["replay", str(out), "--methods", "quicklap", "--json"])
    row = json.loads(replayed.stdout)["methods"][0]
    assert row["final_weights"] == data["final_weights"]


def test_a_session_folder_is_never_written_over(tmp_path):
    scenario = short_scenario(tmp_path)
    script = write_script(tmp_path / "s.jsonl", [(20, 25)], [(20, "Avoid the cone.")])
    args = [str(scenario), "--input", f"script:{script}", "--headless", "--out", str(tmp_path)]
    assert play(*args).exit_code == 0
    again = play(*args)
    assert again.exit_code == 1
    assert again.stderr == (
        f"error: --out {tmp_path}: already holds a session; choose a new folder so it is kept\n"
    )


@pytest.mark.parametrize(
    ("lines", "message"),
    [
        (['{"step": 3, "control": [0, 1]'], "line 1: not JSON"),
        (['{"step": 0, "control": [0, 1]}'], 'line 1: "step" must be a whole number from 1 to'),
        (['{"step": 3, "control": [0, 1, 2]}'], 'line 1: "control" has 3 numbers; this domain'),
        (['{"step": 3, "contrl": [0, 1]}'], "line 1: unknown key 'contrl'; use step, control"),
        (['{"step": 3, "say": ""}'], 'line 1: "say" must be the words as non-empty text'),
        (
            ['{"step": 3, "control": [0, 100]}'],
            "line 1: \"control\"[1] is 100, beyond this domain's full control 1.5 "
            "(control_scale); give a value from -1.5 to 1.5",
        ),
        (
            ['{"step": 3, "control": [0, 1]}', '{"step": 3, "control": [0, 1]}'],
            "line 2: step 3 already has a control; give one per step",
        ),
        (
            ['{"step": 120, "control": [0, 1]}'],
            "the correction at steps 120-120 reaches the last step 120, so it would never be "
            "applied; end it by step 119",
        ),
        (
            ['{"step": 3, "control": [0, 1]}', '{"step": 9, "say": "Too late."}'],
            "line 2: the words at step 9 come after the last correction",
        ),
    ],
)  # fmt: skip
def test_a_bad_script_is_one_line_naming_the_line(tmp_path, lines, message):
    scenario = short_scenario(tmp_path)
    script = tmp_path / "bad.jsonl"
    script.write_text("\n".join(lines) + "\n")
    result = play(str(scenario), "--input", f"script:{script}", "--headless")
    assert result.exit_code == 1
    assert result.stderr.startswith(f"error: {script}: {message}"), result.stderr
    assert result.stderr.count("\n") == 1


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--input", "keyboard", "--headless"], "error: --headless: a live person needs the"),
        (["--input", "mouse"], "error: --input mouse: choose keyboard, joystick, spacemouse or"),
        (["--input", "script:"], "error: --input script: give the file"),
        (["--input", "script:nope.jsonl", "--headless"], "error: --input script:nope.jsonl: no"),
        (["--input", "script:x.jsonl", "--speech"], "error: --speech: a script already gives"),
    ],
)  # fmt: skip
def test_bad_flags_are_one_line(tmp_path, args, message):
    result = play(str(short_scenario(tmp_path)), *args, "--out", str(tmp_path / "o"))
    assert result.exit_code == 1
    assert result.stderr.startswith(message), result.stderr
    assert result.stderr.count("\n") == 1


def test_replay_of_a_folder_without_a_session_is_one_line(tmp_path):
    result = runner.invoke(app, ["replay", str(tmp_path), "--methods", "phri"])
    assert result.exit_code == 1
    assert result.stderr == (
        f"error: {tmp_path}: has no session.json; pass a folder written by qlap play --out\n"
    )


def test_qlap_report_reads_session_folders(session, tmp_path):
    out, data = session
    result = runner.invoke(app, ["report", str(out.parent), "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["episodes"] == 1 and summary["utterances"] == ["session session"]
    (cell,) = summary["by_scenario"]
    assert (cell["method"], cell["nmse"]) == ("quicklap", data["nmse"])
    curve = summary["convergence"][0]["curve"]
    assert [p["nmse"] for p in curve] == data["nmse_per_update"]
    empty = runner.invoke(app, ["report", str(tmp_path)])
    assert empty.exit_code == 1
    assert "has no results.csv, result.json or session.json" in empty.stderr
