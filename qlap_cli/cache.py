"""A content-addressed cache of language-model replies, so experiments replay exactly.

Each request (model, messages, temperature, response format, ...) is hashed; the reply is
stored in ``<dir>/<hash[:2]>/<hash>.json`` next to the request that produced it. A rerun with
the same cache makes no network call, and a cache directory can be copied or shared so that
others replay an experiment offline. Writes go to a temporary file that is then renamed, so
concurrent threads and processes never see a half-written entry.
"""

from __future__ import annotations

import gzip
import hashlib
import json
import os
import sys
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from qlap_cli.errors import QlapError
from qlap_cli.outputs import atomic_write_text

# Bump when the meaning of a stored entry changes, so old entries are never misread.
CACHE_FORMAT = 1

#: How a packed reply set's file name ends: gzip'd JSON lines, a header line, then one entry each.
PACKED_SUFFIX = ".jsonl.gz"
PACKED_KIND = "qlap-replies"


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
        self.packed: dict[str, str] | None = None
        if self.directory.name.endswith(PACKED_SUFFIX):
            if not offline:
                raise QlapError(
                    f"{flag} {self.directory}: a packed reply set is read-only; add --offline "
                    f"to replay it, or give --cache a directory to record into"
                )
            self.header, self.packed = read_packed(self.directory, flag)
            return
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
        if self.packed is not None:
            return self.packed.get(key)
        try:
            entry = json.loads(self.path(key).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        reply = entry.get("reply") if isinstance(entry, dict) else None
        return reply if isinstance(reply, str) else None

    def put(self, key: str, request: Mapping[str, Any], reply: str) -> None:
        """Store ``reply``; two writers of one key both write the same entry, last one wins."""
        if self.packed is not None:
            return  # a packed set is only ever replayed (offline), never extended
        entry = {"format": CACHE_FORMAT, "request": dict(request), "reply": reply}
        atomic_write_text(self.path(key), json.dumps(entry, indent=1, ensure_ascii=False) + "\n")

    def miss(self, what: str) -> CacheMissError:
        """The error for an ``--offline`` request the cache cannot answer."""
        return CacheMissError(
            f"--offline: no cached reply for this {what} in {self.directory}; run once without "
            f"--offline to record it, or pass --cache DIR holding the recorded replies"
        )


def cache_entries(directory: Path) -> Iterator[tuple[str, dict[str, Any], str]]:
    """(key, request, reply) of every readable entry under a cache ``directory``, by key."""
    for path in sorted(directory.glob("??/*.json")):
        try:
            entry = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if not isinstance(entry, dict) or entry.get("format") != CACHE_FORMAT:
            continue
        request, reply = entry.get("request"), entry.get("reply")
        valid = isinstance(request, dict) and isinstance(reply, str)
        if valid and request_key(request) == path.stem:
            yield path.stem, request, reply


def pack_replies(directory: Path, out: Path, about: Mapping[str, Any]) -> int:
    """Write every entry of the cache ``directory`` to the packed reply set ``out``.

    ``about`` (model, weights' sha256, server and its settings, ...) goes into the header line
    so the set says where its replies came from. The file's bytes depend only on the entries
    and ``about`` (sorted keys, gzip without a time stamp), so re-packing the same replies
    gives the same file. Returns the number of entries.
    """
    if not out.name.endswith(PACKED_SUFFIX):
        raise QlapError(f"{out}: a packed reply set's name must end in {PACKED_SUFFIX}")
    entries = list(cache_entries(directory))
    header = {"kind": PACKED_KIND, "format": CACHE_FORMAT, "entries": len(entries), **about}
    lines = [json.dumps(header, sort_keys=True, ensure_ascii=False)]
    lines += [
        json.dumps({"key": k, "request": q, "reply": r}, sort_keys=True, ensure_ascii=False)
        for k, q, r in entries
    ]
    data = gzip.compress(("\n".join(lines) + "\n").encode("utf-8"), compresslevel=9, mtime=0)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_bytes(data)
    os.replace(tmp, out)
    return len(entries)


def read_packed(path: Path, flag: str = "--cache") -> tuple[dict[str, Any], dict[str, str]]:
    """The header and the replies by key of the packed reply set ``path``.

    Every entry's key is recomputed from its request, so an edited or corrupted entry is an
    error naming its line, never a reply credited to a request it did not answer.
    """
    try:
        lines = gzip.decompress(path.read_bytes()).decode("utf-8").splitlines()
    except FileNotFoundError:
        raise QlapError(f"{flag} {path}: no such file") from None
    except (OSError, EOFError, UnicodeDecodeError) as err:
        raise QlapError(f"{flag} {path}: not a gzip'd reply set ({err})") from None
    try:
        header = json.loads(lines[0]) if lines else None
    except ValueError:
        header = None
    if not isinstance(header, dict) or header.get("kind") != PACKED_KIND:
        raise QlapError(f"{flag} {path}: line 1 is not a {PACKED_KIND} header")
    if header.get("format") != CACHE_FORMAT:
        raise QlapError(
            f"{flag} {path}: reply-set format {header.get('format')!r}, this qlap reads "
            f"{CACHE_FORMAT}; use the qlap version named in its header"
        )
    replies: dict[str, str] = {}
    for number, line in enumerate(lines[1:], start=2):
        try:
            entry = json.loads(line)
            key, request, reply = entry["key"], entry["request"], entry["reply"]
            valid = isinstance(reply, str) and request_key(request) == key
        except (ValueError, KeyError, TypeError, AttributeError):
            valid = False
        if not valid:
            raise QlapError(
                f"{flag} {path}: line {number} is not a valid entry (key, request, reply)"
            )
        replies[key] = reply
    if len(replies) != header.get("entries"):
        raise QlapError(
            f"{flag} {path}: the header promises {header.get('entries')} entries, "
            f"the file holds {len(replies)}; the file is truncated or edited"
        )
    return header, replies
