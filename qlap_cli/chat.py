"""Backends that talk to a chat language model: render the prompts, parse and repair the reply,
retry once showing the model its error. Subclasses only implement :meth:`ChatBackend.complete`.

Replies are asked for as objects keyed by feature name (``{"gate": {"cone_distance": 1, ...}}``):
small local models miscount lists but keep names aligned."""

from __future__ import annotations

import ast
import json
import re
import time
from abc import abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from qlap_cli import prompts
from qlap_cli.backends import LanguageBackend, StageResult
from qlap_cli.errors import BackendError, InterpretationError
from qlap_cli.fields import short
from qlap_cli.interpretation import MU_LIMIT, InterpretationRequest, validate_vector

# Every pattern here runs in linear time: no nested or overlapping repetition.
_FENCE = re.compile(r"^[ \t]*```[^\n]*$", re.MULTILINE)
_PLUS = re.compile(r"(?<![\w.])\+(?=\d|\.\d)")
#: Longest reply read at all; an interpretation is a few hundred characters.
MAX_REPLY_CHARS = 100_000
#: Deepest nesting of brackets accepted (an interpretation needs 2).
MAX_DEPTH = 20
#: Most characters of one reply kept in a trace (result files, fallbacks).
TRACE_CHARS = 2_000


def parse_reply(text: str) -> tuple[dict[str, Any], list[str]]:
    """The JSON object in a model's reply, and the list of safe repairs that were needed.

    Repairs: Markdown code fences, prose around the object, ``+1.2`` numbers, Python-style
    single-quoted dicts. Anything else — including a reply too long, too deeply nested, with a
    number of too many digits or text that is not valid Unicode — is an
    :class:`InterpretationError`, in time linear in the reply's length.
    """
    repairs: list[str] = []
    if not isinstance(text, str) or not text.strip():
        raise InterpretationError("the reply is empty; answer with one JSON object")
    if len(text) > MAX_REPLY_CHARS:
        raise InterpretationError(
            f"the reply has {len(text)} characters, more than {MAX_REPLY_CHARS}; "
            f"answer with one short JSON object"
        )
    if any("\ud800" <= c <= "\udfff" for c in text):
        raise InterpretationError("the reply is not valid Unicode text")
    body = text
    if _FENCE.search(body):
        body = _FENCE.sub("", body)
        repairs.append("code fence")
    # The object runs from the first "{" to the last "}" (what a greedy \{.*\} would match).
    start, end = body.find("{"), body.rfind("}")
    if start < 0 or end < start:
        raise InterpretationError("the reply contains no JSON object; answer with one JSON object")
    if body[start : end + 1].strip() != body.strip():
        repairs.append("text around the object")
    body = body[start : end + 1]
    if _depth(body) > MAX_DEPTH:
        raise InterpretationError(f"the reply nests deeper than {MAX_DEPTH} levels")
    if _PLUS.search(body):
        body = _PLUS.sub("", body)
        repairs.append("leading +")
    try:
        value = json.loads(body, object_pairs_hook=_unique_keys)
    except _DuplicateKey as err:
        raise InterpretationError(str(err)) from None
    except json.JSONDecodeError as err:
        try:
            tree = ast.parse(body, mode="eval")
            _check_literal_keys(tree)
            value = ast.literal_eval(tree)
        except _DuplicateKey as dup:
            raise InterpretationError(str(dup)) from None
        except (ValueError, TypeError, SyntaxError, MemoryError, RecursionError):
            raise InterpretationError(f"the reply is not valid JSON ({err.msg})") from None
        repairs.append("single quotes")
    except (ValueError, RecursionError):  # e.g. an integer of more than 4300 digits
        raise InterpretationError("the reply holds a number too long to read") from None
    if not isinstance(value, dict):
        raise InterpretationError("the reply must be one JSON object")
    return value, repairs


class _DuplicateKey(ValueError):
    """A key given twice in one object: JSON keeps the last silently, so the reply would mean
    whichever value came second."""

    def __init__(self, key: Any) -> None:
        super().__init__(
            f"the reply gives the key {short(str(key))} twice in one object, so it could "
            "mean either value; give each key once"
        )


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKey(key)
        out[key] = value
    return out


def _check_literal_keys(tree: ast.AST) -> None:
    """:class:`_DuplicateKey` for a Python-literal reply (single quotes) with a key twice."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            seen = set()
            for key in node.keys:
                if isinstance(key, ast.Constant):
                    if key.value in seen:
                        raise _DuplicateKey(key.value)
                    seen.add(key.value)


def _depth(text: str) -> int:
    """How deep brackets nest in ``text`` (brackets inside strings count too: a bound, not a
    parse)."""
    depth = deepest = 0
    for char in text:
        if char in "[{(":
            depth += 1
            deepest = max(deepest, depth)
        elif char in "]})":
            depth -= 1
    return deepest


def clip(text: str, limit: int = TRACE_CHARS) -> str:
    """``text`` cut to ``limit`` characters, saying how much was left out, with any lone
    surrogate (from bytes that were not UTF-8) written as its escape."""
    if len(text) > limit:
        text = f"{text[:limit]}… [{len(text) - limit} more characters]"
    return text.encode("utf-8", "backslashreplace").decode("utf-8")


#: The range of every feature's number under each reply key.
RANGES = {"gate": (0.0, 1.0), "mu": (-MU_LIMIT, MU_LIMIT), "confidence": (0.0, 1.0)}


@dataclass(frozen=True)
class ReplyFormat:
    """The JSON object a stage asks for: ``name`` (the prompt template's) and its JSON
    ``schema``, for backends whose server can constrain its reply to one."""

    name: str
    schema: Mapping[str, Any]


def retry_message(error: InterpretationError, template: str, names: tuple[str, ...]) -> str:
    """What the model is told after a reply that could not be used: what was wrong, and the
    exact object wanted, every feature by name in order."""
    return (
        f"Your reply could not be used: {error}. Answer again with only this JSON object, "
        f"one number for each of the {len(names)} features, by name, in this order "
        f"({', '.join(names)}):\n{prompts.reply_format(template, names)}"
    )


class ChatBackend(LanguageBackend):
    """A language backend on top of a chat-completion call."""

    retries_on_bad_reply = 1

    @abstractmethod
    def complete(
        self,
        messages: list[dict[str, str]],
        *,
        temperature: float,
        reply: ReplyFormat | None = None,
        seed: int | None = None,
    ) -> str:
        """The model's text reply to ``messages``: one JSON object, constrained to
        ``reply.schema`` where the backend can ask for that; ``seed`` makes sampling repeatable
        where the backend supports it."""

    def reply_accepted(self, reply: str) -> None:
        """Called with the reply that passed validation, e.g. to cache it (bad ones never are)."""

    def attend(self, request: InterpretationRequest) -> StageResult:
        return self._ask(prompts.ATTENTION_PROMPT, request)

    def prefer(self, request: InterpretationRequest) -> StageResult:
        return self._ask(prompts.PREFERENCE_PROMPT, request)

    def _ask(self, template: str, request: InterpretationRequest) -> StageResult:
        messages = prompts.render(template, request)
        names = request.feature_names
        keys = prompts.reply_keys(template)
        reply_format = ReplyFormat(template, prompts.reply_schema(template, names))
        trace: dict[str, Any] = {
            "prompt_hash": prompts.messages_hash(messages),
            "replies": [],
            "repairs": [],
            "latency_s": [],
        }
        attempt = 0
        while True:
            attempt += 1
            started = time.perf_counter()
            try:
                reply = self.complete(
                    messages,
                    temperature=prompts.temperature(template),
                    reply=reply_format,
                    seed=request.seed,
                )
            except BackendError as err:
                err.trace = trace  # the replies before a failed call, for the post-mortem
                raise
            trace["latency_s"].append(round(time.perf_counter() - started, 4))
            trace["replies"].append(clip(reply) if isinstance(reply, str) else reply)
            try:
                value, repairs = parse_reply(reply)
                values = {key: _validated(value.get(key), names, key) for key in keys}
            except InterpretationError as err:
                if attempt > self.retries_on_bad_reply:
                    raise InterpretationError(
                        f"{template}: {err} (after {attempt} replies)", trace=trace
                    ) from None
                messages = [
                    *messages,
                    {"role": "assistant", "content": clip(str(reply))},
                    {"role": "user", "content": retry_message(err, template, names)},
                ]
                continue
            trace["repairs"].extend(repairs)
            self.reply_accepted(reply)
            return StageResult(values={k: v.tolist() for k, v in values.items()}, trace=trace)


def _validated(value: Any, names: tuple[str, ...], key: str):
    low, high = RANGES.get(key, (None, None))
    return validate_vector(value, names, key, low=low, high=high)
