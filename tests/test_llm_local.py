"""The `local` backend against loopback servers that behave like the real ones (llama-cpp-python,
llama-server, vLLM, Ollama, LM Studio): each server's way of taking a JSON schema, the fallback
to plain JSON mode, the start-up probe, the default concurrency, timeouts, and what a failed
`parse` shows. No model and no internet needed."""

import json

import numpy as np
import pytest
from fake_openai import CHAT, MODELS, FakeOpenAI, Fault, content, slow
from fake_openai import status as http_status
from typer.testing import CliRunner

from qlap_cli import assemble
from qlap_cli.cli import app
from qlap_cli.interpreter import Interpreter
from qlap_cli.testing import one_line_error

pytest.importorskip("litellm")
pytestmark = pytest.mark.llm

runner = CliRunner()
FEATURES = ["speed_desirability", "lane_alignment", "off_road", "cone_distance"]
ANSWER = {"gate": [0, 0, 0, 1], "mu": [0, 0, 0, 3.0], "confidence": [0.2, 0.2, 0.2, 0.9]}
SECRET = "local-secret-0123456789abcdef"


def parse(url, *extra, model="llama3", text="Steer clear of the cone.", as_json=True):
    args = ["parse", text, "-s", "driving/c", "-b", "local", "--api-base", url]
    args += ["--json"] if as_json else []
    args += ["--model", model, "--dphi", "cone_distance=2.0", "--no-cache", *extra]
    return runner.invoke(app, args)


def parsed(result):
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


# -- each server's dialect, detected once per endpoint ------------------------------------


@pytest.mark.parametrize(
    ("server", "first_parse", "dialect"),
    [
        ("openai", ["json_schema"] * 2, "json_schema"),
        # Recognised by its model list (owned_by "me"), so asked its own way at once.
        ("llama-cpp-python", ["json_object+schema"] * 2, "json_object+schema"),
        ("llama-server", ["json_schema"] * 2, "json_schema"),
        ("vllm", ["json_schema"] * 2, "json_schema"),
        ("ollama", ["json_schema"] * 2, "json_schema"),
        ("lm-studio", ["json_schema"] * 2, "json_schema"),
        # Takes no schema at all: 422, then 400, then plain JSON mode, kept for LM_pref.
        (
            "plain-json",
            ["json_schema", "json_object+schema", "json_object", "json_object"],
            "json_object",
        ),
    ],
)
def test_each_server_is_asked_for_the_schema_its_own_way(server, first_parse, dialect):
    with FakeOpenAI.like(server, **ANSWER) as fake:
        out = parsed(parse(fake.url))
        assert fake.dialects() == first_parse
        assert [out["gate"][n] for n in FEATURES] == ANSWER["gate"]
        assert [out["mu"][n] for n in FEATURES] == ANSWER["mu"]
        assert out["backend"]["reply_format"] == dialect
        again = parsed(parse(fake.url))  # the endpoint's dialect is remembered: no refusal
        assert fake.dialects()[len(first_parse) :] == [dialect] * 2
        assert again["gate"] == out["gate"]


def test_an_unrecognised_llama_cpp_python_is_found_out_by_its_500():
    # Behind a proxy that renames owned_by: OpenAI's json_schema first, refused with the
    # server's HTTP 500 naming response_format, then llama-cpp-python's json_object + schema.
    with FakeOpenAI(owned_by="proxy", rejects={"json_schema": 500}, **ANSWER) as fake:
        out = parsed(parse(fake.url))
        assert fake.dialects() == ["json_schema", "json_object+schema", "json_object+schema"]
        assert out["trace"]["attention"]["attempts"] == 1  # a refused format is not a retry
        sent = [r.body["response_format"] for r in fake.requests if r.path == CHAT]
        assert sent[1]["type"] == "json_object"
        assert sent[1]["schema"]["properties"]["gate"]["required"] == FEATURES


def test_a_server_refusing_every_reply_format_is_asked_without_one():
    refuses_all = {"json_schema": 400, "json_object+schema": 400, "json_object": 400}
    with FakeOpenAI(rejects=refuses_all, **ANSWER) as fake:
        out = parsed(parse(fake.url))
        assert fake.dialects()[-2:] == ["none", "none"]
        assert out["backend"]["reply_format"] == "none"


def test_a_500_that_does_not_name_the_format_is_retried_in_the_same_dialect():
    with FakeOpenAI(**ANSWER) as fake:
        fake.push(http_status(500, message="CUDA out of memory"))
        out = parsed(parse(fake.url))
        assert fake.dialects() == ["json_schema"] * 3
        assert out["trace"]["attention"]["attempts"] == 2


def test_a_schema_bound_server_answers_keyed_by_feature_name_and_is_read_in_order():
    with FakeOpenAI.like("llama-cpp-python", **ANSWER) as fake:
        out = parsed(parse(fake.url))
        raw = json.loads(out["trace"]["attention"]["replies"][0])
        assert raw == {"gate": dict(zip(FEATURES, ANSWER["gate"], strict=True))}
        system = next(r.body for r in fake.requests if r.path == CHAT)["messages"][0]["content"]
        assert '"gate": {"speed_desirability": g1, "lane_alignment": g2, ' in system


# -- the start-up probe -------------------------------------------------------------------


def test_a_missing_v1_is_one_line_naming_the_right_api_base():
    with FakeOpenAI(**ANSWER) as fake:
        root = fake.url.removesuffix("/v1")
        line = one_line_error(parse(root))
        assert line == (
            f"error: --api-base {root}: the OpenAI-compatible API is under /v1; "
            f"pass --api-base {root}/v1"
        )
        assert fake.count(CHAT) == 0


def test_a_wrong_model_name_is_one_line_listing_what_the_server_serves():
    # llama-cpp-python answers any model name with its one model; qlap does not let it.
    with FakeOpenAI.like("llama-cpp-python", models=["qwen"], **ANSWER) as fake:
        line = one_line_error(parse(fake.url, model="llama3"))
        assert f"{fake.url} does not serve model 'llama3' (it serves qwen)" in line
        assert line.endswith("pass --model qwen")
        assert fake.count(CHAT) == 0


@pytest.mark.parametrize(
    ("listed", "asked"),
    [("llama3.2:latest", "llama3.2"), ("/models/qwen1.5b.gguf", "qwen1.5b"), ("qwen", "qwen")],
)
def test_the_names_servers_list_match_the_names_people_type(listed, asked):
    with FakeOpenAI(models=[listed], **ANSWER) as fake:
        assert parsed(parse(fake.url, model=asked))["backend"]["model"] == f"openai/{asked}"


@pytest.mark.parametrize(
    ("fake", "expected"),
    [
        (FakeOpenAI(models=[]), "serves no model yet"),
        (FakeOpenAI(models_status=401), "rejected the API key (HTTP 401); set QLAP_LOCAL_API_KEY"),
        (FakeOpenAI(models_status=404), "has no OpenAI-compatible API (GET /models: HTTP 404)"),
        (FakeOpenAI(models_status=503), "is not ready (HTTP 503"),
        (FakeOpenAI(models_status=500), "does not answer like an OpenAI-compatible server"),
    ],
)
def test_a_bad_model_list_is_one_line_before_any_request(fake, expected):
    with fake:
        assert expected in one_line_error(parse(fake.url))
        assert fake.count(CHAT) == 0


def test_an_unreachable_server_is_one_line_before_any_request():
    with FakeOpenAI() as fake:
        url = fake.url
    line = one_line_error(parse(url))
    assert f"cannot reach {url}" in line and "is the server running? check --api-base" in line


def test_compare_stops_on_a_bad_server_before_any_episode(tmp_path):
    with FakeOpenAI(models=["qwen"], **ANSWER) as fake:
        args = f"compare driving/c --methods quicklap -b local --model llama3 --api-base {fake.url}"
        result = runner.invoke(app, [*args.split(), "--out", str(tmp_path / "out")])
        assert "does not serve model 'llama3'" in one_line_error(result)
        assert fake.count(CHAT) == 0 and not (tmp_path / "out" / "results.csv").exists()


def test_the_model_list_is_asked_once_per_process(tmp_path):
    with FakeOpenAI(**ANSWER) as fake:
        parsed(parse(fake.url))
        parsed(parse(fake.url, text="Avoid the cone."))
        assert fake.count(MODELS) == 1


def test_offline_replays_without_probing(tmp_path):
    with FakeOpenAI(**ANSWER) as fake:
        cache = str(tmp_path / "cache")
        first = parsed(runner.invoke(app, _cached_parse(fake.url, cache)))
        url = fake.url
    replay = parsed(runner.invoke(app, [*_cached_parse(url, cache), "--offline"]))
    assert replay["gate"] == first["gate"]


def _cached_parse(url, cache):
    args = f"parse Avoid. -s driving/c -b local --model llama3 --api-base {url} --cache {cache}"
    return [*args.split(), "--json"]


# -- concurrency, timeouts, retries -------------------------------------------------------


def compare(fake, tmp_path, *extra):
    words = tmp_path / "words.txt"
    words.write_text("Steer clear of the cone.\nAvoid the cone.\n")
    args = (
        f"compare driving/c --methods quicklap --utterances {words} --seed-list 674346514 "
        f"-b local --model llama3 --api-base {fake.url} --no-cache --out {tmp_path / 'out'}"
    )
    return runner.invoke(app, [*args.split(), *extra])


def test_compare_runs_one_episode_at_a_time_against_a_server_with_no_slot_count(tmp_path):
    with FakeOpenAI.like("llama-cpp-python", delay=0.05, **ANSWER) as fake:
        result = compare(fake, tmp_path)
        assert result.exit_code == 0, result.output
        assert "1 episode in flight at once" in result.stdout
        assert fake.count(CHAT) == 2 * 8 and fake.max_in_flight == 1
        assert fake.count(MODELS) == 1  # the workers inherit the parent's probe


def test_compare_runs_as_many_episodes_as_llama_server_has_slots(tmp_path):
    with FakeOpenAI.like("llama-server", slots=2, delay=0.05, **ANSWER) as fake:
        result = compare(fake, tmp_path)
        assert result.exit_code == 0, result.output
        assert "2 episodes in flight at once" in result.stdout
        assert fake.max_in_flight == 2


def test_max_concurrency_overrides_the_servers_slots(tmp_path):
    with FakeOpenAI.like("llama-server", slots=4, **ANSWER) as fake:
        result = compare(fake, tmp_path, "--max-concurrency", "1")
        assert result.exit_code == 0, result.output
        assert "1 episode in flight at once" in result.stdout and fake.max_in_flight == 1


def test_local_retries_a_timeout_only_once(tmp_path):
    with FakeOpenAI(**ANSWER) as fake:
        fake.push(*[slow(1.0)] * 3)
        line = one_line_error(parse(fake.url, "--timeout", "0.3", "--retries", "3"))
        assert "no answer from" in line and "within 0.3 s after 2 attempts" in line
        assert "--timeout" in line
        assert fake.count(CHAT) == 2


def test_retries_flag_sets_how_often_a_server_error_is_retried():
    with FakeOpenAI(**ANSWER) as fake:
        fake.push(*[http_status(503)] * 3)
        assert "after 1 attempt:" in one_line_error(parse(fake.url, "--retries", "0"))
        assert fake.count(CHAT) == 1


# -- seeds, the cache key, observable failures --------------------------------------------


def test_the_seed_and_the_server_are_part_of_the_cache_key(tmp_path):
    scn = assemble.scenario("driving/c")
    dphi = np.array([0.0, 0.0, 0.0, 1.0])
    with FakeOpenAI(**ANSWER) as one, FakeOpenAI(**ANSWER) as other:

        def interpret(server, seed):
            lm = assemble.backend(
                scn, "local", model="llama3", api_base=server.url, cache_dir=str(tmp_path)
            )
            interpreter = Interpreter(lm, scn.features, scn.environment, seed=seed)
            return interpreter.interpret("Avoid the cone.", dphi, scn.initial_weights)

        interpret(one, 1)
        interpret(one, 1)
        assert one.count(CHAT) == 2  # the second reading came from the cache
        interpret(one, 2)
        assert one.count(CHAT) == 4 and [b.body["seed"] for b in one.requests[-2:]] == [2, 2]
        interpret(other, 1)
        assert other.count(CHAT) == 2  # same words and seed, another server


def test_a_run_sends_the_episodes_seed(tmp_path):
    with FakeOpenAI(**ANSWER) as fake:
        args = f"run driving/c -b local --model llama3 --api-base {fake.url} --no-cache --seed 7"
        result = runner.invoke(app, args.split())
        assert result.exit_code == 0, result.output
        assert {r.body["seed"] for r in fake.requests if r.path == CHAT} == {7}


def test_a_failed_parse_prints_the_error_and_every_scrubbed_reply_as_json(monkeypatch):
    monkeypatch.setenv("QLAP_LOCAL_API_KEY", SECRET)
    with FakeOpenAI(**ANSWER) as fake:
        fake.push(content(f"no idea, {SECRET}"), content('{"gate": [1, 0]}'))
        result = parse(fake.url)
        line = one_line_error(result)
        assert line.endswith('the model last said: {"gate": [1, 0]}')
        failure = json.loads(result.stdout)
        assert set(failure) == {"error", "trace"}
        assert "'gate' has 2 values but there are 4 features" in failure["error"]
        assert failure["trace"]["attention"]["replies"] == ["no idea, ***", '{"gate": [1, 0]}']
        assert SECRET not in result.output


def test_a_failed_preference_keeps_the_gate_in_the_failure(monkeypatch):
    with FakeOpenAI(**ANSWER) as fake:
        fake.push(
            content(json.dumps({"gate": dict(zip(FEATURES, [0, 0, 0, 1], strict=True))})),
            content('{"mu": [3]}'),
            content('{"mu": [3], "confidence": [1]}'),
        )
        failure = json.loads(parse(fake.url).stdout)
        assert failure["trace"]["attention"]["gate"]["cone_distance"] == 1.0
        assert len(failure["trace"]["preference"]["replies"]) == 2
        assert failure["error"].startswith("lm_pref: ")


def test_no_context_is_read_only_when_asked():
    with FakeOpenAI(**ANSWER) as fake:
        out = parsed(parse(fake.url, "--no-context"))
        assert fake.count(CHAT) == 4
        (reading,) = out["withheld"]
        assert reading["methods"] == ["no-context"] and reading["gate"]["cone_distance"] == 1.0
        assert "no-context" in out["delta"]


def test_a_failed_no_context_reading_hides_nothing_of_the_main_one():
    with FakeOpenAI(**ANSWER) as fake:
        # The main reading gets the scripted answers; LM_att without ΔΦ then fails twice.
        fake.push(Fault(), Fault(), content("?"), content("?"))
        out = parsed(parse(fake.url, "--no-context"))
        assert [out["gate"][n] for n in FEATURES] == ANSWER["gate"]
        assert "no-context" not in out["delta"] and "quicklap" in out["delta"]
        (reading,) = out["withheld"]
        assert "after 2 replies" in reading["error"]
        assert reading["trace"]["attention"]["replies"] == ["?", "?"]
        fake.push(Fault(), Fault(), content("?"), content("?"))
        table = parse(fake.url, "--no-context", text="Avoid the cone.", as_json=False)
        assert table.exit_code == 0, table.output
        assert "failed, so no-context has no Δθ" in table.stdout
