"""Every input bounded before work starts (issue 24, rows 1, 3, 4 and the YAML integer of
row 5): an utterance over the limit, an episode whose cost is absurd, a million correction
windows and an integer of any size are each one line naming the field, in well under a
second, and the folders qlap writes stay readable by qlap whatever they hold."""

from pathlib import Path

import pytest
import yaml
from faultkit import qlap, rows, short_scenario

from qlap_cli.scenario import UTTERANCE_LIMIT
from qlap_cli.sweep.results import read_results, write_results
from qlap_cli.testing import one_line_error

pytestmark = pytest.mark.driving

TOO_LONG = "a" * 140_000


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
