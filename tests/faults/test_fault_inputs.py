"""Bad or hostile input from the user's side: each is one line naming the file, field, flag or
variable (never a traceback), and text that reaches the terminal is shown, not obeyed."""

import json
from pathlib import Path

import pytest
import yaml
from faultkit import ROOT, qlap, rows, short_scenario

from qlap_cli.outputs import write_json
from qlap_cli.testing import one_line_error

pytestmark = pytest.mark.driving


def scenario_text(tmp_path, text: str) -> str:
    path = tmp_path / "s.yaml"
    path.write_text(text)
    return str(path)


def test_a_yaml_alias_bomb_is_refused_at_once(tmp_path):
    levels = ["  a: &a [1, 2, 3, 4, 5, 6, 7, 8, 9]"]
    for prev, name in zip("abcdefghi", "bcdefghij", strict=True):
        levels.append(f"  {name}: &{name} [{', '.join([f'*{prev}'] * 9)}]")
    base = (ROOT / "scenarios" / "driving" / "c.yaml").read_text()
    text = (
        "anchors:\n" + "\n".join(levels) + "\n" + base.replace("  cones:", "  cones: *j\n  x:", 1)
    )
    line = one_line_error(qlap("run", scenario_text(tmp_path, text), "-m", "phri"))
    assert "aliases expand to more than 1000000 values" in line and len(line) < 300


def test_a_huge_value_in_a_domain_field_is_named_in_a_short_line(tmp_path):
    raw = yaml.safe_load(Path(short_scenario(tmp_path)).read_text())
    raw["simulation"]["cones"] = [list(range(10_000))]
    path = tmp_path / "big.yaml"
    path.write_text(yaml.safe_dump(raw))
    line = one_line_error(qlap("run", path, "-m", "phri"))
    assert "simulation.cones[0]: must be 2 numbers [x, y], not [0, 1, 2, 3, 4, 5, ...]" in line


def test_a_key_given_twice_in_a_scenario_is_an_error(tmp_path):
    text = Path(short_scenario(tmp_path)).read_text().replace("name: F\n", "name: F\nname: G\n")
    line = one_line_error(qlap("run", scenario_text(tmp_path, text), "-m", "phri"))
    assert ": not valid YAML (the key 'name' is given twice (first on line" in line


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("eps_prior", 0, "learning.eps_prior: must be positive, not 0"),
        ("eps_var", 0, "learning.eps_var: must be positive, not 0"),
        ("k", 0, "learning.k: must be positive, not 0"),
    ],
)
def test_learning_parameters_that_would_divide_by_zero(tmp_path, field, value, message):
    raw = yaml.safe_load(Path(short_scenario(tmp_path)).read_text())
    raw.setdefault("learning", {})[field] = value
    path = tmp_path / "zero.yaml"
    path.write_text(yaml.safe_dump(raw))
    assert message in one_line_error(qlap("run", path, "-m", "phri"))


def test_an_all_zero_ground_truth_is_an_error(tmp_path):
    raw = yaml.safe_load(Path(short_scenario(tmp_path)).read_text())
    raw["weights"]["ground_truth"] = dict.fromkeys(raw["weights"]["ground_truth"], 0)
    path = tmp_path / "zero.yaml"
    path.write_text(yaml.safe_dump(raw))
    line = one_line_error(qlap("run", path, "-m", "phri"))
    assert "weights.ground_truth: is all zeros" in line


def test_weights_at_the_float_limit_never_give_ok_with_a_nan_nmse(tmp_path):
    raw = yaml.safe_load(Path(short_scenario(tmp_path)).read_text())
    weights = raw["weights"]
    weights["demonstrator"] = dict(weights["ground_truth"])
    weights["ground_truth"] = {k: v * 1e306 for k, v in weights["ground_truth"].items()}
    path = tmp_path / "huge-truth.yaml"
    path.write_text(yaml.safe_dump(raw))
    # ‖θ*‖² overflows, its direction does not: a finite NMSE, as for θ* at its usual scale.
    huge = qlap("run", path, "-m", "phri", "--json")
    assert huge.exit_code == 0, huge.output
    weights["ground_truth"] = weights["demonstrator"]
    path.write_text(yaml.safe_dump(raw))
    usual = json.loads(qlap("run", path, "-m", "phri", "--json").stdout)
    assert json.loads(huge.stdout)["nmse"] == pytest.approx(usual["nmse"], rel=1e-12)

    weights["initial"] = dict.fromkeys(weights["initial"], 1e308)
    path.write_text(yaml.safe_dump(raw))
    out = tmp_path / "sweep"
    sweep = qlap("compare", path, "--methods", "phri", "--out", out)
    assert sweep.exit_code == 1
    assert {r["status"] for r in rows(out)} == {"failed"}
    assert json.loads((out / "summary.json").read_text())["failed"] == 6


def test_json_writing_never_crashes_on_a_value(tmp_path):
    path = tmp_path / "x.json"
    write_json(path, {"nan": float("nan"), "inf": [float("inf")], "text": "bad \udcff byte"})
    assert json.loads(path.read_text()) == {"nan": None, "inf": [None], "text": "bad \udcff byte"}


def test_an_utterance_file_that_is_not_utf8(tmp_path):
    words = tmp_path / "words.txt"
    words.write_bytes(b"Mind the cone.\nSteer \xff clear.\n")
    result = qlap("compare", "driving/c", "--methods", "quicklap", "--utterances", words)
    line = one_line_error(result)
    assert f"--utterances {words}: is not UTF-8 text (byte 0xff at offset 21)" in line


def test_a_scenario_utterance_that_is_not_unicode(tmp_path):
    text = Path(short_scenario(tmp_path)).read_text()
    text = text.replace("utterance: ", 'utterance: "Mind \\udcff" #', 1)
    line = one_line_error(qlap("run", scenario_text(tmp_path, text), "-m", "phri"))
    assert "utterance: is not valid Unicode text" in line


@pytest.mark.parametrize("command", ["run", "parse"])
def test_an_utterance_argument_that_is_not_utf8(command):
    # What Python makes of the bytes b"Mind \xff" on the command line.
    bad = "Mind \udcff the cone."
    args = (
        ["run", "driving/c", "-u", bad] if command == "run" else ["parse", bad, "-s", "driving/c"]
    )
    line = one_line_error(qlap(*args, "-b", "local", "--model", "m", "--api-base", "http://x"))
    assert "is not UTF-8 text (byte 0xff)" in line


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("QLAP_LLM_TIMEOUT", "nan"),
        ("QLAP_LLM_TIMEOUT", "inf"),
        ("QLAP_LLM_TIMEOUT", "-1"),
        ("QLAP_LLM_TIMEOUT", "0"),
        ("QLAP_LLM_RETRIES", "1000"),
        ("QLAP_LLM_RETRIES", "-1"),
        ("QLAP_LLM_BREAKER", "x"),
    ],
)
def test_network_settings_out_of_range_name_the_variable(monkeypatch, name, value):
    pytest.importorskip("litellm")
    monkeypatch.setenv(name, value)
    args = ["parse", "Hi.", "-s", "driving/c", "-b", "local", "--model", "m"]
    line = one_line_error(qlap(*args, "--api-base", "http://127.0.0.1:9/v1"))
    assert line.startswith(f"error: {name}={value!r}: must be ")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["compare", "driving/c", "--methods", "phri", "--seeds", "0"], "'--seeds': Input should"),
        (["run", "driving/c", "--seed", "-1"], "'--seed': Input should be greater than or equal"),
        (["compare", "driving/c"], "missing option '--methods'"),
        (["run", "driving/c", "--bogus"], "no such option: --bogus"),
    ],
)
def test_flag_errors_from_the_parser_are_one_line(args, message):
    result = qlap(*args)
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], lines
    assert f"(see `qlap {args[0]} --help`)" in lines[0]


def test_the_resume_fingerprint_covers_regret_and_api_base(tmp_path):
    scenario, out = short_scenario(tmp_path), tmp_path / "out"
    base = ["compare", scenario, "--methods", "masked", "--utterances", tmp_path / "w.txt"]
    (tmp_path / "w.txt").write_text("Mind the cone.\n")
    base += ["--out", out, "-b", "mock"]
    assert "1 episode run" in qlap(*base).stdout
    assert "0 episodes run" in qlap(*base).stdout
    assert "1 episode run" in qlap(*base, "--regret").stdout
    assert rows(out)[0]["regret"] != ""
    assert "1 episode run" in qlap(*base, "--regret", "--api-base", "http://elsewhere/v1").stdout


def test_markup_and_escapes_in_words_and_names_print_as_text(tmp_path):
    name = "C [bold]x[/] \x1b[31mred"
    scenario = short_scenario(tmp_path, name="odd")
    raw = yaml.safe_load(Path(scenario).read_text())
    raw["name"] = name
    Path(scenario).write_text(yaml.safe_dump(raw))
    said = "Watch out [/] for the cone [sigh] \x1b]0;pwned\x07"
    result = qlap("run", scenario, "-m", "quicklap", "-u", said)
    assert result.exit_code == 0, result.output
    assert "\x1b" not in result.output and "\x07" not in result.output
    assert "Watch out [/] for the cone [sigh] \\x1b]0;pwned\\x07" in result.output
    assert "C [bold]x[/] \\x1b[31mred" in result.output

    words = tmp_path / "words.txt"
    words.write_text(f"{said}\n[sigh] Mind the cone.\n")
    out = tmp_path / "out"
    sweep = qlap("compare", scenario, "--methods", "quicklap", "--utterances", words, "--out", out)
    assert sweep.exit_code == 0, sweep.output
    report = qlap("report", out)
    assert report.exit_code == 0, report.output
    assert "[sigh] Mind the cone." in report.stdout and "\x1b" not in report.output
