"""API keys for network language backends, stored in the user's qlap directory.

Keys live in ``keys.json`` under ``QLAP_USER_PATH`` (default: ``typer.get_app_dir("qlap")``),
readable only by the user. A backend looks up the key stored for its provider first, then the
provider's usual environment variable (``OPENAI_API_KEY``, ``ANTHROPIC_API_KEY``, ...), as
simonw/llm does. No command ever prints a key.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
from collections.abc import Iterable
from pathlib import Path

import typer

from qlap_cli.errors import BackendError, QlapError

KEYS_FILE = "keys.json"
# Environment variables whose values are secrets a client library may read on its own.
_SECRET_NAME = re.compile(r"KEY|TOKEN|SECRET|PASSWORD", re.IGNORECASE)


class MissingKeyError(BackendError):
    """A backend needs an API key and neither a stored key nor the environment has one."""

    def __init__(self, backend: str, provider: str, env_vars: list[str]) -> None:
        # litellm lists every variable a provider needs (Azure needs three), so "and".
        env = " and ".join(env_vars) or f"{provider.upper()}_API_KEY"
        super().__init__(
            f"the {backend} backend needs an API key for {provider}: set {env}, "
            f"or run `qlap keys set {provider}`"
        )


def user_dir() -> Path:
    """The directory for qlap's user files (``QLAP_USER_PATH`` overrides the default)."""
    env = os.environ.get("QLAP_USER_PATH")
    return Path(env).expanduser() if env else Path(typer.get_app_dir("qlap"))


def keys_path() -> Path:
    return user_dir() / KEYS_FILE


def load_keys() -> dict[str, str]:
    """Every stored key by name; an absent file means none."""
    path = keys_path()
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return {}
    except (OSError, ValueError):
        raise QlapError(
            f"{path}: not a readable JSON object of keys; fix it, or delete it and run "
            f"`qlap keys set NAME` again"
        ) from None
    if not isinstance(data, dict):
        raise QlapError(f"{path}: must be a JSON object of name: key; fix or delete it")
    return {str(k): v for k, v in data.items() if isinstance(v, str)}


def stored_key(name: str) -> str | None:
    return load_keys().get(name) or None


def set_key(name: str, value: str) -> Path:
    """Store ``value`` as key ``name``; the file is written atomically with mode 600."""
    keys = load_keys()
    keys[name] = value
    path = keys_path()
    path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{KEYS_FILE}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o600)  # before any secret is written
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            json.dump(keys, handle, indent=2)
            handle.write("\n")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def known_secrets() -> list[str]:
    """Every stored key and every secret-looking environment value (8 characters or more)."""
    try:
        stored = list(load_keys().values())
    except QlapError:  # an unreadable keys.json holds nothing we could scrub
        stored = []
    env = [v for k, v in os.environ.items() if _SECRET_NAME.search(k) and len(v) >= 8]
    return [s for s in stored + env if len(s) >= 8]


def scrub(text: str, secrets: Iterable[str] | None = None) -> str:
    """``text`` with each of ``secrets`` (default: :func:`known_secrets`) replaced by ``***``.

    Every file qlap writes and every reply a backend returns passes through here, so a server
    that echoes the key never gets it into a result, a trace or the shared reply cache.
    """
    for secret in sorted(known_secrets() if secrets is None else secrets, key=len, reverse=True):
        if secret in text:
            text = text.replace(secret, "***")
    return text


def resolve_key(provider: str, env_vars: list[str] | tuple[str, ...] = ()) -> str | None:
    """The stored key for ``provider``, else the first of ``env_vars`` that is set."""
    key = stored_key(provider)
    if key:
        return key
    for var in env_vars or (f"{provider.upper()}_API_KEY",):
        if os.environ.get(var):
            return os.environ[var]
    return None
