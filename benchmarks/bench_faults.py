"""What hostile or dead language servers cost qlap: time, memory and CPU, each bounded.

1. A `qlap compare` of 24 QuickLAP episodes (scenario C, 4 corrections each) against an
   endpoint nothing listens on, with the default timeout and retries, without the circuit
   breaker (QLAP_LLM_BREAKER=0) and with it (the default).
2. Peak memory (max RSS) of `qlap parse` against a server whose gzip reply expands to 1 GiB,
   beside the same command against a well-behaved server.
3. CPU time to reject or extract the JSON object of replies made of `{`, beside the greedy
   regex qlap used before (quadratic).

Usage: python benchmarks/bench_faults.py
"""

from __future__ import annotations

import os
import re
import resource
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from fake_openai import FakeOpenAI, Fault, gzip_bomb  # noqa: E402  (the tests' loopback server)

from qlap_cli.chat import parse_reply  # noqa: E402
from qlap_cli.errors import InterpretationError  # noqa: E402

GOOD = {"gate": [0, 0, 0, 1], "mu": [0, 0, 0, 3.0], "confidence": [0.2, 0.2, 0.2, 0.9]}


def qlap(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "qlap_cli", *args],
        capture_output=True,
        text=True,
        env={**os.environ, **(env or {})},
    )


def dead_url() -> str:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return f"http://127.0.0.1:{sock.getsockname()[1]}/v1"


def dead_sweep(breaker: str, backend: str = "local") -> tuple[float, str]:
    with tempfile.TemporaryDirectory() as out:
        started = time.perf_counter()
        done = qlap(
            *("compare", str(ROOT / "scenarios" / "driving" / "c.yaml"), "--methods", "quicklap"),
            *("--seeds", "4", "-b", backend, "--model", "m", "--api-base", dead_url()),
            *("--no-cache", "--out", out, "--max-concurrency", "8", "--workers", "8"),
            env={"QLAP_LLM_BREAKER": breaker},
        )
        wall = time.perf_counter() - started
    return wall, (done.stderr.strip().splitlines() or ["ok"])[-1]


def peak_rss_mb(fault: Fault | None) -> tuple[float, str]:
    """Max RSS of one `qlap parse` child against a server answering with ``fault``."""
    with FakeOpenAI(**GOOD) as server:
        server.always = fault
        before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        done = qlap(
            *("parse", "Steer clear of the cone.", "-s", "driving/c", "-b", "local"),
            *("--model", "m", "--api-base", server.url, "--no-cache"),
            env={"QLAP_LLM_RETRIES": "0"},
        )
        after = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    # RUSAGE_CHILDREN keeps the largest child so far; each call here is larger or equal.
    return max(before, after) / 1024, (done.stderr.strip() or "ok")[:110]


def cpu(func, *args) -> float:
    started = time.process_time()
    func(*args)
    return time.process_time() - started


def reject(text: str) -> None:
    try:
        parse_reply(text)
    except InterpretationError:
        pass


def main() -> None:
    print("dead endpoint, 24 episodes × 4 corrections (timeout 120 s, 3 retries):")
    for label, breaker in (("no breaker", "0"), ("breaker (5 failures)", "5")):
        wall, line = dead_sweep(breaker)
        print(f"  {label:22s} {wall:6.1f} s   {line[:100]}")
    wall, _ = dead_sweep("5", backend="mock")
    print(f"  {'mock backend (floor)':22s} {wall:6.1f} s   the same sweep's simulation alone")

    normal, _ = peak_rss_mb(None)
    bomb_bytes = gzip_bomb(1 << 30)
    bomb, line = peak_rss_mb(Fault(body=bomb_bytes, headers=(("Content-Encoding", "gzip"),)))
    print(
        f"gzip bomb ({len(bomb_bytes) / 1e6:.1f} MB → 1 GiB): peak RSS {bomb:.0f} MB "
        f"(a normal reply: {normal:.0f} MB)   {line}"
    )

    old = re.compile(r"\{.*\}", re.DOTALL)
    for n in (10_000, 20_000, 40_000):
        print(f"old greedy regex on {n:>7} '{{': {cpu(old.search, '{' * n):8.3f} s CPU")
    print(
        f"parse_reply on 400000 '{{' (too long):   {cpu(reject, '{' * 400_000) * 1e3:8.3f} ms CPU"
    )
    print(f"parse_reply on  99999 '{{' (extracted):  {cpu(reject, '{' * 99_999) * 1e3:8.3f} ms CPU")
    deep = '{"gate": ' + "[" * 49_000 + "]" * 49_000 + "}"
    print(f"parse_reply on 98000 nested brackets:   {cpu(reject, deep) * 1e3:8.3f} ms CPU")


if __name__ == "__main__":
    main()
