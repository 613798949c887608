"""`qlap parse`: the paper's six utterances in scenario C, the JSON contract, and bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from qlap_cli.cli import app

runner = CliRunner()
PAPER_UTTERANCES = [
    "Be careful.",
    "Watch out for that thing.",
    "Stay away from that thing.",
    "Avoid the obstacle.",
    "Stay away from construction zones.",
    "Steer clear of the cone.",
]
C_CORRECTION = [
    "--dphi",
    "cone_distance=2.1",
    "--dphi",
    "lane_alignment=-0.8",
    "--dphi",
    "off_road=-0.05",
]


def parse(*args):
    result = runner.invoke(app, ["parse", *args])
    return result


def parse_json(text, *extra):
    result = parse(
        text,
        "--scenario",
        "scenarios/driving/c.yaml",
        *C_CORRECTION,
        "--backend",
        "mock",
        "--json",
        *extra,
    )
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def quicklap_by_formula(out):
    p = out["params"]
    names = out["features"]
    r = np.array([out["gate"][n] for n in names])
    m = np.array([out["confidence"][n] for n in names])
    mu = np.array([out["mu"][n] for n in names])
    dphi = np.array([out["dphi"][n] for n in names])
    lam = 1 / (p["alpha"] * (r + p["eps_prior"]))
    var = p["k"] ** 2 * ((1 - m) / (p["eps_var"] + m)) ** p["p"]
    capped = np.sign(mu) * np.minimum(np.abs(mu), p["cap"] * np.abs(dphi))
    return (var * dphi + capped) / (lam * var + 1)


@pytest.mark.parametrize("utterance", PAPER_UTTERANCES)
def test_paper_utterances_attend_the_cone_not_the_lane(utterance):
    out = parse_json(utterance)
    assert out["features"] == ["speed_desirability", "lane_alignment", "off_road", "cone_distance"]
    assert out["gate"]["cone_distance"] >= 0.5
    assert out["mu"]["cone_distance"] > 0
    assert out["gate"]["lane_alignment"] < 0.5
    expected = quicklap_by_formula(out)
    got = [out["delta"]["quicklap"][n] for n in out["features"]]
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)
    assert set(out["delta"]) >= {"phri", "masked", "language-only", "quicklap"}
    assert out["params"] == {
        **out["params"],
        "alpha": 1.0,
        "k": 1.2,
        "eps_prior": 1e-6,
        "eps_var": 1e-3,
        "p": 2.0,
        "cap": 5.0,
    }
    assert out["backend"]["backend"] == "mock"
    # pHRI in C runs at the authors' rate 0.5.
    assert out["delta"]["phri"]["cone_distance"] == pytest.approx(1.05)


def test_explicit_words_are_surer_than_vague_ones():
    vague = parse_json("Be careful.")["confidence"]["cone_distance"]
    explicit = parse_json("Steer clear of the cone.")["confidence"]["cone_distance"]
    assert explicit > vague


def test_weights_default_to_the_initial_ones_and_can_be_set():
    out = parse_json("Be careful.")
    assert out["weights"] == {
        "speed_desirability": 10.0,
        "lane_alignment": 2.5,
        "off_road": 20.0,
        "cone_distance": 1.0,
    }
    out = parse_json("Be careful.", "--weights", "cone_distance=7")
    assert out["weights"]["cone_distance"] == 7.0


def test_the_rules_shown_by_default_and_on_request():
    out = parse_json("Be careful.")
    # Every rule that uses the words or ΔΦ; oracle uses neither, no-context only when named.
    assert list(out["delta"]) == [
        "phri",
        "masked",
        "language-only",
        "quicklap",
        "quicklap-reference",
    ]
    assert "no_context" not in out
    out = parse_json("Be careful.", "--methods", "no-context,phri")
    assert list(out["delta"]) == ["no-context", "phri"] and "no_context" in out


def test_table_output_names_every_feature():
    result = parse("Steer clear of the cone.", "--scenario", "driving/c", *C_CORRECTION)
    assert result.exit_code == 0, result.output
    for name in ("speed_desirability", "lane_alignment", "off_road", "cone_distance", "quicklap"):
        assert name in result.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--scenario", "nope.yaml"], "error: nope.yaml: no such file"),
        (
            ["--scenario", "driving/c", "--dphi", "cone=2"],
            "error: --dphi 'cone=2': unknown feature 'cone'; choose from speed_desirability",
        ),
        (
            ["--scenario", "driving/c", "--dphi", "cone_distance=lots"],
            "error: --dphi 'cone_distance=lots': 'lots' is not a number",
        ),
        (
            ["--scenario", "driving/c", "--dphi", "cone_distance"],
            "error: --dphi 'cone_distance': expected NAME=VALUE",
        ),
        (
            ["--scenario", "driving/c", "--weights", "off_road=inf"],
            "error: --weights 'off_road=inf': the value must be a finite number",
        ),
        (
            ["--scenario", "driving/c", "--backend", "gpt-9"],
            "error: --backend: unknown language backend 'gpt-9'",
        ),
        (["--methods", "quicklap,telepathy"], "error: --methods: unknown updater 'telepathy'"),
        (["--methods", ","], "error: --methods is empty"),
    ],
)
def test_bad_input_is_one_line(args, message):
    result = parse("Be careful.", *args)
    assert result.exit_code == 1
    assert result.stderr.startswith(message), result.stderr
    assert result.stderr.count("\n") == 1
    assert "Traceback" not in result.output


def test_parse_with_mock_imports_no_simulator_or_llm_client():
    code = (
        "import sys; from typer.testing import CliRunner; from qlap_cli.cli import app;"
        "r = CliRunner().invoke(app, ['parse', 'Be careful.', '--scenario', 'driving/c', "
        "'--dphi', 'cone_distance=1', '--json']); assert r.exit_code == 0, r.output;"
        "print(sorted(m for m in ('highway_env', 'robosuite', 'litellm', 'gymnasium', "
        "'qlap_driving.domain') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
