"""`qlap parse` through litellm against a loopback OpenAI-compatible server: correct answers,
every kind of fault, keys, the reply cache and speech. No key and no internet needed."""

import json
import wave
from pathlib import Path

import pytest
import yaml
from fake_openai import (
    CHAT,
    MODELS,
    TRANSCRIPTIONS,
    FakeOpenAI,
    Fault,
    content,
    paper_map_delta,
    slow,
)
from fake_openai import status as http_status
from typer.testing import CliRunner

from qlap_cli import assemble
from qlap_cli.cli import app
from qlap_cli.testing import one_line_error

pytest.importorskip("litellm")
pytestmark = pytest.mark.llm

runner = CliRunner()
FEATURES = ["speed_desirability", "lane_alignment", "off_road", "cone_distance"]
GATE = [0.0, 0.0, 0.0, 1.0]
MU = [0.0, 0.0, 0.0, 3.0]
CONFIDENCE = [0.2, 0.2, 0.2, 0.9]
DPHI = {"cone_distance": 2.0, "lane_alignment": -0.5}
DUMMY_KEY = "sk-test-0123456789abcdefDUMMY"
# LM_att and LM_pref, with ΔΦ (no-context's second reading, without ΔΦ, only when named).
PARSE_REQUESTS = 2
C_SEED = 674346514  # scenario C's, sent as the sampling seed


@pytest.fixture
def server():
    with FakeOpenAI(gate=GATE, mu=MU, confidence=CONFIDENCE) as fake:
        yield fake


def parse(server, *extra, backend="local", text="Steer clear of the cone."):
    args = ["parse"] + ([text] if text is not None else [])
    args += ["--scenario", "driving/c", "--backend", backend, "--api-base", server.url, "--json"]
    for name, value in DPHI.items():
        args += ["--dphi", f"{name}={value}"]
    if backend == "local":
        args += ["--model", "llama3"]
    return runner.invoke(app, [*args, *extra])


def chats(server):
    return [r.body for r in server.requests if r.path == CHAT]


def parsed(result):
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def test_local_backend_answer_moves_the_weights_as_the_maths_says(server):
    out = parsed(parse(server, "--no-cache"))
    assert [out["gate"][n] for n in FEATURES] == GATE
    assert [out["mu"][n] for n in FEATURES] == MU
    assert [out["confidence"][n] for n in FEATURES] == CONFIDENCE
    dphi = [DPHI.get(n, 0.0) for n in FEATURES]
    expected = paper_map_delta(dphi, GATE, CONFIDENCE, MU, out["params"])
    assert [out["delta"]["quicklap"][n] for n in FEATURES] == pytest.approx(expected, rel=1e-9)
    assert out["delta"]["quicklap"]["cone_distance"] == pytest.approx(2.98257, abs=1e-5)
    # What went over the wire: the litellm "openai/llama3" model as the server's own name,
    # the paper's temperatures, the scenario's seed, a token limit, and a reply constrained
    # to an object keyed by feature name (OpenAI's json_schema, which this server accepts).
    bodies = chats(server)
    assert [b["model"] for b in bodies] == ["llama3"] * 2
    assert [b["temperature"] for b in bodies] == [0.1, 0.3]
    assert [(b["seed"], b["max_tokens"]) for b in bodies] == [(C_SEED, 512)] * 2
    gate_format, pref_format = (b["response_format"] for b in bodies)
    assert gate_format["type"] == "json_schema" and gate_format["json_schema"]["strict"] is True
    schema = gate_format["json_schema"]["schema"]
    assert schema["required"] == ["gate"] and schema["additionalProperties"] is False
    assert schema["properties"]["gate"]["required"] == FEATURES
    # The prompt asks for gates of 0.0 or 1.0; a grammar-bound server can produce nothing else.
    gate_number = schema["properties"]["gate"]["properties"]["cone_distance"]
    assert gate_number == {"type": "number", "enum": [0.0, 1.0]}
    assert pref_format["json_schema"]["schema"]["required"] == ["mu", "confidence"]
    # The first request was the start-up probe of the model list.
    assert server.requests[0].path == MODELS and server.count(MODELS) == 1
    assert "no-context" not in out["delta"] and out["withheld"] == []
    for stage in ("attention", "preference"):
        trace = out["trace"][stage]
        assert trace["model"] == "openai/llama3"
        assert trace["cached"] is False and trace["attempts"] == 1
        assert len(trace["replies"]) == 1 and trace["latency_s"][0] > 0
    assert out["backend"] == {
        "backend": "local",
        "model": "openai/llama3",
        "api_base": server.url,
        "cache": None,
        "offline": False,
        "max_tokens": 512,
        "reply_format": "json_schema",
        "server": None,
    }
    assert "no_context" not in out and "no-context" not in out["delta"]


def test_naming_no_context_adds_its_reading_without_the_correction(server):
    out = parsed(parse(server, "--no-cache", "--methods", "quicklap,no-context"))
    assert list(out["delta"]) == ["quicklap", "no-context"]
    bodies = chats(server)
    assert [b["temperature"] for b in bodies] == [0.1, 0.3] * 2
    # The second reading is shown no feature change (the paper's No-Context baseline).
    shown = [json.dumps(b["messages"]) for b in bodies]
    assert "cone_distance" in shown[0] and shown[0] != shown[2]
    assert out["withheld"][0]["gate"] == dict(zip(FEATURES, GATE, strict=True))


def test_no_context_readings_withhold_dphi_and_the_weights_as_named(server):
    methods = "quicklap,no-context,no-context-reference"
    out = parsed(parse(server, "--no-cache", "--methods", methods))
    # Three readings, LM_att then LM_pref each: with ΔΦ and the weights; without either
    # (no-context, the paper's); without ΔΦ but with the weights (the authors' code).
    bodies = chats(server)
    assert [b["temperature"] for b in bodies] == [0.1, 0.3] * 3
    prompts = [b["messages"][-1]["content"] for b in bodies[1::2]]
    assert "+2.000" in prompts[0] and "- cone_distance: 1.000" in prompts[0]
    assert "+2.000" not in prompts[1] and "- cone_distance: not available" in prompts[1]
    assert "+2.000" not in prompts[2] and "- cone_distance: 1.000" in prompts[2]
    assert [w["methods"] for w in out["withheld"]] == [["no-context"], ["no-context-reference"]]


def test_local_backend_reads_model_and_server_from_the_environment(server, monkeypatch):
    server.models = ["qwen2.5"]
    monkeypatch.setenv("QLAP_LOCAL_MODEL", "qwen2.5")
    monkeypatch.setenv("QLAP_LOCAL_API_BASE", server.url)
    args = ["parse", "Avoid the cone.", *"-s driving/c -b local --json --no-cache".split()]
    result = runner.invoke(app, args)
    assert parsed(result)["backend"]["model"] == "openai/qwen2.5"
    assert server.count() == PARSE_REQUESTS


def test_local_backend_settings_come_from_the_scenario_llm_block(server, tmp_path):
    raw = yaml.safe_load(Path(assemble.resolve_scenario_path("driving/c")).read_text())
    raw["llm"] = {"backend": "local", "model": "mistral", "api_base": server.url}
    server.models = ["mistral"]
    path = tmp_path / "c-local.yaml"
    path.write_text(yaml.safe_dump(raw))
    out = parsed(runner.invoke(app, ["parse", "Avoid the cone.", "-s", str(path), "--json"]))
    assert out["backend"]["backend"] == "local"
    assert {b["model"] for b in chats(server)} == {"mistral"}


def test_local_backend_without_a_model_names_every_way_to_give_one(server):
    line = one_line_error(runner.invoke(app, ["parse", "Hi.", "-s", "driving/c", "-b", "local"]))
    assert "--model" in line and "llm.model" in line and "QLAP_LOCAL_MODEL" in line


def test_a_bad_api_base_is_a_one_line_error(server):
    line = one_line_error(parse(server, "--api-base", "localhost:1234"))
    assert "--api-base localhost:1234" in line and "http" in line


def test_openai_backend_uses_the_key_from_the_environment(server, monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", DUMMY_KEY)
    out = parsed(parse(server, "--no-cache", backend="openai"))
    assert out["gate"]["cone_distance"] == 1.0
    assert [b["model"] for b in chats(server)] == ["gpt-4o"] * PARSE_REQUESTS
    assert server.count(MODELS) == 0  # no probe: OpenAI's own API has no such endpoint
    assert all(r.headers["authorization"] == f"Bearer {DUMMY_KEY}" for r in server.requests)
    assert out["trace"]["attention"]["model"] == "gpt-4o"


def test_openai_backend_uses_a_stored_key(server):
    stored = runner.invoke(app, ["keys", "set", "openai", "--value", DUMMY_KEY])
    assert stored.exit_code == 0 and DUMMY_KEY not in stored.output
    result = parse(server, "--no-cache", backend="openai")
    assert DUMMY_KEY not in result.output
    parsed(result)
    assert server.requests[0].headers["authorization"] == f"Bearer {DUMMY_KEY}"


def test_a_stored_key_wins_over_the_environment(server, monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", "sk-from-the-environment-000")
    runner.invoke(app, ["keys", "set", "openai", "--value", DUMMY_KEY])
    parsed(parse(server, "--no-cache", backend="openai"))
    assert server.requests[0].headers["authorization"] == f"Bearer {DUMMY_KEY}"


def test_missing_key_fails_before_any_request_naming_both_fixes(server):
    line = one_line_error(parse(server, backend="openai"))
    assert "OPENAI_API_KEY" in line and "qlap keys set openai" in line
    assert server.count() == 0


def test_unknown_model_provider_names_the_flag(server, monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", DUMMY_KEY)
    line = one_line_error(parse(server, "--model", "no-such-model", backend="openai"))
    assert "--model no-such-model" in line and "openai/no-such-model" in line


def test_a_rejected_key_never_appears_in_the_error(server, monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", DUMMY_KEY)
    # Like OpenAI's real 401, the server quotes the key it was sent.
    server.push(http_status(401, message="Incorrect API key provided: {key}"))
    result = parse(server, backend="openai")
    line = one_line_error(result)
    assert DUMMY_KEY not in result.output and DUMMY_KEY[-8:] not in result.output
    assert "rejected the API key" in line and "qlap keys set openai" in line
    assert server.count() == 1  # a bad key is not retried


# -- faults: each ends in a retry, a repair or a one-line error, never a traceback ------------


def test_malformed_json_is_retried_with_the_error_shown_to_the_model(server):
    server.push(content("I think the cone matters most."))
    out = parsed(parse(server, "--no-cache"))
    assert out["gate"]["cone_distance"] == 1.0
    assert server.count() == PARSE_REQUESTS + 1  # one attention reply was asked for twice
    retry = chats(server)[1]["messages"]
    assert retry[-2] == {"role": "assistant", "content": "I think the cone matters most."}
    assert "could not be used" in retry[-1]["content"] and "no JSON object" in retry[-1]["content"]
    assert len(out["trace"]["attention"]["replies"]) == 2
    assert out["trace"]["attention"]["attempts"] == 2


def test_the_retry_names_what_was_wrong_and_every_feature_in_order(server):
    server.push(content('{"gate": [0, 0, 0, 1, 1]}'))
    parsed(parse(server, "--no-cache"))
    retry = chats(server)[1]["messages"][-1]["content"]
    assert "'gate' has 5 values but there are 4 features" in retry
    assert f"in this order ({', '.join(FEATURES)})" in retry
    assert '{"gate": {"speed_desirability": g1, "lane_alignment": g2, "off_road": g3, ' in retry


def test_repairable_replies_are_repaired_without_a_retry(server):
    server.push(content("```json\n{'gate': [0, 0, 0, +1]}\n```"))
    out = parsed(parse(server, "--no-cache"))
    assert out["gate"]["cone_distance"] == 1.0
    assert server.count() == PARSE_REQUESTS
    assert set(out["trace"]["attention"]["repairs"]) == {"code fence", "leading +", "single quotes"}


def test_an_object_keyed_by_feature_name_is_accepted(server):
    server.push(
        content(json.dumps({"gate": {"cone_distance": 1, **dict.fromkeys(FEATURES[:3], 0)}}))
    )
    out = parsed(parse(server, "--no-cache"))
    assert [out["gate"][n] for n in FEATURES] == GATE


def test_wrong_length_twice_is_a_one_line_error_in_parse(server):
    server.push(content('{"gate": [1, 0, 0]}'), content('{"gate": [1, 0]}'))
    line = one_line_error(parse(server, "--no-cache"))
    assert "'gate' has 2 values but there are 4 features" in line and "after 2 replies" in line
    assert line.endswith('the model last said: {"gate": [1, 0]}')
    assert server.count() == 2


def test_rate_limit_then_success_is_retried(server):
    server.push(http_status(429, retry_after=0))
    out = parsed(parse(server, "--no-cache"))
    assert out["trace"]["attention"]["attempts"] == 2
    assert out["trace"]["preference"]["attempts"] == 1
    assert server.count() == PARSE_REQUESTS + 1


def test_server_errors_on_every_attempt_are_one_line_error(server, monkeypatch):
    monkeypatch.setenv("QLAP_LLM_RETRIES", "2")
    server.push(*[http_status(503, retry_after=0)] * 3)
    line = one_line_error(parse(server, "--no-cache"))
    assert "HTTP 503" in line and "after 3 attempts" in line
    assert server.count() == 3


def test_a_garbled_http_body_is_retried(server):
    server.push(Fault(body=b"<html>502 bad gateway</html>"))
    out = parsed(parse(server, "--no-cache"))
    assert out["trace"]["attention"]["attempts"] == 2


def test_a_slow_server_times_out_and_the_retry_succeeds(server, monkeypatch):
    monkeypatch.setenv("QLAP_LLM_TIMEOUT", "0.3")
    server.push(slow(1.5))
    out = parsed(parse(server, "--no-cache"))
    assert out["trace"]["attention"]["attempts"] == 2


def test_a_server_that_never_answers_in_time_is_one_line_error(server, monkeypatch):
    monkeypatch.setenv("QLAP_LLM_TIMEOUT", "0.3")
    monkeypatch.setenv("QLAP_LLM_RETRIES", "0")
    server.push(slow(1.5))
    line = one_line_error(parse(server, "--no-cache"))
    assert "within 0.3 s" in line and "QLAP_LLM_TIMEOUT" in line


def test_no_server_at_all_is_one_line_error(server, monkeypatch):
    monkeypatch.setenv("QLAP_LLM_RETRIES", "0")
    url = server.url
    server.__exit__(None, None, None)
    args = f"parse Hi. -s driving/c -b local --model m --api-base {url} --no-cache".split()
    result = runner.invoke(app, args)
    line = one_line_error(result)
    assert "cannot reach" in line and "--api-base" in line
    server.__enter__()  # the fixture closes it again


def test_bad_timeout_setting_names_the_variable(server, monkeypatch):
    monkeypatch.setenv("QLAP_LLM_TIMEOUT", "soon")
    line = one_line_error(parse(server))
    assert "QLAP_LLM_TIMEOUT='soon'" in line


# -- the cache -----------------------------------------------------------------------------


def test_a_cached_rerun_makes_no_request_and_gives_identical_numbers(server, tmp_path):
    cache = tmp_path / "cache"
    first = parsed(parse(server, "--cache", str(cache)))
    assert server.count() == PARSE_REQUESTS
    again = parsed(parse(server, "--cache", str(cache)))
    assert server.count() == PARSE_REQUESTS  # nothing new reached the server
    for key in ("gate", "confidence", "mu", "delta"):
        assert again[key] == first[key]
    for stage in ("attention", "preference"):
        assert again["trace"][stage]["cached"] is True
        assert again["trace"][stage]["attempts"] == 0
        assert again["trace"][stage]["replies"] == first["trace"][stage]["replies"]
    entries = sorted(cache.rglob("*.json"))
    assert len(entries) == PARSE_REQUESTS and not list(cache.rglob("*.tmp"))
    entry = json.loads(entries[0].read_text())
    assert set(entry) == {"format", "request", "reply"}
    assert set(entry["request"]) == {
        "model",
        "api_base",
        "messages",
        "temperature",
        "reply_schema",
        "seed",
        "max_tokens",
    }
    assert entry["request"]["api_base"] == server.url


def test_the_default_cache_is_the_user_cache_dir(server, tmp_path):
    parsed(parse(server))
    assert len(list((tmp_path / "default-cache").rglob("*.json"))) == PARSE_REQUESTS


def test_offline_replays_a_shared_cache_and_fails_loudly_on_a_miss(server, tmp_path):
    cache = tmp_path / "shared"
    first = parsed(parse(server, "--cache", str(cache)))
    server.__exit__(None, None, None)  # the colleague has no server at all
    replay = parsed(parse(server, "--cache", str(cache), "--offline"))
    assert replay["delta"] == first["delta"]
    line = one_line_error(parse(server, "--cache", str(cache), "--offline", text="Slow down."))
    assert "--offline: no cached reply" in line and "--cache DIR" in line
    server.__enter__()


def test_offline_needs_an_existing_cache_directory(server, tmp_path):
    line = one_line_error(parse(server, "--cache", str(tmp_path / "nowhere"), "--offline"))
    assert "does not exist" in line


def test_offline_and_no_cache_together_is_an_error(server):
    assert "--no-cache" in one_line_error(parse(server, "--no-cache", "--offline"))


def test_an_unwritable_cache_directory_is_a_one_line_error(server, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    line = one_line_error(parse(server, "--cache", str(blocker / "cache")))
    assert "--cache" in line and "--no-cache" in line


def test_a_different_model_is_a_different_cache_entry(server, tmp_path):
    server.models = ["llama3", "other"]
    cache = str(tmp_path / "cache")
    parsed(parse(server, "--cache", cache))
    parsed(parse(server, "--cache", cache, "--model", "other"))
    assert server.count() == 2 * PARSE_REQUESTS


# -- speech --------------------------------------------------------------------------------


@pytest.fixture
def recording(tmp_path):
    path = tmp_path / "said.wav"
    with wave.open(str(path), "wb") as out:
        out.setnchannels(1)
        out.setsampwidth(2)
        out.setframerate(16000)
        out.writeframes(b"\x00\x00" * 1600)
    return path


def test_audio_is_transcribed_then_parsed_and_cached(server, monkeypatch, recording, tmp_path):
    monkeypatch.setenv("OPENAI_API_KEY", DUMMY_KEY)
    server.transcript = "Stay away from the cones."
    cache = str(tmp_path / "cache")
    result = parse(server, "--audio", str(recording), "--cache", cache, backend="openai", text=None)
    out = parsed(result)
    assert "transcript: Stay away from the cones." in result.stderr
    assert out["utterance"] == "Stay away from the cones."
    upload = next(r for r in server.requests if r.path == TRANSCRIPTIONS)
    assert b"whisper-1" in upload.raw and b"said.wav" in upload.raw
    assert server.count(TRANSCRIPTIONS) == 1 and server.count(CHAT) == PARSE_REQUESTS
    again = parsed(
        parse(server, "--audio", str(recording), "--cache", cache, backend="openai", text=None)
    )
    assert again["delta"] == out["delta"]
    assert server.count(TRANSCRIPTIONS) == 1 and server.count(CHAT) == PARSE_REQUESTS


def test_audio_without_json_prints_the_transcript_first(server, monkeypatch, recording):
    monkeypatch.setenv("OPENAI_API_KEY", DUMMY_KEY)
    args = f"parse --audio {recording} -s driving/c -b openai --api-base {server.url} --no-cache"
    result = runner.invoke(app, args.split())
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith("transcript: Steer clear of the cone.")


def test_audio_errors_are_one_line(server, monkeypatch, recording):
    monkeypatch.setenv("OPENAI_API_KEY", DUMMY_KEY)
    base = ["parse", "-s", "driving/c"]
    missing = one_line_error(runner.invoke(app, [*base, "--audio", "nope.wav"]))
    assert "--audio nope.wav: no such file" in missing
    mock = one_line_error(runner.invoke(app, [*base, "--audio", str(recording), "-b", "mock"]))
    assert "mock backend cannot transcribe" in mock and "--backend openai" in mock
    local = one_line_error(parse(server, "--audio", str(recording), text=None))
    assert "local backend cannot transcribe" in local
    both = one_line_error(runner.invoke(app, [*base, "Hi.", "--audio", str(recording)]))
    assert "not both" in both
    neither = one_line_error(runner.invoke(app, base))
    assert "TEXT" in neither and "--audio" in neither
    server.transcript = ""
    empty = one_line_error(
        parse(server, "--audio", str(recording), "--no-cache", backend="openai", text=None)
    )
    assert "transcript is empty" in empty
