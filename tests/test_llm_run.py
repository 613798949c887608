"""Closed-loop driving episodes (`qlap run`, `qlap compare`) whose words are interpreted by a
language model over HTTP: a loopback OpenAI-compatible server, reached through litellm."""

import json
import shutil

import numpy as np
import pytest
from fake_openai import FakeOpenAI, content, paper_map_delta
from fake_openai import status as http_status
from typer.testing import CliRunner

from qlap_cli import assemble
from qlap_cli.cli import app

pytest.importorskip("litellm")
pytestmark = [pytest.mark.llm, pytest.mark.driving]

runner = CliRunner()
GATE = [0.0, 0.0, 0.0, 1.0]
MU = [0.0, 0.0, 0.0, 3.0]
CONFIDENCE = [0.2, 0.2, 0.2, 0.9]
DUMMY_KEY = "sk-test-run-0123456789abcdefDUMMY"
INTERVENTIONS = 4  # scenario C's windows
REQUESTS = 2 * INTERVENTIONS  # LM_att and LM_pref at each


@pytest.fixture
def server():
    with FakeOpenAI(gate=GATE, mu=MU, confidence=CONFIDENCE) as fake:
        yield fake


def run(server, out, cache, *extra, backend="local", method="quicklap"):
    args = f"run driving/c -m {method} -b {backend} --api-base {server.url} --out {out} --json"
    args = args.split()
    args += ["--cache", str(cache)] if cache is not None else ["--no-cache"]
    if backend == "local":
        args += ["--model", "llama3"]
    return runner.invoke(app, [*args, *extra])


def result_of(outcome):
    assert outcome.exit_code == 0, outcome.output
    return json.loads(outcome.stdout)


def steps(data):
    weights = np.array([list(data["weights_initial"].values()), *data["weights_per_update"]])
    return np.diff(weights, axis=0), np.array(data["dphi_per_update"])


def test_scripted_words_move_every_update_as_the_maths_says(server, tmp_path):
    data = result_of(run(server, tmp_path / "out", tmp_path / "cache"))
    assert server.count() == REQUESTS
    assert data["fallbacks"] == []
    params = assemble.scenario("driving/c").learning.as_dict()
    deltas, dphis = steps(data)
    assert len(deltas) == INTERVENTIONS
    for delta, dphi in zip(deltas, dphis, strict=True):
        assert delta == pytest.approx(paper_map_delta(dphi, GATE, CONFIDENCE, MU, params), abs=1e-9)
    # Language pulls the cone weight up far faster than the corrections alone would.
    assert data["final_weights"]["cone_distance"] > 10
    for interp in data["interpretations"]:
        assert interp["gate"]["cone_distance"] == 1.0
        for stage in ("attention", "preference"):
            trace = interp["trace"][stage]
            assert trace["model"] == "openai/llama3" and trace["cached"] is False
            assert trace["attempts"] == 1 and len(trace["prompt_hash"]) == 16
    saved = json.loads((tmp_path / "out" / "result.json").read_text())
    assert saved["final_weights"] == data["final_weights"]


def test_a_rerun_with_the_cache_makes_zero_requests_and_the_same_numbers(server, tmp_path):
    first = result_of(run(server, tmp_path / "a", tmp_path / "cache"))
    assert server.count() == REQUESTS
    second = result_of(run(server, tmp_path / "b", tmp_path / "cache"))
    assert server.count() == REQUESTS  # zero requests on the second run
    for key in ("weights_per_update", "dphi_per_update", "final_weights", "nmse"):
        assert second[key] == first[key]
    traces = [i["trace"][s] for i in second["interpretations"] for s in ("attention", "preference")]
    assert all(t["cached"] and t["attempts"] == 0 for t in traces)


def test_a_shared_cache_replays_offline_and_a_miss_stops_the_run(server, tmp_path):
    first = result_of(run(server, tmp_path / "a", tmp_path / "mine"))
    shared = tmp_path / "theirs"
    shutil.copytree(tmp_path / "mine", shared)
    server.__exit__(None, None, None)  # the colleague has no server and no key
    replay = result_of(run(server, tmp_path / "b", shared, "--offline"))
    assert replay["final_weights"] == first["final_weights"]
    missed = run(server, tmp_path / "c", shared, "--offline", "--utterance", "Slow down.")
    assert missed.exit_code == 1
    assert missed.stderr.startswith("error: --offline: no cached reply")
    assert len(missed.stderr.strip().splitlines()) == 1
    server.__enter__()


def test_faults_end_in_retries_repairs_or_recorded_fallbacks(server, tmp_path, monkeypatch):
    monkeypatch.setenv("QLAP_LLM_RETRIES", "1")
    bad_twice = [content("no idea"), content('{"gate": [1, 2, 3, 4]}')]
    retried_and_repaired = [
        http_status(429),
        content("```\n{'gate': [0, 0, 0, +1]}\n```"),
        content('{"mu": [0, 0, 0, 3], "confidence": [0.2, 0.2, 0.2, 0.9]}'),
    ]
    gate_then_server_down = [
        content(
            '{"gate": {"speed_desirability": 0, "lane_alignment": 1, "off_road": 0, '
            '"cone_distance": 1}}'
        ),
        http_status(500),
        http_status(500),
    ]
    # Interventions 1-3 in order; the 4th gets the scripted answer.
    server.push(*bad_twice, *retried_and_repaired, *gate_then_server_down)
    outcome = run(server, tmp_path / "out", None)
    # A result whose rule was not applied as asked: written, marked, and a non-zero exit.
    assert outcome.exit_code == 1
    assert outcome.stderr.strip() == (
        "error: 2 of 4 updates fell back to the physical-only step (status degraded), so this "
        "is not a quicklap result; rerun once the language backend answers, or pass "
        "--allow-fallback to accept it"
    )
    data = json.loads(outcome.stdout)
    assert data["status"] == "degraded"
    assert json.loads((tmp_path / "out" / "result.json").read_text())["status"] == "degraded"
    assert [f["update"] for f in data["fallbacks"]] == [1, 3]
    assert "'gate' for lane_alignment is 2, outside [0.0, 1.0]" in data["fallbacks"][0]["reason"]
    # The fallback keeps what the model actually said, for the post-mortem.
    failed_att = data["fallbacks"][0]["trace"]["attention"]
    assert failed_att["replies"] == ["no idea", '{"gate": [1, 2, 3, 4]}']
    assert "HTTP 500" in data["fallbacks"][1]["reason"]
    assert "after 2 attempts" in data["fallbacks"][1]["reason"]
    # LM_att had answered before LM_pref's server failed: its gate is kept beside the failure.
    kept = data["fallbacks"][1]["trace"]
    assert kept["attention"]["gate"] == {
        "speed_desirability": 0.0,
        "lane_alignment": 1.0,
        "off_road": 0.0,
        "cone_distance": 1.0,
    }
    assert kept["attention"]["attempts"] == 1 and len(kept["attention"]["replies"]) == 1
    assert kept["preference"]["replies"] == []  # the server never answered it
    assert server.count() == 2 + 3 + 3 + 2
    deltas, dphis = steps(data)
    alpha = assemble.scenario("driving/c").learning.alpha
    params = assemble.scenario("driving/c").learning.as_dict()
    for update in (0, 2):  # physical-only at quicklap's own rate: α (no learning.lr.quicklap)
        assert deltas[update] == pytest.approx(alpha * dphis[update], abs=1e-12)
    assert data["fallbacks"][0]["step"] == f"{alpha:g}·ΔΦ"
    for update in (1, 3):
        expected = paper_map_delta(dphis[update], GATE, CONFIDENCE, MU, params)
        assert deltas[update] == pytest.approx(expected, abs=1e-9)
    second = data["interpretations"][1]["trace"]["attention"]
    assert second["attempts"] == 2 and "code fence" in second["repairs"]


def test_the_key_never_reaches_any_file_the_run_wrote(server, tmp_path, monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", DUMMY_KEY)
    server.push(http_status(401, message="Incorrect API key provided: {key}"))
    outcome = run(
        server, tmp_path / "out", tmp_path / "cache", "--allow-fallback", backend="openai"
    )
    data = result_of(outcome)
    assert data["status"] == "degraded"
    assert server.requests[-1].headers["authorization"] == f"Bearer {DUMMY_KEY}"
    assert "rejected the API key" in data["fallbacks"][0]["reason"]
    written = [p for d in ("out", "cache") for p in (tmp_path / d).rglob("*") if p.is_file()]
    assert {p.name for p in written} >= {"result.json", "trace.csv"}
    assert len([p for p in written if p.suffix == ".json"]) > 2  # result + cache entries
    for path in written:
        text = path.read_text(encoding="utf-8")
        assert DUMMY_KEY not in text and DUMMY_KEY[-10:] not in text, path
    assert DUMMY_KEY not in outcome.output


def test_compare_runs_network_episodes_concurrently_and_replays_from_the_cache(server, tmp_path):
    words = tmp_path / "words.txt"
    words.write_text("Steer clear of the cone.\nAvoid the cone.\nMind the cones.\n")
    args = (
        f"compare driving/c --methods quicklap,phri --utterances {words} --seed-list 674346514 "
        f"-b local --model llama3 --api-base {server.url} --cache {tmp_path / 'cache'} "
        f"--max-concurrency 3"
    ).split()
    first = runner.invoke(app, [*args, "--out", str(tmp_path / "a"), "--json"])
    assert first.exit_code == 0, first.output
    assert server.count() == 3 * REQUESTS
    again = runner.invoke(app, [*args, "--out", str(tmp_path / "b"), "--json"])
    assert again.exit_code == 0, again.output
    assert server.count() == 3 * REQUESTS
    a, b = ((tmp_path / d / "results.csv").read_text() for d in ("a", "b"))
    assert _numbers(a) == _numbers(b)


def _numbers(csv_text):
    """The results table without what a replay from the cache changes: the wall clock and the
    model calls made (none, when every reply comes from the cache)."""
    import csv
    import io

    rows = list(csv.DictReader(io.StringIO(csv_text)))
    return [{k: v for k, v in row.items() if k not in ("wall_s", "model_calls")} for row in rows]
