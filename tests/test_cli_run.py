"""`qlap run`: the result contract, files, regret, determinism, pictures and bad input."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from qlap_cli.cli import app

pytestmark = pytest.mark.driving
ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()
RESULT_KEYS = {
    "scenario",
    "method",
    "backend",
    "utterance",
    "seed",
    "weights_initial",
    "weights_per_update",
    "final_weights",
    "nmse",
    "nmse_mean",
    "nmse_per_update",
    "interpretations",
    "fallbacks",
    "wall_s",
}


def run_json(*args):
    result = runner.invoke(app, ["run", *args, "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def test_phri_reproduces_the_authors_c_number_and_the_contract():
    out = run_json("scenarios/driving/c.yaml", "--method", "phri", "--seed", "674346514")
    assert RESULT_KEYS <= set(out)
    assert out["nmse"] == pytest.approx(0.6923, abs=2e-4)
    assert out["nmse_mean"] == pytest.approx(out["nmse"] / 4)
    assert len(out["weights_per_update"]) == len(out["nmse_per_update"]) == 4
    assert out["nmse_per_update"][-1] == out["nmse"]
    assert out["utterance"] is None and out["interpretations"] == [None] * 4


def test_quicklap_defaults_and_determinism():
    first = run_json("driving/c")
    assert (first["method"], first["backend"]["backend"]) == ("quicklap", "mock")
    assert first["utterance"] == "Steer clear of the cone."
    assert first["seed"] == 674346514
    assert first["nmse"] < 0.2
    gates = [i["gate"]["cone_distance"] for i in first["interpretations"]]
    assert gates == [1.0] * 4
    second = run_json("driving/c")
    for key in ("final_weights", "nmse", "weights_per_update", "interpretations"):
        assert first[key] == second[key]


def test_out_writes_result_and_trace_and_regret(tmp_path):
    out = tmp_path / "run"
    data = run_json(
        "driving/cp",
        "--method",
        "masked",
        "--utterance",
        "Be careful.",
        "--out",
        str(out),
        "--regret",
    )
    saved = json.loads((out / "result.json").read_text())
    assert saved == data
    assert data["regret"] > 0
    with open(out / "trace.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 440
    assert list(rows[0])[:4] == ["step", "in_window", "x", "y"]
    assert {"speed", "heading", "phi_cone_distance", "theta_puddle_distance"} <= set(rows[0])
    assert [r["in_window"] for r in rows[44:46]] == ["True", "True"]
    # The first update's weights are in effect from step 56's record (driving spec §6.3).
    assert float(rows[55]["theta_cone_distance"]) == pytest.approx(data["weights_per_update"][0][3])


def test_oracle_has_no_regret_against_itself():
    out = run_json("driving/c", "--method", "oracle", "--regret")
    assert out["regret"] == 0.0
    assert out["replay"]["regret"] == 0.0 and out["replay"]["seed"] == out["seed"]
    assert out["replay"]["return"] == out["replay"]["oracle_return"] > 0
    assert out["sign_flips"] == [] and set(out["weight_errors"].values()) == {0.0}


def test_replay_scores_the_final_weights_without_corrections(tmp_path):
    short = _scenario_with(
        tmp_path, lambda r: r["episode"].update(steps=120, windows=[[45, 55], [85, 95]])
    )
    out = run_json(short, "--method", "phri", "--replay-seeds", "2")
    replay = out["replay"]
    assert replay["regret"] == pytest.approx(replay["oracle_return"] - replay["return"])
    assert replay["regret"] > 0  # pHRI's cone weight is still far below θ*'s
    held = replay["held_out"]
    assert len(held["seeds"]) == 2 and out["seed"] not in held["seeds"]
    assert held["regret"] == pytest.approx(np.mean([s["regret"] for s in held["per_seed"]]))
    # The weight errors are the signed terms of NMSE.
    errors = np.array(list(out["weight_errors"].values()))
    assert float(errors @ errors) == pytest.approx(out["nmse"], rel=1e-12)


def test_an_empty_utterance_is_silence_not_the_scenarios_words():
    # No words: silence, which the rule handles (no fallback): quicklap steps w_φ·ΔΦ ≈ α·ΔΦ.
    out = run_json("driving/c", "--method", "quicklap", "--utterance", "")
    assert out["utterance"] == "" and out["status"] == "ok" and out["fallbacks"] == []
    assert [i["trace"] for i in out["interpretations"]] == [{"silence": True}] * 4
    initial = np.array(list(out["weights_initial"].values()))
    final = np.array(list(out["final_weights"].values()))
    np.testing.assert_allclose(final - initial, np.sum(out["dphi_per_update"], axis=0), rtol=1e-5)
    table = runner.invoke(app, ["run", "driving/c", "--utterance", ""])
    assert table.exit_code == 0 and "utterance: (silence)" in table.stdout


def test_render_png(tmp_path):
    picture = tmp_path / "ep.png"
    result = runner.invoke(app, ["run", "driving/c", "--method", "phri", "--render", str(picture)])
    assert result.exit_code == 0, result.output
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _scenario_with(tmp_path, edit):
    raw = yaml.safe_load((ROOT / "scenarios" / "driving" / "c.yaml").read_text())
    edit(raw)
    path = tmp_path / "edited.yaml"
    path.write_text(yaml.safe_dump(raw))
    return str(path)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["driving/c", "--method", "magic"], "error: --method: unknown updater 'magic'"),
        (["driving/c", "--render", "x.jpg"], "error: --render x.jpg: the picture must end in .png"),
        (["driving/c", "--render", "no/such/dir/x.png"], "does not exist"),
        (["missing.yaml"], "error: missing.yaml: no such file"),
    ],
)
def test_bad_flags(args, message):
    result = runner.invoke(app, ["run", *args])
    assert result.exit_code == 1
    assert message in result.stderr and result.stderr.count("\n") == 1


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda r: r["simulation"]["cones"].__setitem__(0, [3.0, 2.0]), "simulation.cones[0]"),
        (lambda r: r["simulation"].update(turbo=True), "simulation.turbo"),
        (lambda r: r["episode"].update(windows=[[45, 55], [430, 440]]), "episode.windows[1]"),
    ],
)
def test_bad_scenario_values_fail_at_load(tmp_path, edit, field):
    result = runner.invoke(app, ["run", _scenario_with(tmp_path, edit), "--method", "phri"])
    assert result.exit_code == 1
    assert f"edited.yaml: {field}: " in result.stderr
    assert result.stderr.count("\n") == 1
