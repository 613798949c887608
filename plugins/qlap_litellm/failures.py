"""What a failed request was, whether it is worth another attempt, and the one line that says
so: litellm wraps openai's errors, which wrap httpx's (and transport.py's), so a failure is
read from the whole chain, by class name, never by importing the client libraries."""

from __future__ import annotations

import email.utils
import math
import re
import time
from typing import TYPE_CHECKING, Any

from qlap_litellm.settings import redact_url

if TYPE_CHECKING:
    from qlap_litellm.backend import LiteLLMBackend

_LITELLM_PREFIX = re.compile(r"^(litellm\.\w+:\s*)?(\w+Error:\s*)?(\w+Exception\s*-\s*)?")
# A local source path (litellm puts its own traceback into some messages).
_SOURCE_PATH = re.compile(r"""(?:[A-Za-z]:)?[\\/][^\s"',]*[\\/]([^\s"'\\/,]+\.py)""")


def plain(text: str) -> str:
    """An error message for one line: on one line, without any traceback litellm appended,
    and with source paths cut to their file names (no local paths in results)."""
    text = " ".join(text.split())
    text = text.split("Traceback (most recent call last)", 1)[0].rstrip(" ,:;")
    return _SOURCE_PATH.sub(r"\1", text)


def chain(err: BaseException) -> list[BaseException]:
    """``err`` and the exceptions it wraps (litellm wraps openai's, which wrap httpx's)."""
    out: list[BaseException] = []
    while err is not None and err not in out and len(out) < 12:
        out.append(err)
        err = err.__cause__ or err.__context__
    return out


def root(err: BaseException) -> BaseException:
    return chain(err)[-1]


def _named(err: BaseException, name: str) -> BaseException:
    """The exception of class ``name`` that ``err`` wraps (one of transport.py's)."""
    return next(e for e in chain(err) if type(e).__name__ == name)


def kind(err: Exception) -> str:
    """What kind of failure ``err`` is: oversized, redirect, not-chat, encoding, key, model,
    timeout, connection, rate, server, other."""
    kinds = {type(e).__name__ for e in chain(err)}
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


def retryable(err: Exception) -> bool:
    """Rate limits, timeouts, lost connections and server errors are worth another try."""
    return kind(err) in ("timeout", "connection", "rate", "server", "not-chat")


def retry_after(value: Any) -> float | None:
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


def label(err: Exception) -> str:
    """A few words for what went wrong, for the circuit breaker's message."""
    failure = kind(err)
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
    from qlap_litellm.transport import MAX_REPLY_BYTES  # httpx: imported when a request fails

    return MAX_REPLY_BYTES


def explain(backend: LiteLLMBackend, err: Exception, attempts: int) -> str:
    """One line saying what failed on ``backend`` and what to do about it."""
    failure = kind(err)
    # The server's own words are in litellm's message; a refused connection only at the root.
    source = root(err) if failure == "connection" else err
    detail = _LITELLM_PREFIX.sub("", plain(str(source)))
    detail = backend.scrub(detail)[:160] or type(err).__name__
    code = getattr(err, "status_code", None)
    where = redact_url(backend.api_base) or backend.provider_label()
    tries = f"after {attempts} attempt{'s' if attempts > 1 else ''}"
    head = f"{backend.name} backend:"
    if failure == "key":
        return f"{head} {where} rejected the API key (HTTP {code}); {backend.key_fix()}"
    if failure == "model":
        return f"{head} {where} has no model '{backend.model_label()}' (HTTP 404); check --model"
    if failure == "timeout":
        return (
            f"{head} no answer from {where} within {backend.timeout:g} s {tries}; "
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
        what = backend.scrub(str(_named(err, "NotAChatCompletion")))
        return (
            f"{head} {where} answered {what}, not a chat completion; check that --api-base "
            "is an OpenAI-compatible server's /v1"
        )
    if failure == "redirect":
        moved = backend.scrub(str(_named(err, "CrossHostRedirect")))
        return f"{head} {where}: {moved}; set --api-base to that server if you mean to use it"
    status = f"HTTP {code}" if code else type(err).__name__
    return f"{head} {where} failed ({status}) {tries}: {detail}"
