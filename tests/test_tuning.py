"""Leak-free tuning (``--tune-on``): the setting is chosen on one split and reported on another."""

import csv
import json

import pytest
from test_compare import read_rows, short_scenario
from typer.testing import CliRunner

from qlap_cli.cli import app
from qlap_cli.errors import QlapError
from qlap_cli.sweep import summary, tuning

runner = CliRunner()


def row(scenario, seed, overrides, nmse, utterance="u", method="m"):
    return {
        "scenario": scenario,
        "method": method,
        "human": "expert",
        "overrides": overrides,
        "utterance": utterance,
        "seed": seed,
        "status": "ok",
        "nmse": nmse,
        "replay_regret": 10 * nmse,
    }


def tuned(rows, split, metric="nmse"):
    data = summary.summarise(rows, metric, tune_on=split)
    choices = {(c["scenario"], c["method"]): c for c in data["tuning"]}
    cells = {(c["scenario"], c["method"]): c for c in data["tuned"]}
    return data, choices, cells


# Seed 1 prefers s=1; seeds 2 and 3 (and all three together) prefer s=2.
SEEDED = [
    row("A", 1, "s=1", 0.1),
    row("A", 1, "s=2", 0.2),
    row("A", 2, "s=1", 0.9),
    row("A", 2, "s=2", 0.0),
    row("A", 3, "s=1", 0.7),
    row("A", 3, "s=2", 0.1),
]


def test_seeds_split_chooses_on_the_smallest_seeds_and_reports_the_others():
    data, choices, cells = tuned(SEEDED, "seeds:1")
    assert choices[("A", "m")]["overrides"] == "s=1"
    assert choices[("A", "m")]["selection_value"] == 0.1
    assert choices[("A", "m")]["chosen_on"] == {"seeds": [1]}
    # reported on seeds 2 and 3 only: the mean of 0.9 and 0.7
    assert cells[("A", "m")]["overrides"] == "s=1"
    assert cells[("A", "m")]["nmse"] == pytest.approx(0.8)
    assert cells[("A", "m")]["episodes"] == 2
    info = data["tune_on"]
    assert info["split"] == "seeds:1" and info["metric"] == "nmse"
    assert info["tuning_seeds"] == {"A": [1]} and info["report_seeds"] == {"A": [2, 3]}
    assert info["budget"] == {"m": 2}
    assert "mean NMSE against θ*" in info["selection"]


def test_in_sample_is_the_old_choice_and_says_so():
    data, choices, cells = tuned(SEEDED, "reported")
    assert choices[("A", "m")]["overrides"] == "s=2"
    assert cells[("A", "m")]["nmse"] == pytest.approx(0.1)
    assert data["tune_on"]["description"].startswith("in-sample")


def test_report_rows_never_influence_the_choice():
    base = tuned(SEEDED, "seeds:2")[1][("A", "m")]["overrides"]
    for swing in (-5.0, 0.0, 5.0):
        changed = [
            {**r, "nmse": r["nmse"] + swing * (r["overrides"] == base)} if r["seed"] == 3 else r
            for r in SEEDED
        ]
        _, choices, cells = tuned(changed, "seeds:2")
        assert choices[("A", "m")]["overrides"] == base
        assert cells[("A", "m")]["nmse"] == pytest.approx(changed[4 + (base == "s=2")]["nmse"])
    # ... while the tuning rows do
    flipped = [
        {**r, "nmse": 1.0} if (r["seed"], r["overrides"]) == (1, "s=1") else r for r in SEEDED
    ]
    assert tuned(flipped, "seeds:1")[1][("A", "m")]["overrides"] == "s=2"


def test_leave_one_scenario_out_uses_only_the_other_scenarios():
    values = {"A": (0.1, 0.9), "B": (0.5, 0.2), "C": (0.6, 0.4)}
    rows = [
        row(s, 1, o, v)
        for s, pair in values.items()
        for o, v in zip(("s=1", "s=2"), pair, strict=True)
    ]
    _, choices, cells = tuned(rows, "scenarios")
    # A: B and C together prefer s=2 (0.3 < 0.55), although A itself prefers s=1
    assert choices[("A", "m")]["overrides"] == "s=2"
    assert choices[("A", "m")]["selection_value"] == pytest.approx(0.3)
    assert choices[("A", "m")]["chosen_on"] == {"scenarios": ["B", "C"]}
    assert cells[("A", "m")]["nmse"] == 0.9
    # B: A and C give s=1 0.35, s=2 0.65
    assert choices[("B", "m")]["overrides"] == "s=1" and cells[("B", "m")]["nmse"] == 0.5
    # A's own numbers cannot move A's choice
    moved = [
        {**r, "nmse": 0.0} if (r["scenario"], r["overrides"]) == ("A", "s=1") else r for r in rows
    ]
    assert tuned(moved, "scenarios")[1][("A", "m")]["overrides"] == "s=2"


def test_replay_regret_can_select_and_an_unequal_budget_is_named():
    rows = [*SEEDED, row("A", 1, "", 0.3, method="one"), row("A", 2, "", 0.3, method="one")]
    rows += [row("A", seed, f"t={t}", 0.5, method="three") for seed in (1, 2) for t in range(3)]
    data, choices, _ = tuned(rows, "seeds:1", "replay_regret")
    assert data["tune_on"]["budget"] == {"m": 2, "one": 1, "three": 3}
    assert choices[("A", "m")]["selection_value"] == pytest.approx(1.0)  # 10 × 0.1
    warning = tuning.unequal_budget(data)
    assert "m 2, three 3" in warning and "one" not in warning


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("seeds", "choose one of reported, seeds:K, scenarios"),
        ("seeds:0", "seeds:K needs a whole number K ≥ 1"),
        ("seeds:x", "seeds:K needs a whole number"),
        ("loso", "choose one of"),
    ],
)
def test_bad_splits_are_one_line(text, message):
    with pytest.raises(QlapError) as err:
        tuning.parse_split(text)
    assert str(err.value).startswith(f"--tune-on {text}: ") and message in str(err.value)


def test_a_split_the_rows_cannot_make_is_one_line():
    with pytest.raises(QlapError, match="scenario A has 3 seeds in these rows"):
        summary.summarise(SEEDED, "nmse", tune_on="seeds:3")
    with pytest.raises(QlapError, match="give --seeds more than 2"):
        tuning.check_split(tuning.Split("seeds", 2), 4, 2)
    with pytest.raises(QlapError, match="needs at least two scenarios"):
        tuning.check_split(tuning.Split("scenarios"), 1, 5)


def _edit_rows(out, change):
    path = out / "results.csv"
    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    for r in rows:
        change(r)
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


@pytest.mark.driving
def test_tune_on_held_out_seeds_is_one_command_for_every_rule_quicklap_included(tmp_path):
    out = tmp_path / "out"
    words = tmp_path / "words.txt"
    words.write_text("Steer clear of the cone.\nBe careful.\n")
    args = [
        "compare",
        short_scenario(tmp_path),
        *("--methods", "phri,quicklap", "--utterances", str(words), "--seeds", "3"),
        *("--tune", "phri:learning.lr.phri=0.5,4", "--tune", "quicklap:learning.cap=1,20"),
        *("--tune-on", "seeds:1", "--out", str(out), "--workers", "2", "--json"),
    ]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["tune_on"]["split"] == "seeds:1"
    assert data["tune_on"]["tuning_seeds"] == {"C-short": [674346514]}
    assert data["tune_on"]["report_seeds"] == {"C-short": [674346515, 674346516]}
    assert data["tune_on"]["budget"] == {"phri": 2, "quicklap": 2}
    printed = " ".join(result.stderr.split())  # the console wraps long lines
    assert "tuned on seeds:1: held-out seeds" in printed
    assert "selected by lowest mean NMSE against θ* (--tune-by nmse)" in printed
    assert "candidate settings per rule: phri 2, quicklap 2" in printed

    rows = read_rows(out)

    def argmin_on(method, seed):
        mine = [r for r in rows if r["method"] == method and int(r["seed"]) == seed]
        means = {}
        for o in dict.fromkeys(r["overrides"] for r in mine):
            values = [float(r["nmse"]) for r in mine if r["overrides"] == o]
            means[o] = sum(values) / len(values)
        return min(means, key=means.get)

    chosen = {c["method"]: c["overrides"] for c in data["tuning"]}
    assert chosen == {m: argmin_on(m, 674346514) for m in ("phri", "quicklap")}
    for cell in data["tuned"]:
        assert cell["episodes"] == 4  # rows of the 2 report seeds × 2 utterances only

    # Make the setting not chosen unbeatable on the report seeds: the choice stays.
    other = {
        m: next(r["overrides"] for r in rows if r["method"] == m and r["overrides"] != chosen[m])
        for m in chosen
    }

    def favour_other_on_report_seeds(r):
        if int(r["seed"]) != 674346514 and r["overrides"] == other[r["method"]]:
            r["nmse"] = "0.0"

    _edit_rows(out, favour_other_on_report_seeds)
    again = runner.invoke(app, ["report", str(out), "--tune-on", "seeds:1", "--json"])
    assert again.exit_code == 0, again.output
    assert {c["method"]: c["overrides"] for c in json.loads(again.stdout)["tuning"]} == chosen

    # The same edit on the tuning seed flips it.
    def favour_other_on_tuning_seed(r):
        if int(r["seed"]) == 674346514 and r["overrides"] == other[r["method"]]:
            r["nmse"] = "0.0"

    _edit_rows(out, favour_other_on_tuning_seed)
    flipped = runner.invoke(app, ["report", str(out), "--tune-on", "seeds:1", "--json"])
    assert {c["method"]: c["overrides"] for c in json.loads(flipped.stdout)["tuning"]} == other


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--tune-on", "seeds:1"], "--tune-on seeds:1: nothing is tuned"),
        (
            ["--tune", "phri:learning.lr.phri=1,2", "--tune-on", "seeds:2", "--seeds", "2"],
            "--tune-on seeds:2: the sweep has 2 seeds per scenario",
        ),
        (["--tune", "phri:learning.lr.phri=1,2", "--tune-on", "scenarios"], "at least two"),
        (["--tune", "phri:learning.lr.phri=1,2", "--tune-on", "half"], "--tune-on half: choose"),
    ],
)
def test_bad_tune_on_is_one_line_before_anything_runs(tmp_path, flags, message):
    out = tmp_path / "o"
    result = runner.invoke(
        app, ["compare", "driving/c", "--methods", "phri", *flags, "--out", str(out)]
    )
    assert result.exit_code != 0
    assert message in result.output and "Traceback" not in result.output
    assert not (out / "results.csv").exists()
