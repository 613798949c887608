"""Start-up cost of the command line: seconds for ``qlap --help`` and ``qlap run --help``
(best of ``--repeat``), and which heavy modules ``qlap --help`` imports.

    python benchmarks/bench_startup.py [--repeat 10]

The goal is ``qlap --help`` ≤ 0.3 s: qlap's commands are imported only when run and the plugin
API loads names on first use (qlap_cli/cli/__init__.py, qlap_cli/api.py). On a shared machine
run it with ``nice`` and read the best time; CPU seconds (``user+sys``) are steadier.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

HEAVY = ("numpy", "yaml", "scipy", "matplotlib", "qlap_cli.sweep", "qlap_cli.runner")
QLAP = [sys.executable, "-c", "from qlap_cli.cli import main; main()"]


def best(args: list[str], repeat: int) -> tuple[float, float]:
    """Best wall seconds and best CPU seconds of ``repeat`` runs of ``qlap ARGS``."""
    walls, cpus = [], []
    for _ in range(repeat):
        before = os.times()
        start = time.perf_counter()
        subprocess.run([*QLAP, *args], check=True, capture_output=True)
        walls.append(time.perf_counter() - start)
        after = os.times()
        cpus.append(
            (after.children_user - before.children_user)
            + (after.children_system - before.children_system)
        )
    return min(walls), min(cpus)


def heavy_imports() -> list[str]:
    code = (
        "import sys; sys.argv = ['qlap', '--help']\n"
        "from qlap_cli.cli import main\n"
        "try:\n    main()\nexcept SystemExit:\n    pass\n"
        f"print('heavy:' + ','.join(m for m in {HEAVY!r} if m in sys.modules), file=sys.stderr)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    # Prefixed, so that the line is there when nothing heavy was imported too.
    last = done.stderr.strip().splitlines()[-1]
    return [m for m in last.removeprefix("heavy:").split(",") if m]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=10)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = {" ".join(["qlap", *a]): best(a, args.repeat) for a in (["--help"], ["run", "--help"])}
    loaded = heavy_imports()
    if args.json:
        print(json.dumps({"best_s": {k: v[0] for k, v in rows.items()}, "heavy": loaded}))
        return
    print(f"{'command':<16} {'best s':>7} {'cpu s':>7}")
    for name, (wall, cpu) in rows.items():
        print(f"{name:<16} {wall:7.3f} {cpu:7.3f}")
    print(f"qlap --help imports: {', '.join(loaded) or 'none of ' + ', '.join(HEAVY)}")


if __name__ == "__main__":
    main()
