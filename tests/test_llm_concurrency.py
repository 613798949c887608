"""One backend object serving many threads at once: requests overlap, traces never mix."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from fake_openai import FakeOpenAI
from fake_openai import status as http_status

from qlap_cli import assemble, prompts
from qlap_cli.interpretation import InterpretationRequest
from qlap_cli.interpreter import Interpreter

pytest.importorskip("litellm")
pytestmark = pytest.mark.llm

GATE = [0.0, 0.0, 0.0, 1.0]


def test_one_backend_serves_many_threads_without_mixing_their_traces(tmp_path):
    scn = assemble.scenario("driving/c")
    utterances = [f"Stay away from cone number {i}." for i in range(8)]
    with FakeOpenAI(gate=GATE, mu=[0, 0, 0, 2.0], confidence=[0.5] * 4, delay=0.2) as server:
        lm = assemble.backend(
            scn, "local", model="llama3", api_base=server.url, cache_dir=str(tmp_path / "cache")
        )
        interpreter = Interpreter(lm, scn.features, scn.environment)
        server.push(http_status(429))  # whichever thread meets it must retry, alone

        def interpret(words):
            return interpreter.interpret(words, np.array([0, 0, 0, 1.5]), scn.initial_weights)

        with ThreadPoolExecutor(8) as pool:
            first = list(pool.map(interpret, utterances))
        assert server.max_in_flight > 1  # the requests really overlapped
        assert server.count() == 2 * len(utterances) + 1
        attempts = [r.trace["attention"]["attempts"] for r in first]
        assert sorted(attempts) == [1] * 7 + [2]
        for words, result in zip(utterances, first, strict=True):
            request = InterpretationRequest(
                words, scn.features, np.array([0, 0, 0, 1.5]), scn.initial_weights, scn.environment
            )
            expected = prompts.messages_hash(prompts.render(prompts.ATTENTION_PROMPT, request))
            assert result.trace["attention"]["prompt_hash"] == expected
            assert result.trace["attention"]["cached"] is False
            assert words in server_prompt(server, expected)
        with ThreadPoolExecutor(8) as pool:
            again = list(pool.map(interpret, utterances))
        assert server.count() == 2 * len(utterances) + 1
        assert all(r.trace[s]["cached"] for r in again for s in ("attention", "preference"))


def server_prompt(server, prompt_hash):
    """The user message of the request whose rendered messages hash to ``prompt_hash``."""
    for recorded in server.requests:
        if recorded.body and prompts.messages_hash(recorded.body["messages"]) == prompt_hash:
            return recorded.body["messages"][-1]["content"]
    raise AssertionError(f"no request with prompt hash {prompt_hash}")
