"""A litellm backend's settings, checked where they come in: the limits, numbers from the
environment, ``--api-base``, header values, and which provider (and key variable) serves a
model. Every bad value is a one-line error naming the flag or variable."""

from __future__ import annotations

import math
import os
import re
import urllib.parse

from qlap_cli.api import QlapError
from qlap_litellm.state import STATE

OLLAMA_API_BASE = "http://127.0.0.1:11434/v1"
MAX_BACKOFF_S = 30.0  # no wait between two attempts is longer, whatever a server's Retry-After
MAX_RETRIES = 10
MAX_TIMEOUT_S = 3600.0
DEFAULT_BREAKER = 5  # failed attempts in a row before an endpoint is no longer called

_URL_USER = re.compile(r"(https?://)[^/@\s]+@")


def env_number(name: str, default: float, *, integer: bool = False, most: float) -> float:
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


def check_api_base(api_base: str | None) -> str | None:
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


def check_header_value(value: str, name: str) -> str:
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


def provider_of(model: str) -> str:
    """The litellm provider serving ``model``, or a one-line error naming --model."""
    litellm = STATE.litellm("openai")
    try:
        _, name, _, _ = litellm.get_llm_provider(model=model)
    except Exception:  # litellm raises its BadRequestError, or others, for unknown names
        raise QlapError(
            f"--model {model}: litellm cannot tell which provider serves it; prefix the "
            f"provider, e.g. openai/{model} or anthropic/{model}"
        ) from None
    return str(name)


def key_env_vars(provider: str) -> tuple[str, ...]:
    special = {"anthropic": ("ANTHROPIC_API_KEY", "ANTHROPIC_AUTH_TOKEN")}
    return special.get(provider, (f"{provider.upper()}_API_KEY",))
