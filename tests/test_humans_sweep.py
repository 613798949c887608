"""`qlap compare --human`: simulated people as a grid axis, the human column, the robustness
table and figure, and resuming."""

import csv
import json
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from qlap_cli.cli import app
from qlap_cli.sweep import summary
from qlap_cli.sweep.plan import OWN_WORDS

pytestmark = pytest.mark.driving
ROOT = Path(__file__).resolve().parents[1]
cli = CliRunner()
WORDS = ["Avoid the obstacle.", "Steer clear of the cone."]


@pytest.fixture
def grid(tmp_path):
    """A 100-step C with two corrections and two utterances: ~10 short episodes a sweep."""
    raw = yaml.safe_load((ROOT / "scenarios" / "driving" / "c.yaml").read_text())
    raw["name"] = "C-short"
    raw["episode"] = {"steps": 100, "windows": [[45, 55], [85, 95]]}
    scenario = tmp_path / "c-short.yaml"
    scenario.write_text(yaml.safe_dump(raw))
    words = tmp_path / "words.txt"
    words.write_text("\n".join(WORDS))

    def compare(*extra, out="out"):
        args = ["compare", str(scenario), "--methods", "phri,quicklap", "--utterances"]
        args += [str(words), "--seeds", "1", "--workers", "2", "--out", str(tmp_path / out)]
        result = cli.invoke(app, [*args, *extra])
        return result, tmp_path / out

    return compare


def rows_of(out):
    with open(out / "results.csv", newline="") as handle:
        return list(csv.DictReader(handle))


def test_the_human_axis_column_grouping_and_figure(grid):
    result, out = grid("--human", "expert,noisy,misleading,silent")
    assert result.exit_code == 0, result.output
    # expert and noisy say each utterance (phri once, quicklap twice); misleading and silent
    # choose their own words, so quicklap runs once for them too.
    assert "10 episodes run, 0 already done" in result.output
    rows = rows_of(out)
    assert list(rows[0])[:6] == ["scenario", "method", "human", "overrides", "utterance", "seed"]
    assert {r["status"] for r in rows} == {"ok"}
    by = {(r["human"], r["method"], r["utterance"]): r for r in rows}
    assert {u for h, _, u in by if h in ("misleading", "silent")} == {OWN_WORDS}
    # pHRI reads no words: the same numbers for every person with the expert's hands ...
    phri = {
        h: by[(h, "phri", OWN_WORDS if h in ("misleading", "silent") else WORDS[0])]
        for h in ("expert", "noisy", "misleading", "silent")
    }
    assert phri["misleading"]["nmse"] == phri["silent"]["nmse"] == phri["expert"]["nmse"]
    assert phri["misleading"]["w_cone_distance"] == phri["expert"]["w_cone_distance"]
    # ... and other numbers with noisy hands.
    assert phri["noisy"]["nmse"] != phri["expert"]["nmse"]
    # The person is part of what a row depends on.
    assert len({r["fingerprint"] for r in rows if r["method"] == "phri"}) == 4
    data = json.loads((out / "summary.json").read_text())
    assert data["humans"] == ["expert", "noisy", "misleading", "silent"]
    cells = {(c["human"], c["method"]): c for c in data["by_human"]}
    scenario = {(c["human"], c["method"]): c for c in data["by_scenario"]}
    assert cells[("silent", "quicklap")]["nmse"] == scenario[("silent", "quicklap")]["nmse"]
    assert (out / "robustness.png").stat().st_size > 10_000
    assert "NMSE by simulated person" in result.output
    assert "C-short · misleading" in result.output
    again, _ = grid("--human", "expert,noisy,misleading,silent")
    assert "0 episodes run, 10 already done" in again.output


def test_one_human_draws_no_robustness_figure_and_expert_rows_match_a_plain_sweep(grid):
    plain, out = grid(out="plain")
    assert plain.exit_code == 0, plain.output
    assert not (out / "robustness.png").exists()
    assert {r["human"] for r in rows_of(out)} == {"expert"}
    named, again = grid("--human", "expert", out="named")
    assert named.exit_code == 0, named.output
    keep = ("method", "utterance", "nmse", "replay_regret", "fingerprint")
    assert [{k: r[k] for k in keep} for r in rows_of(again)] == [
        {k: r[k] for k in keep} for r in rows_of(out)
    ]


def test_human_parameters_are_a_set_axis_on_the_chosen_model(grid):
    result, out = grid("--human", "noisy", "--set", "human.sigma=0,0.4", "--methods", "phri")
    assert result.exit_code == 0, result.output
    rows = {r["overrides"]: r for r in rows_of(out)}
    assert set(rows) == {"human.sigma=0", "human.sigma=0.4"}
    assert {r["human"] for r in rows.values()} == {"noisy"}
    plain, base = grid("--methods", "phri", out="base")
    # No noise is the expert exactly; some noise is not.
    assert rows["human.sigma=0"]["nmse"] == rows_of(base)[0]["nmse"]
    assert rows["human.sigma=0.4"]["nmse"] != rows_of(base)[0]["nmse"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--human", "expert,nosy"], "error: --human: unknown human model 'nosy'; choose from"),
        (["--human", " , "], "error: --human is empty"),
        (["--human", "noisy", "--set", "human=silent"], "--human or --set human=..., not both"),
        (["--set", "human.sigma=0.1"], "human.name: is required but missing"),
    ],
)
def test_bad_human_axes_are_one_line(grid, args, message):
    result, _ = grid(*args)
    assert result.exit_code == 1
    assert message in result.stderr and result.stderr.count("\n") == 1


def test_rows_from_before_human_models_are_the_experts():
    rows = [
        {
            "scenario": "C",
            "method": "phri",
            "utterance": "u",
            "seed": 1,
            "status": "ok",
            "nmse": 0.5,
            "replay_regret": 3.0,
        },
    ]
    data = summary.summarise(rows)
    assert data["humans"] == ["expert"]
    assert data["by_scenario"][0]["human"] == "expert"


def test_by_human_is_the_mean_over_scenarios_with_the_sem_across_them():
    cells = [
        {
            "scenario": s,
            "human": "noisy",
            "method": "quicklap",
            "overrides": "",
            "nmse": x,
            "sem": 0.01,
            "replay_regret": 10 * x,
            "replay_regret_sem": 0.1,
            "episodes": 6,
            "degraded": 0,
            "failed": 1 if s == "C" else 0,
        }
        for s, x in (("C", 0.2), ("CP", 0.4), ("CPC-3", 0.6))
    ]
    (entry,) = summary.by_human(cells)
    assert entry["nmse"] == pytest.approx(0.4)
    assert entry["sem"] == pytest.approx(0.2 / 3**0.5)
    assert entry["replay_regret"] == pytest.approx(4.0)
    assert (entry["scenarios"], entry["episodes"], entry["failed"]) == (3, 18, 1)
    (alone,) = summary.by_human(cells[:1])
    assert (alone["nmse"], alone["sem"]) == (0.2, 0.01)


def test_the_plan_runs_people_with_their_own_words_once_per_seed():
    from qlap_cli import assemble
    from qlap_cli.sweep import plan

    scn = assemble.scenario("driving/c")
    methods = [assemble.updater("phri"), assemble.updater("quicklap")]
    # The generic --set human=... path gives the same column as --human.
    for axis in (plan.human_axis("noisy,silent"), plan.Axis("human", ("noisy", "silent"))):
        jobs = plan.plan([scn], methods, ["a", "b"], 2, axes=[axis])
        got = {(j.human, j.method, j.utterance, j.reported_under) for j in jobs}
        assert got == {
            ("noisy", "phri", None, ("a", "b")),
            ("noisy", "quicklap", "a", ("a",)),
            ("noisy", "quicklap", "b", ("b",)),
            ("silent", "phri", None, (OWN_WORDS,)),
            ("silent", "quicklap", None, (OWN_WORDS,)),
        }
        assert len(jobs) == 2 * 5 and {j.overrides for j in jobs} == {""}
    assert plan.describe((("human", {"name": "noisy"}), ("human.sigma", 0.4))) == (
        "human=noisy; human.sigma=0.4"
    )
