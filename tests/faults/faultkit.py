"""What the fault-injection tests share: a short scenario, the CLI, a dead address, and
assertions on what a user sees."""

from __future__ import annotations

import csv
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import yaml
from typer.testing import CliRunner

from qlap_cli.cli import app

ROOT = Path(__file__).resolve().parents[2]
GATE = [0.0, 0.0, 0.0, 1.0]
MU = [0.0, 0.0, 0.0, 3.0]
CONFIDENCE = [0.2, 0.2, 0.2, 0.9]
GOOD = {"gate": GATE, "mu": MU, "confidence": CONFIDENCE}
runner = CliRunner()


def qlap(*args: str):
    """``qlap ARGS`` in this process, as a user would type it."""
    return runner.invoke(app, [str(a) for a in args])


def short_scenario(tmp_path: Path, name: str = "F", steps: int = 60, **extra) -> str:
    """Scenario C cut to ``steps`` steps and two corrections, named ``name``."""
    raw = yaml.safe_load((ROOT / "scenarios" / "driving" / "c.yaml").read_text())
    raw["name"] = name
    raw["episode"] = {"steps": steps, "windows": [[15, 20], [35, 40]]}
    raw.update(extra)
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False, allow_unicode=True))
    return str(path)


def dead_url() -> str:
    """The URL of a loopback port nothing listens on (a server that is down)."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    return f"http://127.0.0.1:{port}/v1"


def local(url: str) -> list[str]:
    return ["-b", "local", "--model", "llama3", "--api-base", url]


def rows(out: Path) -> list[dict[str, str]]:
    with open(out / "results.csv", newline="") as handle:
        return list(csv.DictReader(handle))


def qlap_process(*args: str, **kwargs) -> subprocess.Popen:
    """``qlap ARGS`` as its own process group (so a test can signal it like a terminal)."""
    return subprocess.Popen(
        [sys.executable, "-m", "qlap_cli", *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        **kwargs,
    )


def children(pid: int) -> set[int]:
    """Live processes whose parent is ``pid`` (Linux /proc)."""
    out = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            fields = stat.rsplit(")", 1)[1].split()
            if int(fields[1]) == pid and fields[0] != "Z":
                out.add(int(entry.name))
    return out


def alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def wait_for(condition, timeout: float = 60.0, poll: float = 0.05) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(poll)
    return False


def environ(**changes: str) -> dict[str, str]:
    return {**os.environ, **changes}
