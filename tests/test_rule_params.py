"""Rules declare their `learning:` parameters, scenarios are checked against them, and
`qlap_cli.rules` looks up and composes rules."""

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from qlap_cli import assemble, rules
from qlap_cli.cli import app
from qlap_cli.interpretation import Interpretation
from qlap_cli.scenario import LearningParams
from qlap_cli.testing import registered
from qlap_cli.updaters import ATTENTION, FULL, Param, UpdateInputs, Updater

ROOT = Path(__file__).resolve().parents[1]
cli = CliRunner()


@pytest.fixture
def example():
    path = ROOT / "examples" / "qlap-example-plugin" / "qlap_example.py"
    spec = importlib.util.spec_from_file_location("qlap_example", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    sys.modules["qlap_example"] = module
    with registered(module):
        yield module
    sys.modules.pop("qlap_example")


def scenario_with(tmp_path, **learning):
    raw = yaml.safe_load(assemble.resolve_scenario_path("driving/c").read_text())
    raw["learning"].update(learning)
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(raw))
    return str(path)


def parse(scenario):
    args = ["parse", "Mind the cone.", "-s", scenario, "--methods", "quicklap,damped-quicklap"]
    result = cli.invoke(app, [*args, "--json"])
    return result


def test_a_declared_parameter_gets_its_default_and_can_be_set(example, tmp_path):
    out = json.loads(parse("driving/c").stdout)
    assert out["params"]["damping"] == 0.5
    quick = np.array(list(out["delta"]["quicklap"].values()))
    np.testing.assert_array_equal(list(out["delta"]["damped-quicklap"].values()), 0.5 * quick)
    out = json.loads(parse(scenario_with(tmp_path, damping=0.25)).stdout)
    np.testing.assert_array_equal(list(out["delta"]["damped-quicklap"].values()), 0.25 * quick)


@pytest.mark.parametrize(
    ("learning", "message"),
    [
        (
            {"damping": 2},
            "learning.damping: must be at most 1.0, not 2 (a parameter of rule 'damped-quicklap')",
        ),
        ({"damping": "lots"}, "learning.damping: must be a number, not the text 'lots'"),
        ({"dampng": 0.5}, "learning.dampng: unknown key; expected one of lr, alpha,"),
        ({"lr": {"maskd": 1.0}}, "learning.lr.maskd: no installed rule is called 'maskd';"),
    ],
)
def test_bad_learning_values_are_one_line(example, tmp_path, learning, message):
    result = parse(scenario_with(tmp_path, **learning))
    assert result.exit_code == 1
    assert result.stderr.startswith(f"error: {tmp_path / 'c.yaml'}: {message}")
    assert result.stderr.count("\n") == 1


def test_unknown_keys_list_the_declared_parameters(example, tmp_path):
    result = parse(scenario_with(tmp_path, dampng=0.5))
    assert result.stderr.rstrip().endswith("reference_eps, damping")


def test_lr_keys_may_name_any_installed_rule(example, tmp_path):
    out = json.loads(parse(scenario_with(tmp_path, lr={"phri": 0.5, "signed-step": 2})).stdout)
    assert out["params"]["lr"] == {"phri": 0.5, "signed-step": 2.0}


def test_params_check_their_own_defaults():
    with pytest.raises(ValueError, match="the default 2 is outside"):
        Param("damping", 2, high=1.0)
    with pytest.raises(ValueError, match="type must be float, int or bool"):
        Param("mode", "fast", type=str)
    with pytest.raises(ValueError, match="language must be one of none, attention, full"):
        Updater("x", lambda x: x.dphi, language="partial")


def inputs(**extra):
    interp = Interpretation(
        gate=np.array([1.0, 0.0]), confidence=np.array([0.9, 0.2]), mu=np.array([3.0, 0.0])
    )
    return UpdateInputs(
        theta=np.zeros(2),
        dphi=np.array([2.0, -1.0]),
        interpretation=interp,
        params=LearningParams(extra=extra),
        ground_truth=np.ones(2),
    )


def test_builtin_rules_are_looked_up_without_running_hooks():
    assert rules.builtin("quicklap").language == FULL
    with pytest.raises(KeyError, match="no built-in rule 'quicklapp'; choose from phri"):
        rules.builtin("quicklapp")
    assert rules.get("masked") is rules.builtin("masked")
    assert rules.names()[:2] == ["phri", "masked"]


def test_scaled_and_blended_rules_apply_their_parts_exactly():
    x = inputs(gain=0.25, eps_prior=1e-6)  # masked reads ε_prior; no scenario gives it here
    phri, masked = rules.builtin("phri"), rules.builtin("masked")
    half = rules.scaled(phri, 0.5, name="half-phri")
    np.testing.assert_array_equal(half.delta(x), [1.0, -0.5])  # 0.5 · lr 1 · ΔΦ
    tuned = rules.scaled("phri", Param("gain", 1.0), name="tuned")
    # The composed rule declares its parts' parameters (pHRI's α, its lr fallback) and its own.
    assert [p.name for p in tuned.params] == ["alpha", "gain"]
    np.testing.assert_array_equal(tuned.delta(x), [0.5, -0.25])  # learning.gain 0.25
    mix = rules.blend([(phri, 1.0), (masked, 2.0)], name="mix")
    assert (mix.language, mix.context, mix.uses_dphi) == (ATTENTION, True, True)
    # phri: ΔΦ; masked: (r + ε_prior)·ΔΦ with r = (1, 0).
    expected = np.array([2.0, -1.0]) + 2 * (np.array([1.0, 0.0]) + 1e-6) * np.array([2.0, -1.0])
    np.testing.assert_allclose(mix.delta(x), expected, rtol=1e-15)


def test_a_blend_cannot_both_show_and_hide_the_correction():
    with pytest.raises(ValueError, match="disagree on showing ΔΦ"):
        rules.blend([("quicklap", 1.0), ("no-context", 1.0)], name="both")
