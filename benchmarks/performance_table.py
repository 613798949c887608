"""docs/performance.md's table (simulation, sweeps, CLI), measured by the bench scripts.

    python benchmarks/performance_table.py [--before REV] [--repeat 5] [--docs]

``--before REV`` also times the driving episode and its split on an older revision (extracted
with ``git archive``, run first on PYTHONPATH), for the "was" figures; ``--docs`` writes the
table into docs/performance.md between its markers. The fault and play-window rows are
``bench_faults.py``'s and ``bench_play.py``'s. Timings are best-of-N wall times; on a shared
machine run it when the load is low (the load average is printed with the table).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from bench_llm_concurrency import sweep as llm_sweep
from bench_mock import DPHI, FEATURES, UTTERANCES, bench
from readme_tables import markdown_table, replace_table
from sweeps import run_compare

from qlap_cli.interpretation import InterpretationRequest
from qlap_mock import interpreter
from qlap_mock.backend import MockBackend

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
# What the qlap command sets (qlap_cli/cli/__init__.py), so in-process benchmarks measure it too.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def bench_json(script: str, *args: str, tree: Path | None = None) -> object:
    """A bench script's ``--json`` output, run on this checkout or on the source ``tree``."""
    env = dict(os.environ)
    cwd = None
    if tree is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(tree), str(tree / "plugins")])
        cwd = tree  # so that nothing of this checkout shadows the old modules
    cmd = [sys.executable, str(HERE / script), *args, "--json"]
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=cwd, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def best_wall(cmd: Sequence[str], repeat: int) -> float:
    """Best wall seconds of a whole command."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=True, cwd=ROOT)
        times.append(time.perf_counter() - start)
    return min(times)


def ms_range(values: Sequence[float]) -> str:
    """``8–10 ms`` (``9 ms`` when both ends round alike), in seconds from one second up."""
    lo, hi = min(values), max(values)
    ends = [f"{v * 1e3:.0f}" for v in (lo, hi)] if lo < 1 else [f"{v:.2f}" for v in (lo, hi)]
    unit = "ms" if lo < 1 else "s"
    return f"{ends[0]} {unit}" if ends[0] == ends[1] else f"{ends[0]}–{ends[1]} {unit}"


def shares(split: dict, top: int = 5) -> str:
    parts, wall = split["parts"], split["wall"]
    return ", ".join(f"{k} {v / wall:.0%}" for k, v in list(parts.items())[:top])


def quick_start_grid(*extra: str) -> tuple[float, int]:
    """Wall seconds and result rows of the README's quick-start grid, as one command."""
    args = [
        *sorted(str(p) for p in (ROOT / "scenarios" / "driving").glob("*.yaml")),
        *("--methods", "phri,masked,language-only,quicklap,no-context", "--utterances", "paper"),
        *("--seed-list", "paper", "--backend", "mock", *extra),
    ]
    with tempfile.TemporaryDirectory() as tmp:
        sweep = run_compare(args, Path(tmp))
    return sweep.wall_s, len(sweep.rows)


def old_tree(rev: str, into: Path) -> Path:
    archive = subprocess.run(["git", "archive", rev], cwd=ROOT, capture_output=True, check=True)
    path = into / rev
    path.mkdir()
    archive_file = into / "tree.tar"
    archive_file.write_bytes(archive.stdout)
    with tarfile.open(archive_file) as tar:
        tar.extractall(path, filter="data")
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", metavar="REV", help="Also time the driving episode at REV.")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument(
        "--docs",
        "--readme",
        dest="docs",
        action="store_true",
        help="write the table into docs/performance.md",
    )
    args = parser.parse_args()
    r = str(args.repeat)
    rows: list[tuple[str, str, str]] = []

    episodes = bench_json("bench_driving.py", "--repeat", r)
    split = bench_json("bench_driving_split.py", "--repeat", r)
    lbfgs = bench_json("bench_driving.py", "--repeat", "1", "--optimizer", "lbfgs")
    was = was_split = ""
    if args.before:
        with tempfile.TemporaryDirectory() as tmp:
            tree = old_tree(args.before, Path(tmp))
            old = bench_json("bench_driving.py", "--repeat", "2", tree=tree)
            old_split = bench_json("bench_driving_split.py", "--repeat", "2", tree=tree)
        was = f"; at {args.before}: {ms_range([e['best'] for e in old])}"
        was_split = f"; at {args.before} ({old_split['wall'] * 1e3:.0f} ms): {shares(old_split)}"
    rows.append(
        (
            "one 440-step driving episode, in process (C, CP, CPC-3, CPC-4)",
            f"{ms_range([e['best'] for e in episodes])} best, "
            f"{ms_range([e['mean'] for e in episodes])} mean{was}",
            "`bench_driving.py`",
        )
    )
    rows.append(
        (
            "where a CPC-4 episode's time goes (robot/expert MPC, world, features, loop)",
            f"{split['wall'] * 1e3:.0f} ms: {shares(split)}{was_split}",
            "`bench_driving_split.py`",
        )
    )
    checks = [e["checks"] for e in episodes]
    share = max(e["checks"] / e["checked"] for e in episodes)
    rows.append(
        (
            "the same episodes as every command runs them: plugin-boundary checks on (shape "
            "and finiteness of every `features()`/`plan()` answer)",
            f"{ms_range([e['checked'] for e in episodes])} best; the checks themselves "
            f"{ms_range(checks)} of an episode (up to {share:.0%})",
            "`bench_driving.py` (`checked s`, `checks ms`)",
        )
    )
    rows.append(
        (
            "the same episodes with `planner.optimizer: lbfgs` (scipy's L-BFGS-B per plan)",
            f"{ms_range([e['best'] for e in lbfgs])}",
            "`bench_driving.py --optimizer lbfgs`",
        )
    )
    qlap = [sys.executable, "-m", "qlap_cli"]
    run_cmd = [*qlap, "run", "scenarios/driving/cpc4.yaml", "--method", "phri"]
    rows.append(
        (
            "`qlap run scenarios/driving/cpc4.yaml --method phri`, whole command",
            f"{best_wall(run_cmd, 3):.2f} s",
            "this script",
        )
    )
    wall, grid_rows = min(quick_start_grid() for _ in range(2))
    ray_wall, _ = quick_start_grid("--executor", "ray")
    rows.append(
        (
            "the quick-start grid (500 episodes, each replayed once more, mock), whole command",
            f"{wall:.1f} s ({grid_rows} rows); with `--executor ray` "
            f"(a local Ray started for it): {ray_wall:.1f} s",
            "this script",
        )
    )
    robot = bench_json("bench_robosuite.py", "--repeat", "2", "--split")
    rows.append(
        (
            "one robosuite two-block episode (after the first)",
            f"{robot['best']:.2f} s (first in a process: {robot['first']:.1f} s); "
            f"{shares(robot['split'], 4)}",
            "`bench_robosuite.py --split`",
        )
    )
    mock = MockBackend()
    interpreter.build_lexicon(FEATURES)
    requests = [InterpretationRequest(u, FEATURES, DPHI, DPHI * 0 + 1) for u in UTTERANCES]
    cold = [bench(mock, q, 2000, cold=True) for q in requests]
    warm = [bench(mock, q, 2000, cold=False) for q in requests]
    rows.append(
        (
            "mock interpretation (attend + prefer)",
            f"{min(cold):.0f}–{max(cold):.0f} µs first reading, "
            f"{min(warm):.0f}–{max(warm):.0f} µs repeated",
            "`bench_mock.py`",
        )
    )
    delay = 0.5
    slow, server, _ = llm_sweep(delay, 8)
    instant, _, _ = llm_sweep(0.0, 8)
    rows.append(
        (
            f"compare of 24 episodes against a loopback server sleeping {delay} s per request",
            f"{slow:.1f} s wall vs {server.busy_s:.1f} s serial sum of the {server.count()} "
            f"calls ({instant:.1f} s against an instant server)",
            "`bench_llm_concurrency.py`",
        )
    )
    parse = [*qlap, "parse", "Be careful.", "--scenario", "driving/c", "--backend", "mock"]
    rows.append(
        (
            "`qlap --help`, `qlap parse --backend mock`",
            f"{best_wall([*qlap, '--help'], 3):.2f} s, {best_wall(parse, 3):.2f} s",
            "this script",
        )
    )
    table = markdown_table(("what", "measured", "script"), rows)
    print(f"Measured on {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the end.")
    print(table)
    if args.docs:
        replace_table("performance", table)


if __name__ == "__main__":
    main()
