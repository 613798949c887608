"""Backends that talk to a chat language model: render the prompts, parse and repair the reply,
retry once showing the model its error. Subclasses only implement :meth:`ChatBackend.complete`."""

from __future__ import annotations

import ast
import json
import re
import time
from abc import abstractmethod
from typing import Any

from qlap_cli import prompts
from qlap_cli.backends import LanguageBackend, StageResult
from qlap_cli.errors import InterpretationError
from qlap_cli.interpretation import MU_LIMIT, InterpretationRequest, validate_vector

_FENCE = re.compile(r"^\s*```.*$", re.MULTILINE)
_PLUS = re.compile(r"(?<![\w.])\+(?=\d|\.\d)")
_OBJECT = re.compile(r"\{.*\}", re.DOTALL)


def parse_reply(text: str) -> tuple[dict[str, Any], list[str]]:
    """The JSON object in a model's reply, and the list of safe repairs that were needed.

    Repairs: Markdown code fences, prose around the object, ``+1.2`` numbers, Python-style
    single-quoted dicts. Anything else is an :class:`InterpretationError`.
    """
    repairs: list[str] = []
    if not isinstance(text, str) or not text.strip():
        raise InterpretationError("the reply is empty; answer with one JSON object")
    body = text
    if _FENCE.search(body):
        body = _FENCE.sub("", body)
        repairs.append("code fence")
    match = _OBJECT.search(body)
    if match is None:
        raise InterpretationError("the reply contains no JSON object; answer with one JSON object")
    if match.group(0).strip() != body.strip():
        repairs.append("text around the object")
    body = match.group(0)
    if _PLUS.search(body):
        body = _PLUS.sub("", body)
        repairs.append("leading +")
    try:
        value = json.loads(body)
    except json.JSONDecodeError as err:
        try:
            value = ast.literal_eval(body)
        except (ValueError, SyntaxError, MemoryError, RecursionError):
            raise InterpretationError(f"the reply is not valid JSON ({err.msg})") from None
        repairs.append("single quotes")
    if not isinstance(value, dict):
        raise InterpretationError("the reply must be one JSON object")
    return value, repairs


class ChatBackend(LanguageBackend):
    """A language backend on top of a chat-completion call."""

    retries_on_bad_reply = 1

    @abstractmethod
    def complete(self, messages: list[dict[str, str]], *, temperature: float) -> str:
        """The model's text reply to ``messages`` (JSON reply format requested)."""

    def attend(self, request: InterpretationRequest) -> StageResult:
        return self._ask(prompts.ATTENTION_PROMPT, request, {"gate": (0.0, 1.0)})

    def prefer(self, request: InterpretationRequest) -> StageResult:
        return self._ask(
            prompts.PREFERENCE_PROMPT,
            request,
            {"mu": (-MU_LIMIT, MU_LIMIT), "confidence": (0.0, 1.0)},
        )

    def _ask(
        self, template: str, request: InterpretationRequest, keys: dict[str, tuple[float, float]]
    ) -> StageResult:
        messages = prompts.render(template, request)
        trace: dict[str, Any] = {
            "prompt_hash": prompts.messages_hash(messages),
            "replies": [],
            "repairs": [],
            "latency_s": [],
        }
        names = request.feature_names
        attempt = 0
        while True:
            attempt += 1
            started = time.perf_counter()
            reply = self.complete(messages, temperature=prompts.temperature(template))
            trace["latency_s"].append(round(time.perf_counter() - started, 4))
            trace["replies"].append(reply)
            try:
                value, repairs = parse_reply(reply)
                values = {
                    key: validate_vector(value.get(key), names, key, low=lo, high=hi)
                    for key, (lo, hi) in keys.items()
                }
            except InterpretationError as err:
                if attempt > self.retries_on_bad_reply:
                    raise InterpretationError(
                        f"{template}: {err} (after {attempt} replies)", trace=trace
                    ) from None
                messages = [
                    *messages,
                    {"role": "assistant", "content": str(reply)},
                    {
                        "role": "user",
                        "content": f"Your reply could not be used: {err}. Answer again with only "
                        f"the JSON object, keys {', '.join(keys)}, {len(names)} numbers each.",
                    },
                ]
                continue
            trace["repairs"].extend(repairs)
            return StageResult(values={k: v.tolist() for k, v in values.items()}, trace=trace)
