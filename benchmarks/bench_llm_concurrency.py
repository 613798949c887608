"""Episodes whose language model answers slowly overlap their waits: a `qlap compare` of 24
driving episodes (scenario C, 4 interventions, 2 model calls each) against a loopback
OpenAI-compatible server that sleeps before every answer.

Prints the sweep's wall time beside the serial sum of the calls' latencies (what the sweep
would spend waiting if its calls ran one after another), and beside the wall time of the same
sweep against an instant server (the simulation's own cost, which waiting cannot hide).
Usage: python benchmarks/bench_llm_concurrency.py [--delay 0.5] [--max-concurrency 8]
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from fake_openai import FakeOpenAI  # noqa: E402  (the tests' loopback server)

SEEDS = 4  # × the paper's 6 utterances = 24 QuickLAP episodes


def sweep(delay: float, max_concurrency: int) -> tuple[float, FakeOpenAI, list[dict]]:
    """Wall time of the compare, the server (its counters) and the result rows."""
    answer = {"gate": [0, 0, 0, 1], "mu": [0, 0, 0, 3.0], "confidence": [0.2, 0.2, 0.2, 0.9]}
    with FakeOpenAI(**answer, delay=delay) as server, tempfile.TemporaryDirectory() as tmp:
        cmd = [
            sys.executable,
            "-m",
            "qlap_cli",
            "compare",
            str(ROOT / "scenarios" / "driving" / "c.yaml"),
            "--methods",
            "quicklap",
            "--seeds",
            str(SEEDS),
            "--backend",
            "local",
            "--model",
            "bench",
            "--api-base",
            server.url,
            "--no-cache",  # every call must reach the server
            "--max-concurrency",
            str(max_concurrency),
            "--out",
            tmp,
        ]
        started = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - started
        if done.returncode != 0:
            sys.exit(f"compare failed:\n{done.stderr[-2000:]}")
        with (Path(tmp) / "results.csv").open(newline="") as handle:
            rows = list(csv.DictReader(handle))
    return wall, server, rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--delay", type=float, default=0.5, help="seconds per request")
    parser.add_argument("--max-concurrency", type=int, default=8)
    args = parser.parse_args()
    wall, server, rows = sweep(args.delay, args.max_concurrency)
    # The same sweep against an instant server: the cost that is not waiting (simulation,
    # imports, figures), bounded by the machine's cores.
    instant, _, _ = sweep(0.0, args.max_concurrency)
    fallbacks = sum(int(r["fallbacks"]) for r in rows)
    print(
        f"{len(rows)} episodes, {server.count()} requests at {args.delay:g} s each, "
        f"--max-concurrency {args.max_concurrency}, {fallbacks} fallbacks"
    )
    print(f"serial sum of call latencies:     {server.busy_s:6.1f} s")
    print(f"wall time of the sweep:           {wall:6.1f} s")
    print(f"same sweep, instant server:       {instant:6.1f} s")
    print(f"waiting added to the wall time:   {wall - instant:6.1f} s")
    print(f"most requests in flight at once:  {server.max_in_flight}")


if __name__ == "__main__":
    main()
