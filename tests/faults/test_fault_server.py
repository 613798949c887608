"""A language server that is down, refuses, rate-limits, stalls, drips, resets, floods or lies:
each ends, within its deadline, in a one-line error (``parse``) or a recorded fallback and a
``degraded`` result (``run``), and nothing bad is ever cached."""

import json
import time

import pytest
from fake_openai import FakeOpenAI, Fault, content, gzip_bomb
from fake_openai import status as http_status
from faultkit import GOOD, dead_url, local, qlap, short_scenario

from qlap_cli.testing import one_line_error

pytest.importorskip("litellm")
pytestmark = pytest.mark.llm

KEY = "sk-fault-0123456789abcdefECHOED"


@pytest.fixture(autouse=True)
def _fast(monkeypatch):
    # Half a second per request, one retry: every case below ends in a second or two.
    monkeypatch.setenv("QLAP_LLM_TIMEOUT", "0.5")
    monkeypatch.setenv("QLAP_LLM_RETRIES", "1")


@pytest.fixture
def server():
    with FakeOpenAI(**GOOD) as fake:
        yield fake


def parse(url, *extra):
    return qlap("parse", "Steer clear of the cone.", "-s", "driving/c", *local(url), *extra)


def timed(func, *args):
    started = time.monotonic()
    result = func(*args)
    return result, time.monotonic() - started


# -- transport: every failure is bounded in time and named in one line -----------------------


def test_a_server_that_is_down(tmp_path):
    result, took = timed(parse, dead_url(), "--no-cache")
    line = one_line_error(result)
    # Found out by the start-up probe of the model list, before any interpretation is asked.
    assert "cannot reach" in line and "is the server running?" in line and "--api-base" in line
    assert took < 5


def test_a_rejected_key_is_not_retried(server):
    server.push(http_status(401))
    line = one_line_error(parse(server.url, "--no-cache"))
    assert "rejected the API key" in line and "QLAP_LOCAL_API_KEY" in line
    assert server.count() == 1


@pytest.mark.parametrize("retry_after", ["100000000", "-5", "nan", "inf", "soon"])
def test_retry_after_of_any_value_waits_within_the_budget(server, retry_after):
    server.push(http_status(429, retry_after=retry_after))
    result, took = timed(parse, server.url, "--no-cache", "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["trace"]["attention"]["attempts"] == 2
    # A wait is never longer than the timeout: the whole request is within 3 × 0.5 s.
    assert took < 3


def test_rate_limited_on_every_attempt(server):
    server.always = http_status(429, retry_after=100000000)
    result, took = timed(parse, server.url, "--no-cache")
    assert "rate limited" in one_line_error(result) and took < 3


@pytest.mark.parametrize(
    ("fault", "message"),
    [
        (Fault(drip=0.05), "no answer from"),  # one byte every 50 ms: each read is quick
        (Fault(silent=True), "no answer from"),
        (Fault(reset=True), "Connection reset"),
    ],
    ids=["slow-drip", "silent", "reset"],
)
def test_a_stalling_or_broken_connection_ends_by_the_deadline(server, fault, message):
    server.always = fault
    result, took = timed(parse, server.url, "--no-cache")
    line = one_line_error(result)
    assert message in line and "after 2 attempts" in line
    assert took < 4  # two attempts of 0.5 s each, not minutes
    assert server.count() == 2


@pytest.mark.parametrize(
    "fault",
    [
        Fault(content="x" * 20_000_000),
        Fault(body=gzip_bomb(64 << 20), headers=(("Content-Encoding", "gzip"),)),
        Fault(gzip=True, content="y" * 5_000_000),
    ],
    ids=["20MB", "gzip-bomb", "gzipped-5MB"],
)
def test_an_oversized_reply_is_not_read_and_not_retried(server, fault):
    server.always = fault
    line = one_line_error(parse(server.url, "--no-cache"))
    assert "sent a reply over 1048576 bytes; not read" in line
    assert server.count() == 1


def test_a_gzip_reply_of_normal_size_is_read(server):
    server.always = Fault(gzip=True)
    result = parse(server.url, "--no-cache", "--json")
    assert result.exit_code == 0, result.output
    assert server.requests[0].headers["accept-encoding"] == "gzip, deflate"


def test_an_unknown_content_encoding_is_refused(server):
    server.always = Fault(headers=(("Content-Encoding", "br"),))
    assert "cannot decode" in one_line_error(parse(server.url, "--no-cache"))


# -- replies: hostile text is a validation failure, retried once, never cached --------------


@pytest.mark.parametrize(
    ("reply", "message"),
    [
        ('{"gate": ' + "[" * 10_000 + "]" * 10_000 + "}", "nests deeper than 20 levels"),
        ('{"gate": [' * 5_000 + "]}" * 5_000, "nests deeper than 20 levels"),
        ('{"gate": [1' + "0" * 5000 + ", 0, 0, 0]}", "holds a number too long to read"),
        ('{"gate": [NaN, 0, 0, 1]}', "is nan, not a finite number"),
        ("{" * 400_000, "more than 100000"),
        ('{"gate": [0, 0, 0, 1], "note": "\ud800"}', "not valid Unicode"),
    ],
    ids=["deep-list", "deep-object", "huge-integer", "nan", "400k-braces", "surrogate"],
)
def test_a_hostile_reply_is_retried_once_then_a_one_line_error(server, tmp_path, reply, message):
    server.always = content(reply)
    cache = tmp_path / "cache"
    result, took = timed(parse, server.url, "--cache", str(cache))
    line = one_line_error(result)
    assert message in line and "(after 2 replies)" in line
    assert server.count() == 2 and took < 5
    assert not list(cache.rglob("*.json"))  # nothing unvalidated is cached
    # The server recovers: the rerun asks again (no poisoned entry) and succeeds.
    server.always = None
    again = parse(server.url, "--cache", str(cache), "--json")
    assert again.exit_code == 0, again.output
    assert len(list(cache.rglob("*.json"))) == server.count() - 2  # each good reply, once


def test_a_reply_that_needed_a_retry_replays_offline_with_the_same_numbers(server, tmp_path):
    cache = str(tmp_path / "cache")
    server.push(content('{"gate": [NaN, 0, 0, 1]}'))
    first = parse(server.url, "--cache", cache, "--json")
    assert first.exit_code == 0, first.output
    server.__exit__(None, None, None)
    replay = parse(server.url, "--cache", cache, "--offline", "--json")
    assert replay.exit_code == 0, replay.output
    assert json.loads(replay.stdout)["delta"] == json.loads(first.stdout)["delta"]
    server.restart()


def test_markup_and_escape_sequences_from_the_model_print_inertly(server, tmp_path):
    nasty = "[bold red]pwned[/] \x1b]0;title\x07\x1b[2J [/]"
    server.always = content(json.dumps({"gate": [nasty, 0, 0, 1]}))
    scenario = short_scenario(tmp_path)
    result = qlap("run", scenario, *local(server.url), "--no-cache", "--allow-fallback")
    assert result.exit_code == 0, result.output
    assert "\x1b" not in result.output and "\x07" not in result.output
    assert "[bold red]pwned[/]" in result.output  # the markup shown as text, not applied
    assert "\\x1b]0;title\\x07\\x1b[2J" in result.output  # the escapes shown as escapes


def test_a_server_echoing_the_key_never_gets_it_written_or_printed(server, tmp_path, monkeypatch):
    monkeypatch.setenv("QLAP_LOCAL_API_KEY", KEY)
    echo = json.dumps({"gate": [0, 0, 0, 1], "note": "your key is {key}"})
    echo_pref = json.dumps({"mu": [0, 0, 0, 3], "confidence": [0.2] * 4, "key": "{key}"})
    server.push(*map(content, (echo, echo_pref, "I was sent {key}", "still {key}")))
    out, cache = tmp_path / "out", tmp_path / "cache"
    scenario = short_scenario(tmp_path)
    args = ["run", scenario, *local(server.url), "--cache", cache, "--out", out, "--json"]
    result = qlap(*args, "--allow-fallback")
    assert result.exit_code == 0, result.output
    assert server.requests[0].headers["authorization"] == f"Bearer {KEY}"
    data = json.loads(result.stdout)
    assert data["interpretations"][0]["trace"]["attention"]["replies"][0].endswith('is ***"}')
    assert data["status"] == "degraded"  # the second correction's replies were not valid
    written = [p for p in [*out.rglob("*"), *cache.rglob("*")] if p.is_file()]
    assert len(written) >= 4
    for text in [result.output, *(p.read_text() for p in written)]:
        assert KEY not in text
    words = tmp_path / "words.txt"
    words.write_text("Mind the cone.\n")
    # Valid for both stages, with the key in it: scrubbed in the sweep too.
    server.always = content(json.dumps({**GOOD, "note": "{key}"}))
    sweep = tmp_path / "sweep"
    compare = qlap(
        *("compare", scenario, "--methods", "quicklap", "--utterances", words),
        *(*local(server.url), "--cache", cache, "--out", sweep),
    )
    assert compare.exit_code == 0, compare.output
    for path in sweep.rglob("*"):
        if path.suffix in (".csv", ".json"):
            assert KEY not in path.read_text()
    for path in cache.rglob("*.json"):
        assert KEY not in path.read_text()
    assert KEY not in compare.output
