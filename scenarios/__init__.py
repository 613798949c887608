"""The scenarios qlap ships: the paper's driving scenarios and the robosuite task."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from qlap_cli.api import hookimpl


@hookimpl
def register_scenarios(register):
    root = Path(str(files(__name__)))
    for path in sorted(root.rglob("*.yaml")):
        register(path.relative_to(root).with_suffix("").as_posix(), path)
