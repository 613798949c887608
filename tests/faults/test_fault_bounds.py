"""Every input bounded before work starts (issue 24, rows 1, 3, 4 and the YAML integer of
row 5): an utterance over the limit, an episode whose cost is absurd, a million correction
windows and an integer of any size are each one line naming the field, in well under a
second, and the folders qlap writes stay readable by qlap whatever they hold."""

import math
import os
import re
import signal
import sys
import time
from pathlib import Path

import pytest
import yaml
from faultkit import environ, qlap, qlap_process, rows, short_scenario

from qlap_cli import budget
from qlap_cli.budget import ALLOW_HUGE
from qlap_cli.errors import ScenarioError
from qlap_cli.fields import MAX_YAML_CHARS
from qlap_cli.scenario import UTTERANCE_LIMIT
from qlap_cli.sweep.results import read_results, write_results
from qlap_cli.testing import one_line_error

pytestmark = pytest.mark.driving

TOO_LONG = "a" * 140_000
linux = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="signals a process group")


def test_an_utterance_file_with_a_huge_line_is_refused_naming_the_limit(tmp_path):
    words = tmp_path / "words.txt"
    words.write_text(f"Mind the cone.\n{TOO_LONG}\n")
    line = one_line_error(
        qlap("compare", short_scenario(tmp_path), "--methods", "quicklap", "--utterances", words)
    )
    assert line == (
        f"error: --utterances {words}: utterance 2 is 140,000 characters long; an utterance "
        f"may have at most {UTTERANCE_LIMIT:,} (shorten it)"
    )


def test_an_utterance_at_the_limit_runs_and_one_past_it_does_not(tmp_path):
    scenario = short_scenario(tmp_path)
    ok = qlap("run", scenario, "-m", "quicklap", "-u", "a" * UTTERANCE_LIMIT)
    assert ok.exit_code == 0, ok.output
    line = one_line_error(
        qlap("run", scenario, "-m", "quicklap", "-u", "a" * (UTTERANCE_LIMIT + 1))
    )
    assert f"--utterance: is {UTTERANCE_LIMIT + 1:,} characters long" in line


def test_a_huge_utterance_in_a_scenario_names_its_field(tmp_path):
    raw = yaml.safe_load(Path(short_scenario(tmp_path)).read_text())
    raw["utterances"] = ["Mind the cone.", TOO_LONG]
    path = tmp_path / "long.yaml"
    path.write_text(yaml.safe_dump(raw))
    line = one_line_error(qlap("run", path, "-m", "quicklap"))
    assert f"{path}: utterances[1]: is 140,000 characters long" in line


def test_parse_refuses_a_huge_utterance_before_any_model_is_asked():
    line = one_line_error(qlap("parse", TOO_LONG, "-s", "driving/c", "-b", "mock"))
    assert "TEXT: is 140,000 characters long" in line


def test_a_results_file_with_fields_over_the_csv_default_limit_reads_back(tmp_path):
    # csv's own cap is 131,072 characters a field; an error or a list of fallback reasons
    # qlap writes may be longer, and its folder must stay readable by qlap.
    row = {"scenario": "F", "method": "phri", "utterance": "u", "seed": 1, "status": "failed"}
    write_results(tmp_path / "results.csv", [{**row, "error": "x" * 200_000}])
    assert read_results(tmp_path / "results.csv")[0]["error"] == "x" * 200_000
    report = qlap("report", tmp_path)
    assert report.exit_code == 0, report.output
    assert rows(tmp_path)[0]["status"] == "failed"


def _scenario_with(tmp_path, name: str, change) -> Path:
    raw = yaml.safe_load(Path(short_scenario(tmp_path)).read_text())
    change(raw)
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


@pytest.mark.parametrize(
    ("field", "change", "value"),
    [
        (
            "simulation.planner.horizon",
            lambda r: r["simulation"]["planner"].update(horizon=10**9),
            "1,000,000,000",
        ),
        (
            "simulation.planner.iterations",
            lambda r: r["simulation"]["planner"].update(iterations=10**12),
            "1,000,000,000,000",
        ),
        ("episode.steps", lambda r: r["episode"].update(steps=10**15), "1,000,000,000,000,000"),
    ],
    ids=["horizon", "iterations", "steps"],
)
def test_an_absurd_episode_is_refused_before_anything_runs(tmp_path, field, change, value):
    path = _scenario_with(tmp_path, "huge", change)
    started = time.perf_counter()
    line = one_line_error(qlap("run", path, "-m", "phri"))
    assert time.perf_counter() - started < 5  # the reviewer saw 11 GB in 15 s, or no end
    assert line.startswith(f"error: {path}: {field}: {value} makes one episode about ")
    default = {"horizon": 5, "iterations": 10, "steps": 440}[field.rsplit(".", 1)[1]]
    assert line.endswith(
        f"over qlap's ceiling of 1e+09 (its default is {default}); lower it, or set "
        f"{ALLOW_HUGE}=1 to run it anyway"
    )


def test_a_sweep_axis_over_the_ceiling_is_named_before_any_episode(tmp_path):
    result = qlap(
        "compare", short_scenario(tmp_path), "--methods", "phri",
        "--set", "simulation.planner.horizon=5,100000000", "--out", tmp_path / "o",
    )  # fmt: skip
    line = one_line_error(result)
    assert line.startswith("error: --set simulation.planner.horizon=100000000: ")
    assert not (tmp_path / "o" / "results.csv").exists()


def test_the_ceiling_is_lifted_by_the_environment(tmp_path, monkeypatch):
    from qlap_cli import assemble

    path = _scenario_with(tmp_path, "long", lambda r: r["episode"].update(steps=10**8))
    with pytest.raises(ScenarioError, match="episode.steps: 100,000,000 makes one episode"):
        assemble.scenario(path)
    monkeypatch.setenv(ALLOW_HUGE, "1")
    assert assemble.scenario(path).episode.steps == 10**8
    assert math.prod(v for _, v, _ in budget.cost_factors(assemble.scenario(path), {
        "simulation.planner.horizon": 5, "simulation.planner.iterations": 10,
    })) == 10**8 * 5 * 10  # fmt: skip


def test_a_million_written_out_windows_are_refused_in_seconds(tmp_path):
    text = Path(short_scenario(tmp_path)).read_text()
    windows = "".join(f"  - [{2 * i + 1}, {2 * i + 1}]\n" for i in range(10**6))
    text = text.replace("episode:\n", f"episode:\n  windows:\n{windows}", 1)
    text = text.replace("  windows: [[15, 20], [35, 40]]\n", "").replace(
        "steps: 60", "steps: 2000002"
    )
    path = tmp_path / "windows.yaml"
    path.write_text(text)
    started = time.perf_counter()
    line = one_line_error(qlap("run", path, "-m", "phri"))
    assert time.perf_counter() - started < 5  # the reviewer saw 126 s and 2.6 GB
    assert line == (
        f"error: {path}: not valid YAML (it is {len(text):,} characters long and qlap reads "
        f"at most {MAX_YAML_CHARS:,} (a scenario is a few thousand: is a long list written out "
        "in full?))"
    )


@pytest.mark.parametrize("where", ["scenario", "utterances", "set"])
def test_an_integer_of_5000_digits_is_one_line(tmp_path, where):
    huge = "9" * 5000
    if where == "scenario":
        scenario = Path(short_scenario(tmp_path)).read_text()
        text = re.sub(r"(?m)^seed: .*$", f"seed: {huge}", scenario)
        path = tmp_path / "s.yaml"
        path.write_text(text)
        line = one_line_error(qlap("run", path, "-m", "phri"))
        assert line.startswith(f"error: {path}: line ")
    elif where == "utterances":
        words = tmp_path / "words.yaml"
        words.write_text(f"- Mind the cone.\n- {huge}\n")
        line = one_line_error(
            qlap(
                "compare", short_scenario(tmp_path), "--methods", "quicklap", "--utterances", words
            )
        )
        assert line.startswith(f"error: --utterances {words}: not valid YAML (")
    else:
        args = ["compare", short_scenario(tmp_path), "--methods", "phri", "--set", f"seed={huge}"]
        line = one_line_error(qlap(*args))
        assert line.startswith("error: --set 'seed=999")
    assert "has 5,000 digits, too many to be a number qlap can use" in line
    assert len(line) < 400


@linux
def test_ctrl_c_inside_a_long_compiled_plan_is_honoured(tmp_path):
    path = _scenario_with(
        tmp_path, "slow", lambda r: r["simulation"]["planner"].update(iterations=10**8)
    )
    proc = qlap_process("run", path, "-m", "phri", env=environ(**{ALLOW_HUGE: "1"}))
    try:
        time.sleep(6)  # well inside the first plan (10⁸ SGD steps)
        os.killpg(proc.pid, signal.SIGINT)
        started = time.perf_counter()
        _, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert time.perf_counter() - started < 10
    assert proc.returncode == 130 and stderr.strip() == "interrupted"
