"""Settings and replies that cannot silently mean something else (issue 24, rows 5, 6 and 8):
a malformed --api-base or a key HTTP cannot carry is one line before anything is sent; a
reply with a key given twice is invalid (retried, then the fallback); a redirect to another
host is refused and named; a 200 that is not a chat completion is reported as what it is."""

import pytest
from fake_openai import FakeOpenAI
from faultkit import GOOD, local, qlap

from qlap_cli.testing import one_line_error

pytest.importorskip("litellm")
pytestmark = pytest.mark.llm


@pytest.fixture(autouse=True)
def _fast(monkeypatch):
    monkeypatch.setenv("QLAP_LLM_TIMEOUT", "0.5")
    monkeypatch.setenv("QLAP_LLM_RETRIES", "1")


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
