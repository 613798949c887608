"""``--set simulation.layout=random``: seeds become independent replicates; paper stays paper."""

import csv

import pytest
from typer.testing import CliRunner

from qlap_cli.cli import app

pytestmark = pytest.mark.driving
runner = CliRunner()


def nmse_by_seed(out):
    with open(out / "results.csv", newline="") as handle:
        rows = [r for r in csv.DictReader(handle) if r["utterance"] == "Be careful."]
    return {(r["overrides"], int(r["seed"])): float(r["nmse"]) for r in rows}


def test_random_layouts_make_scenario_c_seeds_differ_and_paper_layouts_stay_copies(tmp_path):
    out = tmp_path / "out"
    args = ["compare", "driving/c", "--methods", "phri", "--seeds", "3", "--workers", "2"]
    layouts = ["--set", "simulation.layout=paper,random", "--out", str(out)]
    result = runner.invoke(app, [*args, *layouts])
    assert result.exit_code == 0, result.output
    nmse = nmse_by_seed(out)
    paper = [nmse[("simulation.layout=paper", 674346514 + i)] for i in range(3)]
    random = [nmse[("simulation.layout=random", 674346514 + i)] for i in range(3)]
    # The paper's C: every correction happens before the jittered cones, so seeds are copies
    # of the authors' 0.69227.
    assert paper == [paper[0]] * 3 and paper[0] == pytest.approx(0.69227, abs=2e-5)
    assert len(set(random)) == 3 and all(abs(r - paper[0]) > 1e-3 for r in random)


def test_a_bad_layout_is_one_line_before_anything_runs(tmp_path):
    out = tmp_path / "out"
    result = runner.invoke(
        app,
        ["compare", "driving/c", "--methods", "phri", "--set", "simulation.layout=shuffled"]
        + ["--out", str(out)],
    )
    assert result.exit_code != 0
    assert "simulation.layout: is 'shuffled'; choose one of paper, random" in result.output
    assert not (out / "results.csv").exists()
