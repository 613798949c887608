"""`qlap compare` and `qlap report --against`: every cell's interval and effective n, the
pairwise table and the warning about seeds that are copies."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from qlap_cli.cli import app
from qlap_cli.sweep import stats

pytestmark = pytest.mark.driving
ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """pHRI and QuickLAP on a short C (two corrections, both at cones the seed does not
    move), the paper's 6 utterances × 2 seeds."""
    tmp = tmp_path_factory.mktemp("pairwise")
    raw = yaml.safe_load((ROOT / "scenarios" / "driving" / "c.yaml").read_text())
    raw["name"] = "C-short"
    raw["episode"] = {"steps": 70, "windows": [[20, 25], [40, 45]]}
    scenario = tmp / "c_short.yaml"
    scenario.write_text(yaml.safe_dump(raw, sort_keys=False))
    out = tmp / "out"
    args = ["compare", str(scenario), "--methods", "phri,quicklap", "--utterances", "paper"]
    args += ["--seed-list", "3,4", "--backend", "mock", "--out", str(out), "--workers", "2"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    with open(out / "results.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    return out, result, json.loads((out / "summary.json").read_text()), rows


def entry(summary, metric, rule="quicklap", scope="C-short"):
    (found,) = [
        e
        for e in summary["pairwise"]["entries"]
        if (e["metric"], e["rule"], e["scope"]) == (metric, rule, scope)
    ]
    return found


def test_pairwise_entry_is_the_paired_difference_of_the_rows(sweep):
    _, result, summary, rows = sweep
    assert summary["pairwise"]["against"] == "phri"
    assert summary["pairwise"]["reference"] == ["phri"]
    e = entry(summary, "nmse")
    assert e["reference"] == "phri" and e["human"] == "expert"
    by = {(r["method"], r["utterance"], r["seed"]): float(r["nmse"]) for r in rows}
    units = [(u, s) for u in summary["utterances"] for s in ("3", "4")]
    rule = [by[("quicklap", u, s)] for u, s in units]
    reference = [by[("phri", u, s)] for u, s in units]
    expected = stats.paired(rule, reference, rows=[u for u, _ in units], cols=[s for _, s in units])
    assert e["n"] == 12 and e["n_effective"] == 6
    # The seeds are copies: the sign test runs over the six utterances (6 of 6: 2 · 2⁻⁶).
    assert e["p_value"] == pytest.approx(0.03125)
    assert e["n_effective"] == expected.n_effective
    assert e["diff"] == pytest.approx(expected.diff)
    assert e["diff"] == pytest.approx(np.mean(rule) - np.mean(reference))
    assert e["p_improve"] == expected.p_improve
    assert e["p_value"] == expected.p_value
    assert (e["ci"] is None) == (expected.ci is None)
    assert len(e["ci"]) == 2 and e["ci"] == pytest.approx(list(expected.ci))
    assert e["ci"][0] <= e["diff"] <= e["ci"][1]
    assert e["verdict"] == expected.verdict == "better"
    # Holm across the entries shown: one per measure here, so unadjusted.
    nmse_entries = [x for x in summary["pairwise"]["entries"] if x["metric"] == "nmse"]
    assert len(nmse_entries) == 1 and e["p_adjusted"] == e["p_value"]
    for metric in ("replay_regret_direction", "replay_regret"):
        assert entry(summary, metric)["n"] == 12
    assert "NMSE: each rule − phri on matched units" in " ".join(result.output.split())


def test_cells_report_n_effective_n_and_seeds_that_are_copies(sweep):
    _, result, summary, _ = sweep
    cells = {c["method"]: c for c in summary["by_scenario"]}
    phri, quicklap = cells["phri"], cells["quicklap"]
    # pHRI runs once per seed and is reported under each utterance; both seeds drive the
    # same episode up to step 70, so one outcome stands for all twelve rows.
    assert (phri["n"], phri["n_effective"], phri["ci"]) == (12, 1, None)
    assert phri["seed_copies"] == 6
    assert quicklap["n"] == 12 and quicklap["n_effective"] == 6 and quicklap["seed_copies"] == 6
    assert quicklap["ci"][0] <= quicklap["nmse"] <= quicklap["ci"][1]
    warnings = summary["warnings"]
    assert any(w.startswith("C-short · phri: 6 of 12 rows repeat another seed") for w in warnings)
    printed = " ".join(result.output.split())  # rich wraps long lines
    assert "C-short · phri: 6 of 12 rows repeat another seed's episode bit for bit" in printed
    assert "seeds are copies, not replicates" in printed
    assert "n 12 (1 distinct)" in printed


def test_report_against_another_rule_reverses_the_difference(sweep):
    out, _, summary, _ = sweep
    result = runner.invoke(app, ["report", str(out), "--against", "quicklap", "--json"])
    assert result.exit_code == 0, result.output
    back = json.loads(result.stdout)
    assert back["pairwise"]["reference"] == ["quicklap"]
    reversed_ = entry(back, "nmse", rule="phri")
    forward = entry(summary, "nmse")
    assert reversed_["diff"] == pytest.approx(-forward["diff"])
    assert reversed_["p_improve"] == pytest.approx(1 - forward["p_improve"])
    assert "each rule − quicklap" in " ".join(result.stderr.split())
    # The rest of the summary is rebuilt exactly.
    assert back["by_scenario"] == summary["by_scenario"]


def test_a_rule_not_in_the_sweep_is_one_line(sweep, tmp_path):
    out, _, _, _ = sweep
    result = runner.invoke(app, ["report", str(out), "--against", "masked"])
    assert result.exit_code == 1
    assert result.stderr == (
        "error: --against masked: not a rule of this sweep; choose one of phri, quicklap\n"
    )
    result = runner.invoke(
        app,
        ["compare", "driving/c", "--methods", "phri", "--against", "oracle"],
    )
    assert result.exit_code == 1
    assert result.stderr == "error: --against oracle: not one of --methods (phri)\n"
