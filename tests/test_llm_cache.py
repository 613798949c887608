"""The reply cache: stable addresses, and one directory shared by many threads and processes
with nothing half-written or lost. Needs no litellm."""

import gzip
import multiprocessing
import sys
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import pytest

from qlap_cli.cache import ReplyCache, default_cache_dir, pack_replies, request_key
from qlap_cli.errors import QlapError


def test_the_address_depends_on_content_not_key_order():
    a = {"model": "m", "messages": [{"role": "user", "content": "hi"}], "temperature": 0.1}
    b = dict(reversed(list(a.items())))
    assert request_key(a) == request_key(b)
    assert request_key(a) != request_key({**a, "temperature": 0.3})
    assert request_key(a) != request_key({**a, "model": "other"})
    assert len(request_key(a)) == 64


def test_an_unreadable_entry_is_a_miss_and_is_rewritten(tmp_path):
    cache = ReplyCache(tmp_path)
    key = request_key({"q": 1})
    cache.path(key).parent.mkdir(parents=True)
    cache.path(key).write_text("{half a file")
    assert cache.get(key) is None
    cache.put(key, {"q": 1}, "answer")
    assert cache.get(key) == "answer"


@pytest.mark.skipif(sys.platform in ("win32", "darwin"), reason="XDG layout is Linux's")
def test_default_directory_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("QLAP_CACHE_DIR", str(tmp_path / "here"))
    assert default_cache_dir() == tmp_path / "here"
    monkeypatch.delenv("QLAP_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_cache_dir() == tmp_path / "xdg" / "qlap" / "llm"


def test_offline_needs_the_directory_to_exist(tmp_path):
    with pytest.raises(QlapError, match="--offline: the cache directory .* does not exist"):
        ReplyCache(tmp_path / "missing", offline=True)


def hammer(directory, worker, rounds=40):
    """Write and read shared and private keys; every read must be a whole reply or nothing."""
    cache = ReplyCache(directory)
    bad = []
    for i in range(rounds):
        shared = request_key({"shared": i % 5})
        cache.put(shared, {"shared": i % 5}, f"shared reply {i % 5} " + "x" * 5000)
        own = request_key({"worker": worker, "i": i})
        cache.put(own, {"worker": worker, "i": i}, f"reply {worker}/{i}")
        got = cache.get(shared)
        if got != f"shared reply {i % 5} " + "x" * 5000:
            bad.append(got)
        if cache.get(own) != f"reply {worker}/{i}":
            bad.append(own)
    return bad


def test_a_cache_directory_is_safe_under_threads_and_processes(tmp_path):
    with ThreadPoolExecutor(8) as threads:
        futures = [threads.submit(hammer, tmp_path, w) for w in range(8)]
        assert [bad for f in futures for bad in f.result()] == []
    with ProcessPoolExecutor(3, mp_context=multiprocessing.get_context("spawn")) as processes:
        futures = [processes.submit(hammer, tmp_path, 100 + w) for w in range(3)]
        assert [bad for f in futures for bad in f.result()] == []
    assert not list(tmp_path.rglob("*.tmp"))
    assert len(list(tmp_path.rglob("*.json"))) == 5 + 8 * 40 + 3 * 40


def recorded(directory, n=3):
    cache = ReplyCache(directory)
    for i in range(n):
        cache.put(request_key({"q": i}), {"q": i}, f"answer {i}")
    return directory


def test_a_packed_reply_set_replays_every_entry_offline(tmp_path):
    out = tmp_path / "set.jsonl.gz"
    assert pack_replies(recorded(tmp_path / "dir"), out, {"model": "m", "sha256": "ab"}) == 3
    cache = ReplyCache(out, offline=True)
    assert [cache.get(request_key({"q": i})) for i in range(3)] == [f"answer {i}" for i in range(3)]
    assert cache.get(request_key({"q": 9})) is None
    assert cache.header["model"] == "m" and cache.header["entries"] == 3
    # Same replies, same bytes: a re-pack does not show up as a change in git.
    again = tmp_path / "again.jsonl.gz"
    pack_replies(tmp_path / "dir", again, {"model": "m", "sha256": "ab"})
    assert again.read_bytes() == out.read_bytes()


def test_a_packed_set_is_read_only(tmp_path):
    out = tmp_path / "set.jsonl.gz"
    pack_replies(recorded(tmp_path / "dir"), out, {})
    with pytest.raises(QlapError, match=r"--cache .*set.jsonl.gz: a packed reply set is read-only"):
        ReplyCache(out)


def test_an_edited_entry_is_refused_by_line(tmp_path):
    out = tmp_path / "set.jsonl.gz"
    pack_replies(recorded(tmp_path / "dir"), out, {})
    lines = gzip.decompress(out.read_bytes()).decode().splitlines()
    lines[2] = lines[2].replace('"q": 1', '"q": 7')
    out.write_bytes(gzip.compress("\n".join(lines).encode()))
    with pytest.raises(QlapError, match="line 3 is not a valid entry"):
        ReplyCache(out, offline=True)


def test_a_truncated_set_is_refused(tmp_path):
    out = tmp_path / "set.jsonl.gz"
    pack_replies(recorded(tmp_path / "dir"), out, {})
    lines = gzip.decompress(out.read_bytes()).decode().splitlines()
    out.write_bytes(gzip.compress("\n".join(lines[:-1]).encode()))
    with pytest.raises(QlapError, match="promises 3 entries, the file holds 2"):
        ReplyCache(out, offline=True)
    out.write_bytes(b"not gzip")
    with pytest.raises(QlapError, match="not a gzip'd reply set"):
        ReplyCache(out, offline=True)
