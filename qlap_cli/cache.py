"""A content-addressed cache of language-model replies, so experiments replay exactly.

Each request (model, messages, temperature, response format, ...) is hashed; the reply is
stored in ``<dir>/<hash[:2]>/<hash>.json`` next to the request that produced it. A rerun with
the same cache makes no network call, and a cache directory can be copied or shared so that
others replay an experiment offline. Writes go to a temporary file that is then renamed, so
concurrent threads and processes never see a half-written entry.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from qlap_cli.errors import QlapError
from qlap_cli.outputs import atomic_write_text

# Bump when the meaning of a stored entry changes, so old entries are never misread.
CACHE_FORMAT = 1


class CacheMissError(QlapError):
    """``--offline`` was asked for a reply the cache does not hold.

    Deliberately not a :class:`~qlap_cli.errors.BackendError`: a replay that silently fell back
    to physical-only updates would report different numbers, so the run stops instead.
    """


def default_cache_dir() -> Path:
    """``QLAP_CACHE_DIR``, else the platform's user cache directory plus ``qlap/llm``."""
    env = os.environ.get("QLAP_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    if sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA", Path.home() / "AppData" / "Local"))
        return base / "qlap" / "Cache" / "llm"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "qlap" / "llm"
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "qlap" / "llm"


def request_key(request: Mapping[str, Any]) -> str:
    """The hex SHA-256 of ``request`` in canonical JSON (the entry's address)."""
    blob = json.dumps(
        {"format": CACHE_FORMAT, **request},
        sort_keys=True,
        ensure_ascii=False,
        separators=(",", ":"),
    )
    # surrogatepass: a request holding text decoded from bad bytes still has one address.
    return hashlib.sha256(blob.encode("utf-8", "surrogatepass")).hexdigest()


class ReplyCache:
    """Replies on disk under ``directory``; safe to share between threads and processes."""

    def __init__(self, directory: str | Path, *, offline: bool = False, flag: str = "--cache"):
        self.directory = Path(directory).expanduser()
        self.offline = offline
        if offline:
            if not self.directory.is_dir():
                raise QlapError(
                    f"--offline: the cache directory {self.directory} does not exist; "
                    f"pass --cache DIR with recorded replies, or drop --offline"
                )
            return
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise QlapError(
                f"{flag} {self.directory}: cannot create the directory ({err.strerror}); "
                f"choose another with --cache DIR or pass --no-cache"
            ) from None
        if not os.access(self.directory, os.W_OK):
            raise QlapError(
                f"{flag} {self.directory}: is not writable; choose another with --cache DIR "
                f"or pass --no-cache"
            )

    def path(self, key: str) -> Path:
        return self.directory / key[:2] / f"{key}.json"

    def get(self, key: str) -> str | None:
        """The stored reply for ``key``, or ``None`` (an unreadable entry counts as a miss)."""
        try:
            entry = json.loads(self.path(key).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        reply = entry.get("reply") if isinstance(entry, dict) else None
        return reply if isinstance(reply, str) else None

    def put(self, key: str, request: Mapping[str, Any], reply: str) -> None:
        """Store ``reply``; two writers of one key both write the same entry, last one wins."""
        entry = {"format": CACHE_FORMAT, "request": dict(request), "reply": reply}
        atomic_write_text(self.path(key), json.dumps(entry, indent=1, ensure_ascii=False) + "\n")

    def miss(self, what: str) -> CacheMissError:
        """The error for an ``--offline`` request the cache cannot answer."""
        return CacheMissError(
            f"--offline: no cached reply for this {what} in {self.directory}; run once without "
            f"--offline to record it, or pass --cache DIR holding the recorded replies"
        )
