"""`qlap study`: counterbalancing, a two-block plan end to end from scripts, the report."""

import hashlib
import json
import sys

import pytest
import yaml
from study_helpers import short_scenario, write_script
from typer.testing import CliRunner

from qlap_cli.cli import app
from qlap_study.study.counterbalance import (
    assign,
    balanced_latin_square,
    design,
    normalise_participant,
    participant_number,
)
from qlap_study.study.plan import load_plan

runner = CliRunner()


def test_balanced_latin_squares_are_williams_designs():
    assert balanced_latin_square(2) == [[0, 1], [1, 0]]
    assert balanced_latin_square(4) == [[0, 1, 3, 2], [1, 2, 0, 3], [2, 3, 1, 0], [3, 0, 2, 1]]
    # Odd n: the n rows and their mirrors; for 3 conditions that is every order once.
    rows = balanced_latin_square(3)
    assert rows == [[0, 1, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0], [0, 2, 1], [1, 0, 2]]
    for n in (2, 3, 4, 5, 6):
        square = balanced_latin_square(n)
        follows = {}
        for row in square:
            assert sorted(row) == list(range(n))
            for a, b in zip(row, row[1:], strict=False):
                follows[(a, b)] = follows.get((a, b), 0) + 1
        assert len(set(follows.values())) == 1 and len(follows) == n * (n - 1)


def test_six_participants_of_the_shipped_plan_meet_every_method_in_every_scenario_twice():
    plan = load_plan("driving_nonexpert")
    blocks = [
        (plan.conditions[a.condition], plan.scenarios[a.scenario].stem, a.block)
        for number in range(1, 7)
        for a in assign(len(plan.conditions), number, plan.pairing)
    ]
    pairs = [(m, s) for m, s, _ in blocks]
    assert {pair: pairs.count(pair) for pair in set(pairs)} == {
        (m, s): 2 for m in plan.conditions for s in ("cp", "cpc3", "cpc4")
    }
    # Scenario order is balanced like method order: each scenario twice in each position.
    places = [(s, b) for _, s, b in blocks]
    assert {p: places.count(p) for p in set(places)} == {
        (s, b): 2 for s in ("cp", "cpc3", "cpc4") for b in (1, 2, 3)
    }
    # The condition orders are still the six rows of the Williams square.
    assert [[a.condition for a in assign(3, n)] for n in range(1, 7)] == balanced_latin_square(3)
    assert [(a.condition, a.scenario) for a in assign(3, 2)] == [(1, 2), (2, 0), (0, 1)]
    assert assign(3, 7) == assign(3, 1)  # the cycle is six participants


@pytest.mark.parametrize("n", [2, 4, 5, 6])
def test_every_cycle_balances_conditions_with_scenarios(n):
    d = design(n)
    pairs = [pair for row in d.rows for pair in row]
    counts = {pair: pairs.count(pair) for pair in set(pairs)}
    assert len(counts) == n * n and len(set(counts.values())) == 1
    # 5 conditions: a 10-row cycle; 2, 4 and 6 have no orthogonal mate, so rows × n.
    assert d.cycle == {2: 4, 4: 16, 5: 10, 6: 36}[n]
    assert [(c, c) for c in range(n)] == sorted(design(n, "fixed").rows[0])


@pytest.mark.parametrize("text", ["P01", "p01", "P1", "p1", "P001"])
def test_participant_ids_have_one_spelling(text):
    assert normalise_participant(text) == "P01"


@pytest.mark.parametrize(
    ("text", "number"), [("P07", 7), ("12", 12), ("pilot-3", 3), ("s_041", 41)]
)
def test_the_participant_number_comes_from_the_id(text, number):
    assert participant_number(text) == number


def plan_file(tmp_path, **changes):
    scenario = short_scenario(tmp_path, steps=60)
    raw = {
        "name": "two_blocks",
        "conditions": ["phri", "quicklap"],
        "scenarios": [scenario.name, scenario.name],
        "questionnaire": {
            "items": [
                {"construct": "understandability", "text": "The robot understood me."},
                {"construct": "ease_of_use", "text": "I kept correcting it.", "negative": True},
            ]
        },
        **changes,
    }
    path = tmp_path / "plan.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def scripts(tmp_path):
    folder = tmp_path / "scripts"
    folder.mkdir()
    for block, words in (("block-1", "Avoid the cone."), ("block-2", "Steer clear of the cone.")):
        write_script(folder / f"{block}.jsonl", [(20, 25), (40, 45)], [(20, words), (41, words)])
    return folder


def study(plan, participant, folder, out, answers):
    return runner.invoke(
        app,
        ["study", str(plan), "--participant", participant, "--input", f"script:{folder}",
         "--headless", "--out", str(out)],
        input="".join(f"{a}\n" for a in answers),
    )  # fmt: skip


def test_a_two_block_plan_runs_end_to_end_and_reports(tmp_path):
    plan, folder, out = plan_file(tmp_path), scripts(tmp_path), tmp_path / "out"
    # Likert answers for algorithm 1, notes, algorithm 2, notes, then the most preferred.
    first = study(plan, "P01", folder, out, ["5", "3", "jerky", "6", "2", "", "2"])
    assert first.exit_code == 0, first.output
    assert "phri" not in first.stdout and "quicklap" not in first.stdout  # names stay hidden
    second = study(plan, "P02", folder, out, ["4", "4", "", "7", "1", "", "1"])
    assert second.exit_code == 0, second.output
    p1 = json.loads((out / "P01" / "participant.json").read_text())
    p2 = json.loads((out / "P02" / "participant.json").read_text())
    assert [b["method"] for b in p1["blocks"]] == ["phri", "quicklap"]
    assert [b["method"] for b in p2["blocks"]] == ["quicklap", "phri"]
    for who, methods in (("P01", ["phri", "quicklap"]), ("P02", ["quicklap", "phri"])):
        for block, method in enumerate(methods, start=1):
            data = json.loads((out / who / f"block-{block}" / "session.json").read_text())
            assert data["method"] == method and data["label"] == f"Algorithm {block}"
            assert len(data["weights_per_update"]) == 2
            assert data["study"]["participant"] == who and data["study"]["code"] == block
    answers = json.loads((out / "P01" / "questionnaire.json").read_text())
    assert answers["likert"] == {"1": [5, 3], "2": [6, 2]} and answers["ranking"] == [2, 1]
    assert answers["notes"] == {"1": "jerky", "2": ""}

    report = runner.invoke(app, ["study", "report", str(out), "--json"])
    assert report.exit_code == 0, report.output
    summary = json.loads(report.stdout)
    rows = {r["method"]: r for r in summary["per_method"]}
    # phri: understandability 5 and 7; ease of use reversed: 8 - 3 = 5 and 8 - 1 = 7.
    assert rows["phri"]["constructs"]["understandability"] == {"mean": 6.0, "sem": 1.0, "n": 2}
    assert rows["phri"]["constructs"]["ease_of_use"] == {"mean": 6.0, "sem": 1.0, "n": 2}
    assert rows["quicklap"]["rank"] == {"mean": 2.0, "sem": 0.0, "n": 2}
    assert rows["phri"]["rank"]["mean"] == 1.0 and rows["phri"]["replay_regret"] is None
    assert (out / "study.png").stat().st_size > 10_000 and (out / "study_summary.json").is_file()
    import csv

    with (out / "study_summary.csv").open() as f:
        table = {r["method"]: r for r in csv.DictReader(f)}
    assert table["phri"]["construct_understandability_mean"] == "6.0"
    assert table["quicklap"]["rank_mean"] == "2.0" and table["quicklap"]["rank_n"] == "2"
    assert table["phri"]["caveat"].startswith("N = 2: fewer than 8 participants")


def test_a_test_on_few_participants_carries_a_caveat():
    from qlap_study.study.report import _friedman, caveat

    assert caveat(8) is None
    records = [
        {"participant": p, "method": m, "rank": r}
        for p, ranks in (("P01", (3, 2, 1)), ("P02", (3, 1, 2)), ("P03", (2, 3, 1)))
        for m, r in zip(("a", "b", "c"), ranks, strict=True)
    ]
    test = _friedman(records, ["a", "b", "c"], ["P01", "P02", "P03"], "rank")
    # Rank sums 8, 6, 4: χ² = 12 / (n k (k + 1)) · Σ R² − 3 n (k + 1) = 116 / 3 − 36 = 8 / 3.
    assert test["participants"] == 3 and test["statistic"] == pytest.approx(8 / 3)
    assert test["caveat"] == (
        "N = 3: fewer than 8 participants, so this is a pilot; read the p-value as "
        "descriptive, not as evidence"
    )


def test_a_rerun_resumes_and_only_asks_what_is_missing(tmp_path):
    plan, folder, out = plan_file(tmp_path), scripts(tmp_path), tmp_path / "out"
    interrupted = study(plan, "P01", folder, out, ["5"])
    assert interrupted.exit_code == 1
    assert interrupted.stderr.startswith("error: the questionnaire was not finished;")
    # The answer given before the interruption is kept and not asked again.
    again = study(plan, "P01", folder, out, ["3", "", "6", "2", "", "1"])
    assert again.exit_code == 0, again.output
    assert again.stdout.count("already done, skipped") == 2
    assert "The robot understood me. [1-7]" not in again.stdout.split("Algorithm 2")[0]
    answers = json.loads((out / "P01" / "questionnaire.json").read_text())
    assert answers["likert"] == {"1": [5, 3], "2": [6, 2]} and answers["ranking"] == [1, 2]
    assert answers["plan_sha256"] == hashlib.sha256(plan.read_bytes()).hexdigest()
    logged = [json.loads(line) for line in (out / "P01" / "events.jsonl").read_text().splitlines()]
    answered = [e for e in logged if e["event"] == "answer"]
    assert [e["key"] for e in answered] == [
        "likert/1/0", "likert/1/1", "notes/1", "likert/2/0", "likert/2/1", "notes/2", "rank/0"
    ]  # fmt: skip
    assert all(e["response_s"] >= 0 and e["time"].endswith("+00:00") for e in answered)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"conditions": ["phri"]}, "conditions: list two or more different learning rules"),
        ({"conditions": ["phri", "quick"]}, "conditions[1]: unknown rule 'quick'"),
        ({"scenarios": ["driving/c"]}, "scenarios: give one scenario per condition (2)"),
        ({"pairing": "random"}, "pairing: is 'random'; choose one of rotate, fixed"),
        ({"blocks": 3}, "blocks: unknown key"),
    ],
)
def test_a_bad_plan_is_one_line(tmp_path, changes, message):
    plan = plan_file(tmp_path, **changes)
    result = runner.invoke(app, ["study", str(plan), "--participant", "P1", "--headless"])
    assert result.exit_code == 1
    assert result.stderr.startswith(f"error: {plan}: {message}"), result.stderr
    assert result.stderr.count("\n") == 1


def test_missing_scripts_and_a_bad_participant_id_are_one_line(tmp_path):
    plan, out = plan_file(tmp_path), tmp_path / "out"
    (tmp_path / "empty").mkdir()
    result = study(plan, "P01", tmp_path / "empty", out, [])
    assert result.stderr.startswith(
        f"error: --input script:{tmp_path / 'empty'}: has no block-1.jsonl, block-2.jsonl"
    )
    result = study(plan, "Anna", tmp_path / "empty", out, [])
    assert result.stderr.startswith("error: --participant Anna: end the ID in the participant's")


def test_the_shipped_nonexpert_plan_mirrors_the_paper():
    plan = load_plan("driving_nonexpert")
    assert plan.conditions == ("phri", "language-only", "quicklap")
    assert [p.stem for p in plan.scenarios] == ["cp", "cpc3", "cpc4"]
    assert plan.familiarisation.scenario.stem == "c" and plan.speech and plan.input == "joystick"
    assert plan.questionnaire.scale == 7 and len(plan.questionnaire.items) == 8
    assert sum(i.negative for i in plan.questionnaire.items) == 3
    assert plan.stages == ("demonstration", "observation")


def test_an_interrupted_block_keeps_its_attempt_and_resumes_after_its_last_correction(
    tmp_path, monkeypatch
):
    from qlap_study import script

    plan, folder = plan_file(tmp_path), scripts(tmp_path)
    answers = ["5", "3", "", "6", "2", "", "1"]
    whole = study(plan, "P02", folder, tmp_path / "whole", answers)  # quicklap first
    assert whole.exit_code == 0, whole.output
    act = script.ScriptedPerson.act

    def ctrl_c_at_step_43(self, step, world):
        if step == 43:  # in the middle of the second correction (steps 40-45)
            raise KeyboardInterrupt
        return act(self, step, world)

    monkeypatch.setattr(script.ScriptedPerson, "act", ctrl_c_at_step_43)
    out = tmp_path / "out"
    first = study(plan, "p2", folder, out, answers)
    assert first.exit_code == 130
    assert "interrupted: everything so far is kept" in first.stderr
    block = out / "P02" / "block-1"
    assert not (block / "session.json").exists()
    events = [json.loads(line) for line in (block / "events.jsonl").read_text().splitlines()]
    kinds = [e["event"] for e in events]
    assert kinds[0] == "start" and kinds[-1] == "aborted" and kinds.count("update") == 1
    assert {"takeover", "release", "words", "language", "interpretation"} <= set(kinds)
    assert events[-1]["signal"] == "SIGINT"

    monkeypatch.setattr(script.ScriptedPerson, "act", act)
    again = study(plan, "P2", folder, out, answers)
    assert again.exit_code == 0, again.output
    assert "block-1: the interrupted attempt is kept as aborted-1.events.jsonl" in again.stdout
    assert "block-1: continuing after correction 1" in again.stdout
    kept = [
        json.loads(line) for line in (block / "aborted-1.events.jsonl").read_text().splitlines()
    ]
    assert [e["event"] for e in kept] == kinds  # the aborted attempt, untouched
    resumed = json.loads((block / "session.json").read_text())
    reference = json.loads((tmp_path / "whole" / "P02" / "block-1" / "session.json").read_text())
    # The replayed first correction and the live rest give the same weights, bit for bit.
    assert resumed["weights_per_update"] == reference["weights_per_update"]
    assert resumed["final_weights"] == reference["final_weights"]
    assert [u["text"] for u in resumed["utterances"]] == ["Avoid the cone.", "Avoid the cone."]
    assert resumed["resumed_from"] == {"events": "aborted-1.events.jsonl", "corrections": 1}
    assert resumed["study"]["aborted_attempts"] == ["aborted-1.events.jsonl"]
    log = [json.loads(line) for line in (block / "events.jsonl").read_text().splitlines()]
    assert [e["event"] for e in log].count("resumed") == 1 and log[-1]["event"] == "finished"
    assert not any(e["event"] == "resume_mismatch" for e in log)
    assert (out / "P02" / "block-2" / "session.json").is_file()
    assert (out / "P02" / "questionnaire.json").is_file()


def test_the_same_participant_in_any_spelling_is_one_and_another_id_with_their_number_is_refused(
    tmp_path,
):
    plan, folder, out = plan_file(tmp_path), scripts(tmp_path), tmp_path / "out"
    answers = ["5", "3", "", "6", "2", "", "1"]
    assert study(plan, "p1", folder, out, answers).exit_code == 0
    again = study(plan, "P01", folder, out, [])
    assert again.exit_code == 0 and again.stdout.count("already done, skipped") == 2
    assert sorted(p.name for p in out.iterdir()) == ["P01"]
    other = study(plan, "S1", folder, out, [])
    assert other.exit_code == 1
    assert other.stderr == (
        f"error: --participant S1: P01 in {out / 'P01'} already has number 1; "
        "give each participant their own number\n"
    )


def test_plan_show_counts_participants_per_order_row_and_names_the_incomplete(tmp_path):
    plan, folder, out = plan_file(tmp_path), scripts(tmp_path), tmp_path / "out"
    assert study(plan, "P01", folder, out, ["5", "3", "", "6", "2", "", "1"]).exit_code == 0
    assert study(plan, "P05", folder, out, ["5"]).exit_code == 1  # questionnaire unfinished
    shown = runner.invoke(app, ["study", "plan", str(plan), "--out", str(out), "--json"])
    assert shown.exit_code == 0, shown.output
    rows = json.loads(shown.stdout)["rows"]
    assert len(rows) == 4  # two conditions: no orthogonal mate, so 2 rows × 2 shifts
    assert rows[0]["participants"] == ["P01", "P05"] and rows[0]["complete"] == 1
    assert rows[0]["incomplete"] == {"P05": ["questionnaire"]}
    assert [r["participants"] for r in rows[1:]] == [[], [], []]
    assert [b["method"] for b in rows[0]["blocks"]] == ["phri", "quicklap"]
    table = runner.invoke(app, ["study", "plan", str(plan), "--out", str(out), "--show"])
    assert "P05: questionnaire" in table.stdout and "2 participants in" in table.stdout


def test_export_writes_tidy_csvs_with_provenance(tmp_path):
    import csv

    plan, folder, out = plan_file(tmp_path), scripts(tmp_path), tmp_path / "out"
    assert study(plan, "P01", folder, out, ["5", "3", "jerky", "6", "2", "", "2"]).exit_code == 0
    result = runner.invoke(app, ["study", "export", str(out)])
    assert result.exit_code == 0, result.output

    def read(name):
        with (out / "export" / name).open() as f:
            return list(csv.DictReader(f))

    answers, blocks, corrections = read("answers.csv"), read("blocks.csv"), read("corrections.csv")
    sha = hashlib.sha256(plan.read_bytes()).hexdigest()
    likert = [a for a in answers if a["kind"] == "likert"]
    assert [(a["code"], a["method"], a["answer"], a["scored"]) for a in likert] == [
        ("1", "phri", "5", "5"), ("1", "phri", "3", "5"),
        ("2", "quicklap", "6", "6"), ("2", "quicklap", "2", "6"),
    ]  # fmt: skip
    assert [a["text"] for a in answers if a["kind"] == "note"] == ["jerky", ""]
    ranks = [(a["code"], a["place"], a["answer"]) for a in answers if a["kind"] == "rank"]
    assert ranks == [("2", "1", "2"), ("1", "2", "1")]
    assert all(float(a["response_s"]) >= 0 for a in likert)
    assert [(b["block"], b["method"], b["corrections"]) for b in blocks] == [
        ("1", "phri", "2"), ("2", "quicklap", "2")
    ]  # fmt: skip
    assert [b["rank_score"] for b in blocks] == ["1", "2"]
    assert len(corrections) == 4
    assert [c["words"] for c in corrections] == ["Avoid the cone."] * 2 + [
        "Steer clear of the cone."
    ] * 2
    for row in (*answers, *blocks, *corrections):
        assert row["plan_sha256"] == sha and row["qlap_version"] == "0.1.0"
    for row in (*blocks, *corrections):
        assert row["session_started"].endswith("+00:00") and row["device"].startswith("script")
    session = json.loads((out / "P01" / "block-1" / "session.json").read_text())
    first = corrections[0]
    for i, name in enumerate(session["features"]):
        expected = session["weights_per_update"][0][i] - session["weights_initial"][name]
        assert float(first[f"dtheta_{name}"]) == expected
        assert float(first[f"dphi_{name}"]) == session["dphi_per_update"][0][i]
    # The same rows are beside each session, and the answers beside the questionnaire.
    assert (out / "P01" / "block-1" / "corrections.csv").read_text().count("\n") == 3
    assert (out / "P01" / "answers.csv").read_text().count("\n") == 1 + len(answers)


def test_sigterm_is_handled_as_ctrl_c():
    import os
    import signal
    import time

    from qlap_study.events import Terminated, interrupts_as_keyboard

    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(Terminated), interrupts_as_keyboard():
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)  # the handler interrupts this at once
    assert signal.getsignal(signal.SIGTERM) == before


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="DISPLAY is X11/Wayland")
def test_no_display_is_one_line(monkeypatch, tmp_path):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.delenv("SDL_VIDEODRIVER", raising=False)
    plan = plan_file(tmp_path)
    result = runner.invoke(app, ["study", str(plan), "-p", "P1", "--out", str(tmp_path / "o")])
    assert result.exit_code == 1
    assert result.stderr == (
        "error: no display to open the window on (DISPLAY is not set); run it on the lab "
        "computer's desktop, or use --headless with --input script:FILE\n"
    )
