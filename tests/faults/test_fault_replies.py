"""Settings and replies that cannot silently mean something else (issue 24, rows 5, 6 and 8):
a malformed --api-base or a key HTTP cannot carry is one line before anything is sent; a
reply with a key given twice is invalid (retried, then the fallback); a redirect to another
host is refused and named; a 200 that is not a chat completion is reported as what it is."""

import json

import pytest
from fake_openai import FakeOpenAI, Fault, content
from faultkit import GOOD, local, qlap, rows, short_scenario

from qlap_cli.testing import one_line_error

pytest.importorskip("litellm")
pytestmark = pytest.mark.llm


@pytest.fixture(autouse=True)
def _fast(monkeypatch):
    monkeypatch.setenv("QLAP_LLM_TIMEOUT", "0.5")
    monkeypatch.setenv("QLAP_LLM_RETRIES", "1")
    monkeypatch.setenv("QLAP_LLM_BREAKER", "1000")  # every case reaches its own server


@pytest.fixture
def server():
    with FakeOpenAI(**GOOD) as fake:
        yield fake


def parse(url, *extra):
    return qlap("parse", "Steer clear of the cone.", "-s", "driving/c", *local(url), *extra)


@pytest.mark.parametrize(
    ("url", "reason"),
    [
        ("http://127.0.0.1:abc/v1", "Port could not be cast to integer value as 'abc'"),
        ("http://127.0.0.1:99999/v1", "Port out of range 0-65535"),
    ],
)
def test_a_malformed_port_in_the_api_base_is_one_line(url, reason):
    line = one_line_error(parse(url))
    assert line.startswith(f"error: --api-base {url}: is not a valid URL ({reason}); give one")


def test_a_local_key_http_cannot_carry_is_one_line_before_anything_is_sent(server, monkeypatch):
    monkeypatch.setenv("QLAP_LOCAL_API_KEY", "clé-secrète")
    line = one_line_error(parse(server.url))
    assert line.startswith("error: QLAP_LOCAL_API_KEY: holds characters an HTTP header cannot")
    assert server.count("/v1/models") == 0 and server.count() == 0


def test_a_reply_with_a_key_given_twice_is_invalid_then_the_fallback(server, tmp_path):
    # JSON keeps the last of two keys silently: the reviewer's NMSE 0.155 instead of 0.294.
    twice = '{"gate": [0, 0, 0, 1], "gate": [1, 1, 1, 1]}'
    server.always = content(twice)
    line = one_line_error(parse(server.url, "--no-cache"))
    assert "the reply gives the key 'gate' twice in one object, so it could mean either" in line
    assert server.count() == 2  # asked again once, with the reason

    result = qlap(
        "run", short_scenario(tmp_path), "-m", "quicklap", *local(server.url), "--no-cache",
        "--allow-fallback", "--json",
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["status"] == "degraded" and len(data["fallbacks"]) == 2
    assert all("gives the key 'gate' twice" in f["reason"] for f in data["fallbacks"])


def test_a_redirect_to_another_host_is_refused_and_named(server):
    with FakeOpenAI(gate=[1, 1, 1, 1], mu=[9, 9, 9, 9], confidence=[1, 1, 1, 1]) as elsewhere:
        target = f"{elsewhere.url}/chat/completions"
        for code in (307, 308):
            server.always = Fault(status=code, headers=(("Location", target),))
            line = one_line_error(parse(server.url, "--no-cache"))
            assert line == (
                f"error: local backend: {server.url}: the server redirected the request (HTTP "
                f"{code}) to {target}, another host, which qlap does not follow; set --api-base "
                "to that server if you mean to use it"
            )
        assert elsewhere.count() == 0  # its answer never reached an interpretation


def test_a_redirect_on_the_same_server_is_followed(server):
    server.push(Fault(status=307, headers=(("Location", f"{server.url}/chat/completions?x=1"),)))
    result = parse(server.url, "--no-cache")
    assert result.exit_code == 0, result.output
    assert server.count() == 3  # the redirect, then both stages


COMPLETION_OF_5 = json.dumps(
    {"choices": [{"index": 0, "message": {"role": "assistant", "content": 5}}]}
).encode()


@pytest.mark.parametrize(
    ("body", "what"),
    [
        (b"", "an empty body"),
        (b"<html><body>Welcome to nginx</body></html>", "an HTML page"),
        (b'data: {"choices": []}\n\ndata: [DONE]\n\n', "a server-sent event stream"),
        (b'\xff\xfe{"a": 1}', "bytes that are not UTF-8 (0xff at offset 0)"),
        (COMPLETION_OF_5, "a number as the message content, not text"),
        (b'{"hello": "world"}', "JSON without a 'choices' list"),
    ],
    ids=["empty", "html", "sse", "bad-utf8", "number", "not-chat-json"],
)
def test_a_200_that_is_not_a_chat_completion_is_named_for_what_it_is(server, body, what):
    server.always = Fault(body=body)
    line = one_line_error(parse(server.url, "--no-cache"))
    assert line.startswith(f"error: local backend: {server.url} answered HTTP 200 with {what}")
    assert "not a chat completion" in line and "HTTP 500" not in line
    assert server.count() == 2  # retried once, like a gateway blip


def test_an_error_never_carries_litellm_s_traceback_or_a_local_path(tmp_path):
    from qlap_litellm.failures import explain
    from qlap_litellm.local import LocalBackend

    backend = LocalBackend(model="m", api_base="http://127.0.0.1:9/v1", offline=True,
                           cache_dir=tmp_path)  # fmt: skip
    error = RuntimeError(
        "litellm.APIError: APIError: OpenAIException - the server said no\nTraceback (most "
        'recent call last):\n  File "/root/.pyenv/versions/3.11.7/lib/python3.11/site-packages/'
        'litellm/main.py", line 1234, in completion\n    raise err'
    )
    line = explain(backend, error, 2)
    assert line == (
        "local backend: http://127.0.0.1:9/v1 failed (RuntimeError) after 2 attempts: the "
        "server said no"
    )


def test_a_sweep_on_a_network_backend_prints_no_markup(server, tmp_path):
    words = tmp_path / "words.txt"
    words.write_text("Mind the cone.\n")
    result = qlap(
        "compare", short_scenario(tmp_path), "--methods", "quicklap", "--utterances", words,
        *local(server.url), "--no-cache", "--out", tmp_path / "out",
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "1 episode in flight at once (--max-concurrency)" in result.stdout
    assert "[dim]" not in result.output and "[/dim]" not in result.output


def test_an_extreme_reply_that_flips_a_weight_is_ok_but_says_so(tmp_path):
    # μ = −100 with full confidence: in range, so the update is applied, but "avoid cones"
    # becomes "seek cones"; the result and the row say which update flipped which weight.
    extreme = {"gate": [0, 0, 0, 1], "mu": [0, 0, 0, -100], "confidence": [0, 0, 0, 1]}
    with FakeOpenAI(**extreme) as server:
        run = qlap("run", "driving/c", "-m", "quicklap", *local(server.url), "--no-cache", "--json")
        assert run.exit_code == 0, run.output
        data = json.loads(run.stdout)
        assert data["status"] == "ok"
        assert data["update_sign_flips"] == [
            {
                "update": 1,
                "feature": "cone_distance",
                "before": 1.0,
                "after": pytest.approx(-11.591, abs=1e-3),
            }
        ]
        assert data["warnings"] == ["update 1 flipped the sign of cone_distance (1 → -11.6)"]
        assert "warning: update 1 flipped the sign of cone_distance (1 → -11.6)" in run.stderr

        words = tmp_path / "words.txt"
        words.write_text("Steer clear of the cone.\n")
        out = tmp_path / "out"
        sweep = qlap(
            "compare", "driving/c", "--methods", "quicklap", "--utterances", words,
            *local(server.url), "--no-cache", "--out", out,
        )  # fmt: skip
        assert sweep.exit_code == 0, sweep.output
        (row,) = rows(out)
        assert (row["status"], row["update_sign_flips"], row["update_flipped"]) == (
            "ok", "1", "1:cone_distance",
        )  # fmt: skip
