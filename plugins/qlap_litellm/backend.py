"""What the ``openai`` and ``local`` backends share: :class:`LiteLLMBackend`, a chat backend
on litellm.

Prompt rendering, reply repair, validation and the retry-on-bad-reply live in
:class:`~qlap_cli.chat.ChatBackend`; this class adds the transport: a reply constrained to the
stage's JSON schema in the server's own dialect (:mod:`qlap_litellm.dialects`), a seed and a
token limit, a wall-clock deadline per request and bounded replies (:mod:`qlap_litellm.transport`,
the HTTP client handed to litellm), retries bounded in count and time with capped backoff on
429/5xx/timeouts (what failed: :mod:`qlap_litellm.failures`), a circuit breaker per endpoint,
a content-addressed cache of validated replies, and key scrubbing. A backend's settings never
change after construction, so one object may serve many episodes in parallel threads;
per-call bookkeeping and what was learnt about an endpoint live in
:data:`qlap_litellm.state.STATE`. The backends themselves: :mod:`qlap_litellm.hosted`
(``openai``) and :mod:`qlap_litellm.local` (``local``).
"""

from __future__ import annotations

import itertools
import os
import random
import re
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, ClassVar

from qlap_cli.api import (
    BackendError,
    ChatBackend,
    InterpretationRequest,
    QlapError,
    ReplyCache,
    ReplyFormat,
    StageResult,
    default_cache_dir,
    known_secrets,
    request_key,
    scrub,
)
from qlap_litellm import failures
from qlap_litellm.dialects import REPLY_DIALECTS, rejects_format, reply_params
from qlap_litellm.settings import (
    DEFAULT_BREAKER,
    MAX_BACKOFF_S,
    MAX_RETRIES,
    MAX_TIMEOUT_S,
    env_number,
    redact_url,
)
from qlap_litellm.state import STATE

_SECRET_SHAPE = re.compile(r"\bsk-[A-Za-z0-9_\-]{6,}|Bearer\s+\S+", re.IGNORECASE)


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
        self.timeout = timeout or env_number(
            "QLAP_LLM_TIMEOUT", self.default_timeout, most=MAX_TIMEOUT_S
        )
        self.max_retries = int(
            max_retries
            if max_retries is not None
            else env_number(
                "QLAP_LLM_RETRIES", self.default_retries, integer=True, most=MAX_RETRIES
            )
        )
        self.breaker = int(env_number("QLAP_LLM_BREAKER", DEFAULT_BREAKER, integer=True, most=1000))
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
        token = STATE.calls.set(calls)
        try:
            result = stage(request)
        finally:
            STATE.calls.reset(token)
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
                response = STATE.litellm(self.name).completion(
                    **params,
                    **reply_params(dialect, reply),
                    api_key=self._api_key,
                    api_base=self.api_base,
                    timeout=self.timeout,
                    max_retries=0,  # retries are ours (below), so the client must not add its own
                    drop_params=True,  # e.g. providers without a JSON reply format
                    client=self._client(),
                )
            except Exception as err:
                if i + 1 < len(dialects) and rejects_format(err):
                    continue  # this server does not take that way of asking for JSON
                raise
            if reply is not None:
                with STATE.dialect_lock:
                    STATE.dialects[self._endpoint] = dialect
            return response.choices[0].message.content or ""
        raise AssertionError("unreachable")

    def _dialects(self, reply: ReplyFormat | None) -> tuple[str, ...]:
        """The reply dialects to try, from the one this endpoint last accepted."""
        if reply is None:
            return REPLY_DIALECTS[REPLY_DIALECTS.index("json_object") :]
        with STATE.dialect_lock:
            first = STATE.dialects.get(self._endpoint, self.preferred_dialect)
        return REPLY_DIALECTS[REPLY_DIALECTS.index(first) :]

    @property
    def _endpoint(self) -> str:
        return self.api_base or self.provider_label()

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
        calls = STATE.calls.get()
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
        with STATE.dialect_lock:
            dialect = STATE.dialects.get(self._endpoint)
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
        calls = STATE.calls.get()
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

        endpoint = redact_url(self.api_base) or self.provider_label()
        failure: BackendError | None = None
        timeouts = 0
        for attempt in itertools.count(1):
            blocked = STATE.breaker.blocked(endpoint, self.breaker)
            if blocked:
                raise failure or BackendError(f"{self.name} backend: {endpoint}: {blocked}")
            try:
                with transport.deadline(self.timeout):
                    reply = call()
            except QlapError:
                raise
            except Exception as err:  # the client's errors, never a crash of the episode
                STATE.breaker.failed(endpoint, self.breaker, failures.label(err))
                failure = BackendError(failures.explain(self, err, attempt))
                # A timed-out request may still be computing on the server: retrying it again
                # and again only queues the same work behind itself.
                timeouts += failures.kind(err) == "timeout"
                patient = self.timeout_retries is None or timeouts <= self.timeout_retries
                if failures.retryable(err) and attempt <= self.max_retries and patient:
                    time.sleep(min(self._delay(attempt, err), self.timeout))
                    continue
                raise failure from None
            STATE.breaker.succeeded(endpoint)
            return self.scrub(reply), attempt
        raise AssertionError("unreachable")

    def _delay(self, attempt: int, err: Exception) -> float:
        """The server's Retry-After (seconds or a date) if it sent a usable one, else
        exponential backoff with jitter; either way within [0, MAX_BACKOFF_S]."""
        response = getattr(err, "response", None)
        headers = getattr(response, "headers", None) or {}
        asked = failures.retry_after(headers.get("retry-after"))
        if asked is None:
            asked = self.backoff * 2 ** min(attempt - 1, 16) * random.uniform(0.5, 1.5)
        return min(max(asked, 0.0), MAX_BACKOFF_S)

    def scrub(self, text: str) -> str:
        """``text`` with every known secret, key-shaped string and URL password removed."""
        text = scrub(text, self._secrets)
        return redact_url(_SECRET_SHAPE.sub("***", text))

    # -- how messages name things (each backend says it its own way) -------------------
    def provider_label(self) -> str:
        """Where the requests go when there is no api base: the model's provider."""
        return self.model.split("/", 1)[0] if "/" in self.model else "the provider"

    def model_label(self) -> str:
        """The model's name as the server knows it."""
        return self.model

    def key_fix(self) -> str:
        """What to do about a rejected API key."""
        return "check the key"
