"""What the paper's grid asks of a language model: calls, tokens, cache hits, memory.

    python benchmarks/bench_llm_scale.py [--seeds 5] [--json]

Runs the four driving scenarios' language methods (masked, language-only, QuickLAP,
No-Context; 6 utterances × the authors' first ``--seeds`` seeds) against the tests' loopback
OpenAI-compatible server, three times: without the reply cache (every call reaches the
server: how many calls an episode makes and how long the prompts are), with an empty cache
(how many are distinct), and again with that cache (how many a rerun makes). Then one short
sweep against a server that sleeps 0.3 s per call, to read the memory of the processes
holding episodes in flight.
Tokens are counted with litellm's gpt-4o tokenizer; prices come from litellm's own price
table, which can be out of date: check the provider's page before relying on them.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from fake_openai import FakeOpenAI  # noqa: E402  (the tests' loopback server)

METHODS = "masked,language-only,quicklap,no-context"
SCENARIOS = ("c", "cp", "cpc3", "cpc4")
MODEL = "gpt-4o"


def compare(scenario: Path, server: FakeOpenAI, seeds: int, *cache: str, concurrency=8) -> None:
    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, "-m", "qlap_cli", "compare", str(scenario), "--methods", METHODS]
        cmd += ["--seed-list", f"paper:{seeds}", "--backend", "local", "--model", MODEL]
        cmd += ["--api-base", server.url, "--out", out, "--max-concurrency", str(concurrency)]
        done = subprocess.run([*cmd, *cache], capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"compare failed:\n{done.stderr[-2000:]}")


def answer_for(scenario: Path) -> dict[str, list[float]]:
    """A valid reply for the scenario's features: the cone attended, moderately sure."""
    names = [f["name"] for f in yaml.safe_load(scenario.read_text())["features"]]
    cone = [1.0 if n == "cone_distance" else 0.0 for n in names]
    return {"gate": cone, "mu": [3.0 * c for c in cone], "confidence": [0.6] * len(names)}


def tokens(messages: list[dict[str, str]]) -> int:
    import litellm

    return litellm.token_counter(model=MODEL, messages=messages)


def memory_of_children(pid: int) -> list[int]:
    """Proportional set size (bytes) of the process ``pid``'s children: their own memory plus
    their share of what they share (forked workers share most of the parent's pages)."""
    out = []
    for child in Path(f"/proc/{pid}/task/{pid}/children").read_text().split():
        try:
            rollup = Path(f"/proc/{child}/smaps_rollup").read_text()
        except OSError:
            continue
        kb = next((line.split()[1] for line in rollup.splitlines() if line.startswith("Pss:")), 0)
        out.append(int(kb) * 1024)
    return out


def worker_memory() -> int:
    """Median memory (PSS) of a worker process holding an episode that waits on the model."""
    scenario = ROOT / "scenarios" / "driving" / "c.yaml"
    samples: list[int] = []
    slow = FakeOpenAI(**answer_for(scenario), delay=0.3)
    with slow as server, tempfile.TemporaryDirectory() as o:
        cmd = [sys.executable, "-m", "qlap_cli", "compare", str(scenario), "--methods", "quicklap"]
        cmd += ["--seeds", "1", "--backend", "local", "--model", MODEL, "--api-base", server.url]
        proc = subprocess.Popen([*cmd, "--no-cache", "--out", o], stdout=subprocess.DEVNULL)
        stop = threading.Event()

        def sample() -> None:
            while not stop.wait(0.5):
                samples.extend(memory_of_children(proc.pid))

        thread = threading.Thread(target=sample)
        thread.start()
        proc.wait()
        stop.set()
        thread.join()
    return int(statistics.median(samples)) if samples else 0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    calls = distinct = rerun = 0
    prompt_tokens: list[int] = []
    reply_tokens: list[int] = []
    started = time.perf_counter()
    for name in SCENARIOS:
        scenario = ROOT / "scenarios" / "driving" / f"{name}.yaml"
        answer = answer_for(scenario)
        with FakeOpenAI(**answer) as server:
            compare(scenario, server, args.seeds, "--no-cache")
            calls += server.count()
            for r in server.requests:
                prompt_tokens.append(tokens(r.body["messages"]))
                system = r.body["messages"][0]["content"]
                reply = {"mu": answer["mu"], "confidence": answer["confidence"]}
                text = json.dumps(reply if '"mu"' in system else {"gate": answer["gate"]})
                reply_tokens.append(tokens([{"role": "assistant", "content": text}]))
        with tempfile.TemporaryDirectory() as cache:
            with FakeOpenAI(**answer) as server:
                compare(scenario, server, args.seeds, "--cache", cache)
                distinct += server.count()
            with FakeOpenAI(**answer) as server:
                compare(scenario, server, args.seeds, "--cache", cache)
                rerun += server.count()
    import litellm

    price = litellm.model_cost.get(MODEL, {})
    episodes = len(SCENARIOS) * 4 * 6 * args.seeds
    result = {
        "language_episodes": episodes,
        "calls": calls,
        "calls_per_episode": calls / episodes,
        "distinct_calls": distinct,
        "rerun_calls": rerun,
        "prompt_tokens_mean": statistics.mean(prompt_tokens),
        "prompt_tokens_max": max(prompt_tokens),
        "reply_tokens_mean": statistics.mean(reply_tokens),
        "usd_per_input_token": price.get("input_cost_per_token"),
        "usd_per_output_token": price.get("output_cost_per_token"),
        "worker_pss_bytes": worker_memory(),
        "seconds": time.perf_counter() - started,
    }
    if args.json:
        print(json.dumps(result))
        return
    for key, value in result.items():
        print(f"{key:<22} {value:.4g}" if isinstance(value, float) else f"{key:<22} {value}")


if __name__ == "__main__":
    main()
