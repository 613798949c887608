"""Chat backends on litellm: ``openai`` (any litellm model) and ``local`` (an OpenAI-compatible
server such as Ollama, llama.cpp or vLLM).

Prompt rendering, reply repair, validation and the retry-on-bad-reply live in
:class:`~qlap_cli.chat.ChatBackend`; this module adds the transport: a reply constrained to the
stage's JSON schema in the server's own dialect, a seed and a token limit, a wall-clock deadline
per request and bounded replies (:mod:`qlap_litellm.transport`, the HTTP client handed to
litellm), retries bounded in count and time with capped backoff on 429/5xx/timeouts, a circuit
breaker per endpoint (:mod:`qlap_litellm.breaker`), a content-addressed cache of validated
replies, key lookup and scrubbing, and (``local``) a start-up probe of the server. A backend's
settings never change after construction, so one object may serve many episodes in parallel
threads; per-call bookkeeping lives in a context variable, what was learnt about an endpoint
in module-level tables.
"""

from __future__ import annotations

import email.utils
import hashlib
import itertools
import logging
import math
import os
import random
import re
import threading
import time
import urllib.parse
import warnings
from collections.abc import Callable, Mapping
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from qlap_cli.api import (
    BackendError,
    ChatBackend,
    InterpretationRequest,
    MissingExtraError,
    MissingKeyError,
    QlapError,
    ReplyCache,
    ReplyFormat,
    StageResult,
    default_cache_dir,
    known_secrets,
    request_key,
    resolve_key,
    scrub,
)
from qlap_litellm.breaker import BREAKER

OLLAMA_API_BASE = "http://127.0.0.1:11434/v1"
MAX_BACKOFF_S = 30.0  # no wait between two attempts is longer, whatever a server's Retry-After
MAX_RETRIES = 10
MAX_TIMEOUT_S = 3600.0
DEFAULT_BREAKER = 5  # failed attempts in a row before an endpoint is no longer called

#: The ways of asking for a reply that matches a JSON schema, most specific first. An endpoint
#: uses the first its server accepts: a 400 or 422 to one (or a 500 naming the reply format)
#: moves on to the next, and the one that answered is remembered for the endpoint.
#: ``json_schema`` is OpenAI's (also vLLM, llama-server, Ollama ≥ 0.5, LM Studio);
#: ``json_object+schema`` llama-cpp-python's (also llama-server); ``json_object`` is plain
#: JSON mode; ``none`` sends no reply format at all (LM Studio rejects ``json_object``),
#: leaving JSON to the prompt and the reply repair.
REPLY_DIALECTS = ("json_schema", "json_object+schema", "json_object", "none")
_FORMAT_WORDS = re.compile(r"response_format|json_schema|schema", re.IGNORECASE)
#: The dialect each endpoint (api_base, or the provider) was seen to accept.
_dialect_of: dict[str, str] = {}
_dialect_lock = threading.Lock()

_import_lock = threading.Lock()
_litellm_module: Any = None
# Calls made inside the current stage (one list per thread/context, never shared).
_calls: ContextVar[list[dict[str, Any]] | None] = ContextVar("qlap_litellm_calls", default=None)

_SECRET_SHAPE = re.compile(r"\bsk-[A-Za-z0-9_\-]{6,}|Bearer\s+\S+", re.IGNORECASE)
_URL_USER = re.compile(r"(https?://)[^/@\s]+@")
_LITELLM_PREFIX = re.compile(r"^(litellm\.\w+:\s*)?(\w+Error:\s*)?(\w+Exception\s*-\s*)?")
# A local source path (litellm puts its own traceback into some messages).
_SOURCE_PATH = re.compile(r"""(?:[A-Za-z]:)?[\\/][^\s"',]*[\\/]([^\s"'\\/,]+\.py)""")


def _plain(text: str) -> str:
    """An error message for one line: on one line, without any traceback litellm appended,
    and with source paths cut to their file names (no local paths in results)."""
    text = " ".join(text.split())
    text = text.split("Traceback (most recent call last)", 1)[0].rstrip(" ,:;")
    return _SOURCE_PATH.sub(r"\1", text)


def _litellm(backend: str) -> Any:
    """litellm, imported once, quietly, without its network price-map download."""
    global _litellm_module
    with _import_lock:
        if _litellm_module is None:
            os.environ.setdefault("LITELLM_LOCAL_MODEL_COST_MAP", "True")
            # litellm's pydantic models warn about ReadOnly fields on every first use.
            warnings.filterwarnings(
                "ignore", message=r".*`ReadOnly` qualifier", category=UserWarning
            )
            try:
                import litellm
            except ModuleNotFoundError as err:
                raise MissingExtraError(
                    f"language backend '{backend}'", err.name or "litellm", "llm"
                ) from None
            litellm.telemetry = False
            litellm.suppress_debug_info = True
            litellm.turn_off_message_logging = True
            for name in ("LiteLLM", "LiteLLM Router", "LiteLLM Proxy", "httpx"):
                logging.getLogger(name).setLevel(logging.CRITICAL)
            _litellm_module = litellm
    return _litellm_module


def _env_number(name: str, default: float, *, integer: bool = False, most: float) -> float:
    """A setting from the environment: a finite number in (0, most], or a whole number in
    [0, most] when ``integer``; anything else is a one-line error naming the variable."""
    raw = os.environ.get(name)
    if raw is None or not raw.strip():
        return default
    try:
        value = int(raw) if integer else float(raw)
    except ValueError:
        value = math.nan
    low_ok = value >= 0 if integer else value > 0
    if not (math.isfinite(value) and low_ok and value <= most):
        kind = "a whole number from 0 to" if integer else "a number of seconds above 0 and up to"
        raise QlapError(f"{name}={raw[:40]!r}: must be {kind} {most:g}")
    return value


def _check_api_base(api_base: str | None) -> str | None:
    if api_base is None:
        return None
    problem = None if re.match(r"^https?://[^\s/]+", api_base) else "must be an http(s) URL"
    if problem is None:
        try:  # the parts the HTTP client will need: a bad port is otherwise its traceback
            parts = urllib.parse.urlsplit(api_base)
            parts.port  # noqa: B018 - parsing it raises ValueError for a bad port
            api_base.encode("ascii")
        except ValueError as err:
            problem = f"is not a valid URL ({err})"
        except UnicodeEncodeError:
            problem = "is not a valid URL (it holds non-ASCII characters; encode the host)"
    if problem is not None:
        raise QlapError(
            f"--api-base {redact_url(api_base)}: {problem}; give one such as {OLLAMA_API_BASE} "
            f"(also settable as llm.api_base in the scenario)"
        )
    return api_base.rstrip("/")


def _check_header_value(value: str, name: str) -> str:
    """``value`` as HTTP sends it (ASCII), or a one-line error naming where it came from."""
    if not value.isascii() or any(c in value for c in "\r\n"):
        raise QlapError(
            f"{name}: holds characters an HTTP header cannot carry (non-ASCII or a line break); "
            "check the key was copied whole and nothing else with it"
        )
    return value


def redact_url(url: str | None) -> str | None:
    """``url`` without any ``user:password@`` part."""
    return _URL_USER.sub(r"\1***@", url) if url else url


class LiteLLMBackend(ChatBackend):
    """What the ``openai`` and ``local`` backends share: transport, retries, cache, scrubbing."""

    name: ClassVar[str]
    #: Calls go over the network: ``qlap compare`` overlaps such episodes' waits.
    network: ClassVar[bool] = True
    default_timeout: ClassVar[float] = 60.0
    default_retries: ClassVar[int] = 3
    #: How many of the retries may follow a timeout (``None``: all of them).
    timeout_retries: ClassVar[int | None] = None
    #: A keyed reply for a few features is ~100 tokens; the limit stops a model that rambles
    #: (or pads JSON with whitespace) long before the timeout.
    default_max_tokens: ClassVar[int] = 512

    def __init__(
        self,
        *,
        model: str,
        api_base: str | None,
        api_key: str | None,
        cache_dir: str | Path | None = None,
        use_cache: bool = True,
        offline: bool = False,
        timeout: float | None = None,
        max_retries: int | None = None,
        backoff: float = 1.0,
        max_tokens: int | None = None,
    ) -> None:
        if offline and not use_cache:
            raise QlapError("--offline replays the cache, so it cannot be combined with --no-cache")
        self.model = model
        self.api_base = api_base
        self._api_key = api_key
        self.timeout = timeout or _env_number(
            "QLAP_LLM_TIMEOUT", self.default_timeout, most=MAX_TIMEOUT_S
        )
        self.max_retries = int(
            max_retries
            if max_retries is not None
            else _env_number(
                "QLAP_LLM_RETRIES", self.default_retries, integer=True, most=MAX_RETRIES
            )
        )
        self.breaker = int(
            _env_number("QLAP_LLM_BREAKER", DEFAULT_BREAKER, integer=True, most=1000)
        )
        self.backoff = backoff
        self.max_tokens = max_tokens or self.default_max_tokens
        self.offline = offline
        self.cache: ReplyCache | None = None
        if use_cache:
            flag = "--cache" if cache_dir is not None else "cache directory"
            self.cache = ReplyCache(cache_dir or default_cache_dir(), offline=offline, flag=flag)
        # Everything that must never leak into a reply or a message: our key, stored keys and
        # any secret-looking environment value litellm may have read on its own.
        secrets = set(known_secrets())
        if api_key:
            secrets.add(api_key)
        self._secrets = tuple(sorted(secrets, key=len, reverse=True))
        self._clients: dict[int, Any] = {}  # the client handed to litellm, per process

    # -- the two stages, with the transport facts added to their traces ----------------
    def attend(self, request: InterpretationRequest) -> StageResult:
        return self._traced(super().attend, request)

    def prefer(self, request: InterpretationRequest) -> StageResult:
        return self._traced(super().prefer, request)

    def _traced(
        self, stage: Callable[[InterpretationRequest], StageResult], request: InterpretationRequest
    ) -> StageResult:
        calls: list[dict[str, Any]] = []
        token = _calls.set(calls)
        try:
            result = stage(request)
        finally:
            _calls.reset(token)
        trace = {
            **result.trace,
            "model": self.model,
            "cached": bool(calls) and all(c["cached"] for c in calls),
            "attempts": sum(c["attempts"] for c in calls),
        }
        return StageResult(values=result.values, trace=trace)

    def complete(
        self,
        messages: list[dict[str, str]],
        *,
        temperature: float,
        reply: ReplyFormat | None = None,
        seed: int | None = None,
    ) -> str:
        params: dict[str, Any] = {
            "model": self.model,
            "messages": messages,
            "temperature": temperature,
            "max_tokens": self.max_tokens,
        }
        if seed is not None:
            params["seed"] = seed
        # The cache key is what the answer depends on, whichever dialect carried the schema.
        request = {
            **params,
            "seed": seed,
            "reply_schema": dict(reply.schema) if reply is not None else None,
            "api_base": redact_url(self.api_base),
        }
        # Stored only once the reply has passed validation (reply_accepted).
        return self._cached("chat request", request, lambda: self._send(params, reply), store=None)

    def _send(self, params: dict[str, Any], reply: ReplyFormat | None) -> str:
        """One completion, in the first reply dialect the endpoint accepts."""
        dialects = self._dialects(reply)
        for i, dialect in enumerate(dialects):
            try:
                response = _litellm(self.name).completion(
                    **params,
                    **_reply_params(dialect, reply),
                    api_key=self._api_key,
                    api_base=self.api_base,
                    timeout=self.timeout,
                    max_retries=0,  # retries are ours (below), so the client must not add its own
                    drop_params=True,  # e.g. providers without a JSON reply format
                    client=self._client(),
                )
            except Exception as err:
                if i + 1 < len(dialects) and _rejects_format(err):
                    continue  # this server does not take that way of asking for JSON
                raise
            if reply is not None:
                with _dialect_lock:
                    _dialect_of[self._endpoint] = dialect
            return response.choices[0].message.content or ""
        raise AssertionError("unreachable")

    def _dialects(self, reply: ReplyFormat | None) -> tuple[str, ...]:
        """The reply dialects to try, from the one this endpoint last accepted."""
        if reply is None:
            return REPLY_DIALECTS[REPLY_DIALECTS.index("json_object") :]
        with _dialect_lock:
            first = _dialect_of.get(self._endpoint, self.preferred_dialect)
        return REPLY_DIALECTS[REPLY_DIALECTS.index(first) :]

    @property
    def _endpoint(self) -> str:
        return self.api_base or self._provider_label()

    @property
    def preferred_dialect(self) -> str:
        """The reply dialect tried first on an endpoint not yet seen to accept one."""
        return REPLY_DIALECTS[0]

    def default_concurrency(self) -> int:
        """Episodes ``qlap compare`` runs at once unless ``--max-concurrency`` says otherwise."""
        return 8

    def reply_accepted(self, reply: str) -> None:
        """Cache ``reply`` as the answer to this stage's first request, now that it is valid.

        A bad reply is never cached; a good one that took a retry is stored under the first
        request, so a rerun asks nothing and gets the same numbers.
        """
        calls = _calls.get()
        if self.cache is not None and calls and calls[0].get("pending"):
            key, request = calls[0]["pending"]
            self.cache.put(key, request, reply)

    def _client(self) -> Any:
        """The client litellm sends through: the OpenAI SDK's or litellm's own, either way on
        :func:`qlap_litellm.transport.http_client` (deadline, bounded replies)."""
        pid = os.getpid()
        client = self._clients.get(pid)
        if client is None:
            from qlap_litellm import transport

            http = transport.http_client()
            if self._speaks_openai():
                import openai

                client = openai.OpenAI(
                    api_key=self._api_key or "no-key-needed",
                    base_url=self.api_base or os.environ.get("OPENAI_API_BASE") or None,
                    http_client=http,
                    max_retries=0,
                    timeout=self.timeout,
                )
            else:
                from litellm.llms.custom_httpx.http_handler import HTTPHandler

                client = HTTPHandler(timeout=self.timeout, client=http)
            self._clients = {pid: client}
        return client

    def _speaks_openai(self) -> bool:
        """Whether litellm serves this model through the OpenAI SDK (OpenAI, any local server)."""
        return getattr(self, "provider", "openai") == "openai" or self.model.startswith("openai/")

    def describe(self) -> Mapping[str, Any]:
        with _dialect_lock:
            dialect = _dialect_of.get(self._endpoint)
        return {
            "backend": self.name,
            "model": self.model,
            "api_base": redact_url(self.api_base),
            "cache": str(self.cache.directory) if self.cache else None,
            "offline": self.offline,
            "max_tokens": self.max_tokens,
            "reply_format": dialect,
        }

    # -- cache, retries, errors ------------------------------------------------------------
    def _cached(
        self,
        what: str,
        request: dict[str, Any],
        call: Callable[[], str],
        *,
        store: Callable[[str], bool] | None,
    ) -> str:
        """The cached reply to ``request``, else ``call()``'s (with retries): stored at once
        if ``store(reply)`` says it is good, or left for :meth:`reply_accepted` to store after
        validation when ``store`` is ``None``."""
        key = request_key(request) if self.cache is not None else ""
        if self.cache is not None:
            reply = self.cache.get(key)
            if reply is not None:
                self._note(cached=True, attempts=0)
                return reply
            if self.offline:
                raise self.cache.miss(what)
        reply, attempts = self._with_retries(call)
        if self.cache is not None and store is not None and store(reply):
            self.cache.put(key, request, reply)
        self._note(cached=False, attempts=attempts, pending=(key, request))
        return reply

    @staticmethod
    def _note(**facts: Any) -> None:
        calls = _calls.get()
        if calls is not None:
            calls.append(facts)

    def _with_retries(self, call: Callable[[], str]) -> tuple[str, int]:
        """``call()``'s reply (scrubbed) and the attempts it took.

        Each attempt ends by its deadline (``timeout``, connect to last byte) and no wait
        between attempts is longer than ``timeout`` either, so a request with its retries
        takes at most (2 × max_retries + 1) × timeout. An endpoint whose breaker is open (after
        ``breaker`` failed attempts in a row) is not called: the request fails at once, or,
        if it opened during this request's retries, with the last attempt's error.
        """
        from qlap_litellm import transport

        endpoint = redact_url(self.api_base) or self._provider_label()
        failure: BackendError | None = None
        timeouts = 0
        for attempt in itertools.count(1):
            blocked = BREAKER.blocked(endpoint, self.breaker)
            if blocked:
                raise failure or BackendError(f"{self.name} backend: {endpoint}: {blocked}")
            try:
                with transport.deadline(self.timeout):
                    reply = call()
            except QlapError:
                raise
            except Exception as err:  # the client's errors, never a crash of the episode
                BREAKER.failed(endpoint, self.breaker, _label(err))
                failure = BackendError(self._explain(err, attempt))
                # A timed-out request may still be computing on the server: retrying it again
                # and again only queues the same work behind itself.
                timeouts += _failure(err) == "timeout"
                patient = self.timeout_retries is None or timeouts <= self.timeout_retries
                if _retryable(err) and attempt <= self.max_retries and patient:
                    time.sleep(min(self._delay(attempt, err), self.timeout))
                    continue
                raise failure from None
            BREAKER.succeeded(endpoint)
            return self.scrub(reply), attempt
        raise AssertionError("unreachable")

    def _delay(self, attempt: int, err: Exception) -> float:
        """The server's Retry-After (seconds or a date) if it sent a usable one, else
        exponential backoff with jitter; either way within [0, MAX_BACKOFF_S]."""
        response = getattr(err, "response", None)
        headers = getattr(response, "headers", None) or {}
        asked = _retry_after(headers.get("retry-after"))
        if asked is None:
            asked = self.backoff * 2 ** min(attempt - 1, 16) * random.uniform(0.5, 1.5)
        return min(max(asked, 0.0), MAX_BACKOFF_S)

    def scrub(self, text: str) -> str:
        """``text`` with every known secret, key-shaped string and URL password removed."""
        text = scrub(text, self._secrets)
        return _URL_USER.sub(r"\1***@", _SECRET_SHAPE.sub("***", text))

    def _explain(self, err: Exception, attempts: int) -> str:
        """One line saying what failed and what to do about it."""
        failure = _failure(err)
        # The server's own words are in litellm's message; a refused connection only at the root.
        source = _root(err) if failure == "connection" else err
        detail = _LITELLM_PREFIX.sub("", _plain(str(source)))
        detail = self.scrub(detail)[:160] or type(err).__name__
        code = getattr(err, "status_code", None)
        where = redact_url(self.api_base) or self._provider_label()
        tries = f"after {attempts} attempt{'s' if attempts > 1 else ''}"
        head = f"{self.name} backend:"
        if failure == "key":
            return f"{head} {where} rejected the API key (HTTP {code}); {self._key_fix()}"
        if failure == "model":
            return f"{head} {where} has no model '{self._model_label()}' (HTTP 404); check --model"
        if failure == "timeout":
            return (
                f"{head} no answer from {where} within {self.timeout:g} s {tries}; "
                f"check the server or raise --timeout (QLAP_LLM_TIMEOUT)"
            )
        if failure == "connection":
            return f"{head} cannot reach {where} {tries} ({detail}); is the server running? " + (
                "check --api-base"
            )
        if failure == "rate":
            return (
                f"{head} rate limited by {where} (HTTP 429) {tries}; "
                f"wait and rerun, or run fewer episodes at once"
            )
        if failure == "oversized":
            return f"{head} {where} sent a reply over {transport_limit()} bytes; not read"
        if failure == "encoding":
            return f"{head} {where} sent a reply qlap cannot decode ({detail})"
        if failure == "not-chat":
            what = self.scrub(str(_named(err, "NotAChatCompletion")))
            return (
                f"{head} {where} answered {what}, not a chat completion; check that --api-base "
                "is an OpenAI-compatible server's /v1"
            )
        if failure == "redirect":
            moved = self.scrub(str(_named(err, "CrossHostRedirect")))
            return f"{head} {where}: {moved}; set --api-base to that server if you mean to use it"
        status = f"HTTP {code}" if code else type(err).__name__
        return f"{head} {where} failed ({status}) {tries}: {detail}"

    def _provider_label(self) -> str:
        return self.model.split("/", 1)[0] if "/" in self.model else "the provider"

    def _model_label(self) -> str:
        return self.model

    def _key_fix(self) -> str:
        return "check the key"


def _reply_params(dialect: str, reply: ReplyFormat | None) -> dict[str, Any]:
    """The request fields that ask for ``reply`` in ``dialect`` (see :data:`REPLY_DIALECTS`)."""
    if dialect == "json_schema" and reply is not None:
        schema = {"name": reply.name, "schema": dict(reply.schema), "strict": True}
        return {"response_format": {"type": "json_schema", "json_schema": schema}}
    if dialect == "json_object+schema" and reply is not None:
        return {"response_format": {"type": "json_object", "schema": dict(reply.schema)}}
    if dialect == "none":
        return {}
    return {"response_format": {"type": "json_object"}}


def _rejects_format(err: Exception) -> bool:
    """Whether ``err`` is a server refusing the reply format: a request error (400, 422), or
    a 500 whose message names it (llama-cpp-python's; other 500s are worth a retry instead)."""
    code = getattr(err, "status_code", None)
    return code in (400, 422) or (code == 500 and bool(_FORMAT_WORDS.search(str(err))))


def _chain(err: BaseException) -> list[BaseException]:
    """``err`` and the exceptions it wraps (litellm wraps openai's, which wrap httpx's)."""
    out: list[BaseException] = []
    while err is not None and err not in out and len(out) < 12:
        out.append(err)
        err = err.__cause__ or err.__context__
    return out


def _root(err: BaseException) -> BaseException:
    return _chain(err)[-1]


def _named(err: BaseException, name: str) -> BaseException:
    """The exception of class ``name`` that ``err`` wraps (one of transport.py's)."""
    return next(e for e in _chain(err) if type(e).__name__ == name)


def _failure(err: Exception) -> str:
    """What kind of failure ``err`` is: oversized, encoding, key, model, timeout, connection,
    rate, server, other."""
    kinds = {type(e).__name__ for e in _chain(err)}
    code = getattr(err, "status_code", None)
    if "ReplyTooLarge" in kinds:
        return "oversized"
    if "CrossHostRedirect" in kinds:
        return "redirect"
    if "NotAChatCompletion" in kinds:
        return "not-chat"
    if kinds & {"UnsupportedEncoding", "DecodingError"}:
        return "encoding"
    if kinds & {"AuthenticationError", "PermissionDeniedError"} or code in (401, 403):
        return "key"
    if "NotFoundError" in kinds or code == 404:
        return "model"
    # Timeouts first: openai's APITimeoutError is a kind of APIConnectionError.
    if kinds & {"Timeout", "APITimeoutError", "ReadTimeout", "ConnectTimeout", "TimeoutError"}:
        return "timeout"
    if kinds & {"APIConnectionError", "ConnectError", "ConnectionRefusedError"}:
        return "connection"
    if "RateLimitError" in kinds or code == 429:
        return "rate"
    if isinstance(code, int) and code >= 500:
        return "server"
    return "other"


def _retry_after(value: Any) -> float | None:
    """Seconds a Retry-After header asks for (a number or an HTTP date), ``None`` if unusable."""
    if not isinstance(value, str) or not value.strip():
        return None
    try:
        seconds = float(value)
    except ValueError:
        try:
            when = email.utils.parsedate_to_datetime(value)
        except (TypeError, ValueError):
            return None
        if when is None or when.tzinfo is None:
            return None
        seconds = when.timestamp() - time.time()
    return seconds if math.isfinite(seconds) else None


def _label(err: Exception) -> str:
    """A few words for what went wrong, for the circuit breaker's message."""
    failure = _failure(err)
    code = getattr(err, "status_code", None)
    words = {
        "key": "API key rejected",
        "model": "no such model",
        "timeout": "no answer in time",
        "connection": "cannot connect",
        "oversized": "reply too large",
        "encoding": "undecodable reply",
        "redirect": "redirected to another host",
        "not-chat": "not a chat completion",
    }
    return words.get(failure) or (f"HTTP {code}" if code else type(err).__name__)


def transport_limit() -> int:
    from qlap_litellm.transport import MAX_REPLY_BYTES

    return MAX_REPLY_BYTES


def _retryable(err: Exception) -> bool:
    """Rate limits, timeouts, lost connections and server errors are worth another try."""
    return _failure(err) in ("timeout", "connection", "rate", "server", "not-chat")


class OpenAIBackend(LiteLLMBackend):
    """Any litellm model (``gpt-4o`` by default, ``--model anthropic/...`` works too).

    The key is the one stored for the model's provider (``qlap keys set openai``), else the
    provider's environment variable (``OPENAI_API_KEY``, ...); a missing key fails here, before
    any episode starts.
    """

    name: ClassVar[str] = "openai"
    default_model: ClassVar[str] = "gpt-4o"
    transcription_model: ClassVar[str] = "whisper-1"

    def __init__(
        self,
        *,
        model: str | None = None,
        api_base: str | None = None,
        offline: bool = False,
        **transport: Any,
    ) -> None:
        """``transport``: ``cache_dir``, ``use_cache``, ``timeout``, ``max_retries``, ``backoff``
        (see :class:`LiteLLMBackend`)."""
        model = model or self.default_model
        api_base = _check_api_base(api_base)
        self.provider = _provider(model)
        api_key = resolve_key(self.provider, _key_env_vars(self.provider))
        if api_key is not None:
            _check_header_value(api_key, f"the API key for {self.provider}")
        if api_key is None and not offline:
            env = _litellm(self.name).validate_environment(model=model)
            # Providers with credentials other than one key (AWS, Vertex) pass this check.
            if not env.get("keys_in_environment") and env.get("missing_keys"):
                raise MissingKeyError(self.name, self.provider, env["missing_keys"])
        super().__init__(
            model=model,
            api_base=api_base,
            api_key=api_key,
            offline=offline,
            **transport,
        )

    def transcribe(self, path: str | Path) -> str:
        """The words spoken in the audio file ``path`` (Whisper through litellm, cached)."""
        path = Path(path)
        try:
            audio = path.read_bytes()
        except OSError as err:
            raise QlapError(f"--audio {path}: cannot read the file ({err.strerror})") from None
        # Whisper is OpenAI's, whatever provider serves the chat model.
        same = self.provider == "openai"
        api_key = self._api_key if same else resolve_key("openai", ("OPENAI_API_KEY",))
        if api_key is None and not self.offline:
            raise MissingKeyError(f"{self.name} (speech)", "openai", ["OPENAI_API_KEY"])
        request = {
            "kind": "transcription",
            "model": self.transcription_model,
            "audio_sha256": hashlib.sha256(audio).hexdigest(),
        }

        def call() -> str:
            response = _litellm(self.name).transcription(
                model=self.transcription_model,
                file=(path.name, audio),
                api_key=api_key,
                api_base=self.api_base if same else None,
                timeout=self.timeout,
                max_retries=0,
                client=self._client() if same else None,
            )
            return str(getattr(response, "text", "") or "")

        # An empty transcript is an error, never a cached answer.
        return self._cached("transcription", request, call, store=lambda t: bool(t.strip())).strip()

    def _provider_label(self) -> str:
        return self.provider

    def _key_fix(self) -> str:
        env = " or ".join(_key_env_vars(self.provider))
        return f"check {env}, or run `qlap keys set {self.provider}`"


#: What a server's ``GET /models`` says in ``owned_by``, and which server that is.
_SERVERS = {
    "me": "llama-cpp-python",
    "llamacpp": "llama-server",
    "vllm": "vllm",
    "library": "ollama",
    "ollama": "ollama",
}


@dataclass(frozen=True)
class ServerInfo:
    """What the start-up probe learnt: the server (``None`` if not recognised), the models it
    lists and, where it reports one, how many requests it computes at once."""

    server: str | None
    models: tuple[str, ...]
    slots: int | None = None


#: Probe results by (api_base, model): a sweep's worker processes inherit the parent's.
_probed: dict[tuple[str, str], ServerInfo] = {}


class LocalBackend(LiteLLMBackend):
    """A model on an OpenAI-compatible server; no key needed.

    ``model`` comes from ``--model``, the scenario's ``llm.model`` or ``QLAP_LOCAL_MODEL``;
    ``api_base`` from ``--api-base``, ``llm.api_base``, ``QLAP_LOCAL_API_BASE`` or Ollama's
    default. ``QLAP_LOCAL_API_KEY`` is sent if the server wants one.

    Construction probes ``GET {api_base}/models`` (except ``--offline``): an unreachable
    server, a missing ``/v1``, a rejected key or a model the server does not list is one
    line before any episode starts, and the server's slot count (llama-server's ``/props``)
    becomes ``qlap compare``'s default concurrency.
    """

    name: ClassVar[str] = "local"
    default_timeout: ClassVar[float] = 120.0  # local models on a CPU are slow
    # A local server keeps computing a request its client gave up on; one more try, not three.
    timeout_retries: ClassVar[int | None] = 1

    def __init__(
        self,
        *,
        model: str | None = None,
        api_base: str | None = None,
        offline: bool = False,
        **transport: Any,
    ) -> None:
        """``transport``: ``cache_dir``, ``use_cache``, ``timeout``, ``max_retries``, ``backoff``,
        ``max_tokens`` (see :class:`LiteLLMBackend`)."""
        model = model or os.environ.get("QLAP_LOCAL_MODEL")
        if not model:
            raise QlapError(
                "the local backend needs a model name: pass --model NAME (e.g. llama3.2 for "
                "Ollama), set llm.model in the scenario, or set QLAP_LOCAL_MODEL"
            )
        api_base = _check_api_base(
            api_base or os.environ.get("QLAP_LOCAL_API_BASE") or OLLAMA_API_BASE
        )
        _litellm(self.name)  # now, not inside the first call: a missing extra fails here
        # "openai/<name>" makes litellm speak the OpenAI protocol to api_base; the OpenAI
        # client insists on some key even when the server ignores it.
        super().__init__(
            model=model if model.startswith("openai/") else f"openai/{model}",
            api_base=api_base,
            api_key=_check_header_value(
                os.environ.get("QLAP_LOCAL_API_KEY") or "no-key-needed", "QLAP_LOCAL_API_KEY"
            ),
            offline=offline,
            **transport,
        )
        self.info = ServerInfo(None, ()) if offline else self._probe()

    @property
    def preferred_dialect(self) -> str:
        # llama-cpp-python answers OpenAI's json_schema with HTTP 500; ask its way first.
        if self.info.server == "llama-cpp-python":
            return "json_object+schema"
        return super().preferred_dialect

    def default_concurrency(self) -> int:
        """The server's slot count where it reports one, else 1: a single-slot server queues
        concurrent requests, and their waits then run into the timeout."""
        return self.info.slots or 1

    def describe(self) -> Mapping[str, Any]:
        return {**super().describe(), "server": self.info.server}

    def _key_fix(self) -> str:
        return "set QLAP_LOCAL_API_KEY to the key the server expects"

    def _model_label(self) -> str:
        return self.model.removeprefix("openai/")  # the name the server knows

    # -- the start-up probe ------------------------------------------------------------
    def _probe(self) -> ServerInfo:
        assert self.api_base is not None
        key = (self.api_base, self._model_label())
        if key not in _probed:
            _probed[key] = self._ask_server()
        return _probed[key]

    def _ask_server(self) -> ServerInfo:
        """``GET /models``, read strictly: every way it can fail is a :class:`QlapError`."""
        where = redact_url(self.api_base)
        head = f"{self.name} backend:"
        status, listing = self._get("/models")
        if status in (401, 403):
            raise QlapError(
                f"{head} {where} rejected the API key (HTTP {status}); {self._key_fix()}"
            )
        models = _model_list(listing) if status == 200 else None
        if models is None and not where.endswith("/v1"):
            v1_status, v1_listing = self._get("/v1/models")
            if v1_status == 200 and _model_list(v1_listing) is not None:
                raise QlapError(
                    f"--api-base {where}: the OpenAI-compatible API is under /v1; "
                    f"pass --api-base {where}/v1"
                )
        if status == 404:
            raise QlapError(
                f"{head} {where} has no OpenAI-compatible API (GET /models: HTTP 404); "
                f"check --api-base (it usually ends in /v1)"
            )
        if status == 503:
            raise QlapError(f"{head} {where} is not ready (HTTP 503, loading a model?); retry soon")
        if models is None:
            got = f"HTTP {status}" if status != 200 else "no model list"
            raise QlapError(
                f"{head} {where} does not answer like an OpenAI-compatible server "
                f"(GET /models: {got}); check --api-base"
            )
        wanted = self._model_label()
        match = next((m for m in models if _names_model(m.get("id"), wanted)), None)
        ids = [str(m.get("id")) for m in models]
        if match is None:
            if not ids:
                raise QlapError(
                    f"{head} {where} serves no model yet; load or pull one "
                    f"(Ollama: ollama pull NAME) and pass its name as --model"
                )
            shown = ", ".join(ids[:8]) + (", …" if len(ids) > 8 else "")
            raise QlapError(
                f"{head} {where} does not serve model '{wanted}' (it serves {shown}); "
                f"pass --model {ids[0]}"
            )
        server = _SERVERS.get(str(match.get("owned_by")))
        return ServerInfo(server, tuple(ids), self._slots() if server == "llama-server" else None)

    def _get(self, path: str, root: bool = False) -> tuple[int, Any]:
        """``GET`` ``path`` under the api base (or its root): HTTP status and JSON body, through
        the guarded client (deadline, bounded reply) the chat requests use."""
        import httpx

        from qlap_litellm import transport

        base = re.sub(r"/v1$", "", self.api_base or "") if root else self.api_base
        where = redact_url(self.api_base)
        try:
            with transport.deadline(self.timeout):
                response = transport.http_client().get(
                    f"{base}{path}",
                    headers={"Authorization": f"Bearer {self._api_key}"},
                    timeout=self.timeout,
                )
        except httpx.TimeoutException:
            raise QlapError(
                f"{self.name} backend: {where} did not answer GET {path} within "
                f"{self.timeout:g} s; is the server stuck? raise --timeout or check --api-base"
            ) from None
        except transport.CrossHostRedirect as err:
            raise QlapError(
                f"{self.name} backend: {where}: GET {path}: {self.scrub(str(err))}; set "
                "--api-base to that server if you mean to use it"
            ) from None
        except httpx.HTTPError as err:
            detail = self.scrub(_plain(str(_root(err))))[:120] or type(err).__name__
            raise QlapError(
                f"{self.name} backend: cannot reach {where} ({detail}); is the server "
                f"running? check --api-base"
            ) from None
        try:
            body = response.json()
        except ValueError:
            body = None
        return response.status_code, body

    def _slots(self) -> int | None:
        """llama-server's ``total_slots`` (its ``--parallel``), if ``/props`` says."""
        try:
            status, props = self._get("/props", root=True)
        except QlapError:
            return None
        slots = props.get("total_slots") if status == 200 and isinstance(props, dict) else None
        valid = isinstance(slots, int) and not isinstance(slots, bool) and slots > 0
        return slots if valid else None


def forget_endpoints() -> None:
    """Forget every probe result and accepted reply dialect (a new server may now listen where
    an old one did; tests start each on a fresh port, which the system may hand out again)."""
    _probed.clear()
    with _dialect_lock:
        _dialect_of.clear()


def _model_list(listing: Any) -> list[dict[str, Any]] | None:
    """The entries of an OpenAI ``{"object": "list", "data": [...]}`` body, else ``None``."""
    data = listing.get("data") if isinstance(listing, dict) else None
    if not isinstance(data, list) or not all(isinstance(m, dict) for m in data):
        return None
    return data


def _names_model(listed: Any, wanted: str) -> bool:
    """Whether the id a server lists is the model asked for: the same name, Ollama's default
    tag (``llama3.2`` is ``llama3.2:latest``), or llama-server's file path (``-m``)."""
    if not isinstance(listed, str):
        return False
    file = listed.replace("\\", "/").rsplit("/", 1)[-1]
    return wanted in (listed, listed.removesuffix(":latest"), file, file.removesuffix(".gguf"))


def _provider(model: str) -> str:
    """The litellm provider serving ``model``, or a one-line error naming --model."""
    litellm = _litellm("openai")
    try:
        _, provider, _, _ = litellm.get_llm_provider(model=model)
    except Exception:  # litellm raises its BadRequestError, or others, for unknown names
        raise QlapError(
            f"--model {model}: litellm cannot tell which provider serves it; prefix the "
            f"provider, e.g. openai/{model} or anthropic/{model}"
        ) from None
    return str(provider)


def _key_env_vars(provider: str) -> tuple[str, ...]:
    special = {"anthropic": ("ANTHROPIC_API_KEY", "ANTHROPIC_AUTH_TOKEN")}
    return special.get(provider, (f"{provider.upper()}_API_KEY",))
