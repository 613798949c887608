"""Microseconds per attend + prefer call of the mock backend.

Run: ``PYTHONPATH=.:plugins python benchmarks/bench_mock.py`` from the repository root.

"cold" clears the reading caches before every call (a new utterance or ΔΦ each time, as in a
sweep); "warm" repeats one request (attend then prefer on the same request, as the
interpreter does each update). The feature-set lexicon stays cached in both: it is built once
per scenario.
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from qlap_cli.interpretation import InterpretationRequest
from qlap_cli.scenario import load_scenario
from qlap_mock import interpreter
from qlap_mock.backend import MockBackend

# The shipped CPC-3 scenario: its six features' metadata and the paper's six utterances.
SCENARIO = load_scenario(Path(__file__).resolve().parents[1] / "scenarios/driving/cpc3.yaml")
FEATURES = SCENARIO.features
UTTERANCES = (
    *SCENARIO.utterances,
    "Avoid the cone but I don't mind the puddles, and slow down a bit near the traffic.",
)
DPHI = np.array([-0.0135, -2.1488, -0.0230, 2.5771, 0.0, -0.5211])


def bench(backend: MockBackend, request: InterpretationRequest, n: int, cold: bool) -> float:
    """Mean microseconds per attend + prefer pair."""
    total = 0.0
    for _ in range(n):
        if cold:
            interpreter.clear_caches()
        start = time.perf_counter()
        gate = backend.attend(request).values["gate"]
        backend.prefer(replace(request, gate=np.array(gate)))
        total += time.perf_counter() - start
    return 1e6 * total / n


def main() -> None:
    backend = MockBackend()
    interpreter.build_lexicon(FEATURES)
    print(f"{'utterance':<60} {'cold µs':>9} {'warm µs':>9}")
    for utterance in UTTERANCES:
        request = InterpretationRequest(utterance, FEATURES, DPHI, np.ones(len(FEATURES)))
        cold = bench(backend, request, 2000, cold=True)
        warm = bench(backend, request, 2000, cold=False)
        print(f"{utterance[:60]:<60} {cold:9.1f} {warm:9.1f}")
    interpreter.build_lexicon.cache_clear()
    start = time.perf_counter()
    interpreter.build_lexicon(FEATURES)
    print(f"lexicon build for {len(FEATURES)} features (once per scenario): "
          f"{1e6 * (time.perf_counter() - start):.0f} µs")  # fmt: skip


if __name__ == "__main__":
    main()
