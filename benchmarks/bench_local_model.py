"""How well a real local model does as qlap's interpreter, through the `local` backend, the way
a user runs it: `qlap parse` on the six paper utterances of driving/c (in the context of the
episode's first correction), optionally one `qlap run` episode and a small `qlap compare`.

Prints a Markdown table for docs/local-models.md, with each call's latency and
the machine's load average (the model shares the CPU with everything else running).

Either start llama-cpp-python's server here (and stop it at the end):
    python benchmarks/bench_local_model.py --gguf /path/model.gguf --server-python /venv/bin/python
or use a server that is already running (Ollama, llama-server, vLLM, ...):
    python benchmarks/bench_local_model.py --api-base http://127.0.0.1:11434/v1 --model qwen2.5:1.5b
Add --episode for one QuickLAP episode and --compare for a two-episode sweep at the default
concurrency.

Per-call cost, with the very requests a sweep sent: --requests DIR replays the first --limit
requests recorded in a reply cache (in the order they were recorded) against the server, one at
a time and then --concurrency N at a time, and prints each call's prompt and generated tokens,
the tokens the server took from its prefix cache and its prompt/decode seconds (llama-server
reports them; llama-cpp-python only the token counts), and calls per minute at each
concurrency:
    python benchmarks/bench_local_model.py --api-base http://127.0.0.1:8080/v1 \
        --model qwen2.5-coder-1.5b --requests ~/qlap-grid/cache --limit 16 --concurrency 1,2
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = "driving/c"
COMPARE_UTTERANCES = ["Steer clear of the cone.", "Stay away from construction zones."]


def qlap(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "qlap_cli", *args], capture_output=True, text=True, cwd=ROOT
    )


def load() -> str:
    return " ".join(Path("/proc/loadavg").read_text().split()[:3])


@contextmanager
def llama_cpp_server(gguf: str, python: str, alias: str):
    """llama-cpp-python's server on a free loopback port, stopped on exit."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    command = [python, "-m", "llama_cpp.server", "--model", gguf, "--model_alias", alias]
    command += ["--host", "127.0.0.1", "--port", str(port), "--n_ctx", "4096", "--n_threads", "2"]
    env = {**os.environ, "OMP_WAIT_POLICY": "PASSIVE"}
    server = subprocess.Popen(
        command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    url = f"http://127.0.0.1:{port}/v1"
    try:
        for _ in range(180):
            try:
                if httpx.get(f"{url}/models", timeout=5).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(1)
        else:
            raise SystemExit("the server did not start within 3 minutes")
        yield url
    finally:
        server.terminate()
        server.wait(timeout=60)


def first_correction() -> list[str]:
    """``--dphi`` flags for the ΔΦ of driving/c's first correction (the physical-only run)."""
    out = qlap("run", SCENARIO, "--method", "phri", "--json")
    data = json.loads(out.stdout)
    names, dphi = data["features"], data["dphi_per_update"][0]
    return [f"--dphi={n}={v:.6g}" for n, v in zip(names, dphi, strict=True)]


def parse_table(backend: list[str], dphi: list[str]) -> tuple[list[str], int]:
    """One row per paper utterance, and how many gave a valid interpretation."""
    from qlap_cli import assemble

    rows, valid = [], 0
    for words in assemble.scenario(SCENARIO).utterances:
        started = time.perf_counter()
        out = qlap("parse", words, "-s", SCENARIO, *backend, *dphi, "--no-cache", "--json")
        wall = time.perf_counter() - started
        try:
            data = json.loads(out.stdout)
        except ValueError:
            data = {"error": out.stderr.strip()}
        if "error" in data:
            said = json.dumps(data.get("trace", {}))[:80]
            rows.append(f"| {words} | no: {data['error'][:90]} {said} | | | {wall:.1f} |")
            continue
        valid += 1
        attended = [n for n, g in data["gate"].items() if g >= 0.5]
        readings = ", ".join(
            f"{n} {data['mu'][n]:+.1f} ({data['confidence'][n]:.2f})" for n in attended
        )
        lat = [sum(data["trace"][s]["latency_s"]) for s in ("attention", "preference")]
        tries = [data["trace"][s]["attempts"] for s in ("attention", "preference")]
        rows.append(
            f"| {words} | yes{'' if tries == [1, 1] else f' ({tries[0]}+{tries[1]} calls)'} "
            f"| {readings or 'none'} | {lat[0]:.1f} / {lat[1]:.1f} | {wall:.1f} |"
        )
    return rows, valid


def episode(backend: list[str]) -> str:
    with tempfile.TemporaryDirectory() as cache:
        started = time.perf_counter()
        out = qlap("run", SCENARIO, "-m", "quicklap", *backend, "--cache", cache, "--json")
        wall = time.perf_counter() - started
    try:  # a degraded result (some fallback) exits 1 but is still printed
        data = json.loads(out.stdout)
    except ValueError:
        return f"run failed: {out.stderr.strip()}"
    reasons = "; ".join(f"{f['update']}: {f['reason'][:100]}" for f in data["fallbacks"])
    return (
        f"qlap run {SCENARIO} --method quicklap: status {data.get('status', 'ok')}, "
        f"NMSE {data['nmse']:.4f}, {len(data['fallbacks'])} fallbacks"
        f"{f' ({reasons})' if reasons else ''}, {wall:.0f} s"
    )


def sweep(backend: list[str]) -> str:
    with tempfile.TemporaryDirectory() as tmp:
        words = Path(tmp) / "words.txt"
        words.write_text("\n".join(COMPARE_UTTERANCES) + "\n")
        started = time.perf_counter()
        out = qlap(
            "compare", SCENARIO, "--methods", "quicklap", "--utterances", str(words),
            "--seed-list", "674346514", *backend, "--cache", str(Path(tmp) / "cache"),
            "--out", str(Path(tmp) / "out"),
        )  # fmt: skip
        wall = time.perf_counter() - started
        results = Path(tmp) / "out" / "results.csv"
        rows = list(csv.DictReader(results.open())) if results.exists() else []
    timeouts = sum("no answer" in r.get("fallback_reasons", "") for r in rows)
    inflight = next((ln for ln in out.stdout.splitlines() if "in flight" in ln), "").strip()
    status = ", ".join(f"{r['utterance']!r} {r['status']} NMSE {r.get('nmse')}" for r in rows)
    fallbacks = sum(int(r.get("fallbacks") or 0) for r in rows)
    return (
        f"qlap compare ({len(rows)} episodes, {inflight}): exit {out.returncode}, {status}; "
        f"{fallbacks} fallbacks, {timeouts} timeouts, {wall:.0f} s"
    )


def recorded_requests(directory: Path, limit: int) -> list[dict]:
    """The first ``limit`` requests of a reply cache, oldest first (as the sweep sent them)."""
    entries = sorted(directory.glob("??/*.json"), key=lambda p: p.stat().st_mtime)
    return [json.loads(p.read_text())["request"] for p in entries[:limit]]


def send(url: str, model: str, request: dict, dialect: str) -> dict:
    """One chat completion as qlap sends it; wall seconds, token counts, server timings."""
    body = {k: request[k] for k in ("messages", "temperature", "max_tokens", "seed")}
    schema = request["reply_schema"]
    if dialect == "json_schema":
        body["response_format"] = {
            "type": "json_schema",
            "json_schema": {"name": "reply", "schema": schema, "strict": True},
        }
    else:
        body["response_format"] = {"type": "json_object", "schema": schema}
    started = time.perf_counter()
    reply = httpx.post(f"{url}/chat/completions", json={**body, "model": model}, timeout=900)
    wall = time.perf_counter() - started
    reply.raise_for_status()
    data = reply.json()
    usage, timings = data.get("usage") or {}, data.get("timings") or {}
    return {
        "wall": wall,
        "prompt_tokens": usage.get("prompt_tokens"),
        "completion_tokens": usage.get("completion_tokens"),
        "cached": timings.get("cache_n"),
        "prompt_s": timings["prompt_ms"] / 1000 if "prompt_ms" in timings else None,
        "decode_s": timings["predicted_ms"] / 1000 if "predicted_ms" in timings else None,
    }


def per_call(url: str, model: str, requests: list[dict], levels: list[int]) -> None:
    from concurrent.futures import ThreadPoolExecutor

    dialect = (
        "json_schema"
        if httpx.get(f"{url.removesuffix('/v1')}/props").is_success
        else ("json_object+schema")
    )
    print(f"\n{len(requests)} recorded requests, reply format {dialect}, load {load()}")

    def cell(x, digits=1):
        return "—" if x is None else f"{x:.{digits}f}" if isinstance(x, float) else str(x)

    for level in levels:
        started = time.perf_counter()
        with ThreadPoolExecutor(level) as pool:
            calls = list(pool.map(lambda q: send(url, model, q, dialect), requests))
        wall = time.perf_counter() - started
        if level == levels[0]:
            print(
                "\n| call | prompt tokens | from prefix cache | generated "
                "| prompt s | decode s | wall s |"
            )
            print("|---|---|---|---|---|---|---|")
            for i, c in enumerate(calls, 1):
                print(
                    f"| {i} | {cell(c['prompt_tokens'])} | {cell(c['cached'])} "
                    f"| {cell(c['completion_tokens'])} | {cell(c['prompt_s'])} "
                    f"| {cell(c['decode_s'])} | {c['wall']:.1f} |"
                )
        print(
            f"\nconcurrency {level}: {len(calls)} calls in {wall:.0f} s = "
            f"{60 * len(calls) / wall:.1f} calls/min (load {load()})"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--gguf", help="start llama-cpp-python's server on this model file")
    parser.add_argument("--server-python", default=sys.executable, help="its Python")
    parser.add_argument("--api-base", help="or use the server already running here")
    parser.add_argument("--model", default="qwen", help="the model's name on the server")
    parser.add_argument("--episode", action="store_true", help="also one qlap run episode")
    parser.add_argument("--compare", action="store_true", help="also a two-episode compare")
    parser.add_argument("--requests", type=Path, help="replay this reply cache's requests")
    parser.add_argument("--limit", type=int, default=16, help="how many of them")
    parser.add_argument("--concurrency", default="1,2", help="requests in flight, e.g. 1,2,4")
    args = parser.parse_args()
    if not args.gguf and not args.api_base:
        parser.error("give --gguf FILE (to start a server) or --api-base URL")
    if args.requests:
        with _running(args.api_base) as url:
            levels = [int(n) for n in args.concurrency.split(",")]
            per_call(url, args.model, recorded_requests(args.requests, args.limit), levels)
        return
    dphi = first_correction()
    server = (
        llama_cpp_server(args.gguf, args.server_python, args.model)
        if args.gguf
        else _running(args.api_base)
    )
    with server as url:
        backend = ["--backend", "local", "--api-base", url, "--model", args.model]
        print(f"load before: {load()}")
        rows, valid = parse_table(backend, dphi)
        print(f"\n{valid}/{len(rows)} valid interpretations; ΔΦ of the first correction: {dphi}")
        print("\n| utterance | valid | attended: μ (confidence) | LM_att / LM_pref s | parse s |")
        print("|---|---|---|---|---|")
        print("\n".join(rows))
        print(f"load after parse: {load()}")
        if args.episode:
            print(episode(backend), f"(load {load()})")
        if args.compare:
            print(sweep(backend), f"(load {load()})")


@contextmanager
def _running(url: str):
    yield url


if __name__ == "__main__":
    main()
