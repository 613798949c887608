"""`qlap parse`: the paper's six utterances in scenario C, the JSON contract, and bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from qlap_cli import assemble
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
    # Every rule that uses the words or ΔΦ; oracle uses neither, and the rules that read the
    # words again without ΔΦ (no-context, no-context-reference) only when named.
    assert list(out["delta"]) == [
        "phri",
        "masked",
        "language-only",
        "quicklap",
        "quicklap-reference",
        "language-only-reference",
    ]
    assert out["withheld"] == []
    out = parse_json("Be careful.", "--methods", "no-context,phri")
    assert list(out["delta"]) == ["no-context", "phri"]
    assert [w["methods"] for w in out["withheld"]] == [["no-context"]]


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
        "'numba', 'qlap_driving.domain') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_language_only_stays_within_the_cap_and_the_reference_rules_do_not():
    # ΔΦ_cone = 0: the cap allows no shift at all, whatever the words say.
    every = "language-only,quicklap,no-context,language-only-reference,quicklap-reference,"
    every += "no-context-reference"
    out = parse_json("Steer clear of the cone.", "--dphi", "cone_distance=0", "--methods", every)
    assert (
        out["mu"]["cone_distance"] == 6.0
        and out["terms"]["quicklap"]["mu_capped"]["cone_distance"] == 0.0
    )
    for rule in ("language-only", "quicklap", "no-context"):
        assert out["delta"][rule]["cone_distance"] == 0.0
    # The authors' code applies the raw μ through its 0/1 gate: 0.9826 · 6 = 5.895.
    for rule in ("language-only-reference", "quicklap-reference", "no-context-reference"):
        assert out["delta"][rule]["cone_distance"] == pytest.approx(5.895, abs=1e-3)
    # With ΔΦ_cone = 2.1 the cap is 10.5 > 6, so language-only is w_μ·μ.
    out = parse_json("Steer clear of the cone.")
    expected = out["terms"]["quicklap"]["w_mu"]["cone_distance"] * out["mu"]["cone_distance"]
    assert out["delta"]["language-only"]["cone_distance"] == pytest.approx(expected, rel=1e-12)


def _scenario_file(tmp_path, edit):
    raw = yaml.safe_load(assemble.resolve_scenario_path("driving/c").read_text())
    edit(raw["learning"])
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(raw))
    return str(path)


@pytest.mark.parametrize(
    ("edit", "rate"),
    [
        (lambda lrn: lrn.update(alpha=2.0), 2.0),
        (lambda lrn: lrn.update(alpha=2.0, lr={"masked": 0.5}), 0.5),
    ],
)
def test_masked_steps_at_alpha_unless_it_has_a_rate_of_its_own(tmp_path, edit, rate):
    path = _scenario_file(tmp_path, edit)
    result = parse("Steer clear of the cone.", "--scenario", path, *C_CORRECTION, "--json")
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert out["delta"]["masked"]["cone_distance"] == pytest.approx(rate * (1 + 1e-6) * 2.1)
    assert out["delta"]["masked"]["lane_alignment"] == pytest.approx(rate * 1e-6 * -0.8)


def test_no_context_reads_without_dphi_or_weights_and_its_reference_keeps_the_weights():
    out = parse_json("Be careful.", "--methods", "quicklap,no-context,no-context-reference")
    withheld = {tuple(w["methods"]): w for w in out["withheld"]}
    assert set(withheld) == {("no-context",), ("no-context-reference",)}
    assert withheld[("no-context",)]["dphi_shown"] is False
    assert withheld[("no-context",)]["weights_shown"] is False
    assert withheld[("no-context-reference",)]["weights_shown"] is True
    # Without ΔΦ the mock cannot ground "Be careful." in the cone: it spreads thinly.
    assert (
        withheld[("no-context",)]["confidence"]["cone_distance"]
        < out["confidence"]["cone_distance"]
    )


def test_silence_leaves_the_physical_correction_in_charge_as_run_does():
    out = parse_json("")
    assert out["silent"] is True and out["trace"] == {"silence": True}
    assert set(out["gate"].values()) == {1.0}
    assert set(out["confidence"].values()) == set(out["mu"].values()) == {0.0}
    assert "fallback" not in out
    # pHRI at its own rate (0.5 in C); masked at α(1 + ε_prior) = 1; quicklap w_φ·ΔΦ ≈ α·ΔΦ;
    # language-only has no physical term and does not move (docs/humans.md#silence).
    assert out["delta"]["phri"]["cone_distance"] == pytest.approx(1.05)
    dphi = np.array(list(out["dphi"].values()))
    for rule in ("masked", "quicklap"):
        np.testing.assert_allclose(list(out["delta"][rule].values()), dphi, rtol=1e-6)
    assert set(out["delta"]["language-only"].values()) == {0.0}
    table = parse("", "--scenario", "driving/c", *C_CORRECTION)
    assert table.exit_code == 0 and "(silence)" in table.stdout
    assert "read as gate 1, confidence 0, μ 0" in table.stdout
    missing = parse("--scenario", "driving/c")
    assert missing.exit_code == 1 and "'' for a silent correction" in missing.stderr
