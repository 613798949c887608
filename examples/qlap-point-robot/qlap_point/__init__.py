"""A 2-D point robot that drives past an obstacle and a slow zone (numpy only).

The hooks only name things: the simulation module is imported when a scenario's simulation is
built, so ``qlap --help`` and ``qlap plugins`` stay fast.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from qlap_cli.api import hookimpl

FEATURES = ("progress", "path", "obstacle_clearance", "zone_clearance")


@hookimpl
def register_domains(register):
    register(
        "point",
        "qlap_point.domain:PointDomain",
        features=FEATURES,
        description="a 2-D point robot passing an obstacle and a slow zone",
    )


@hookimpl
def register_scenarios(register):
    for path in sorted(Path(str(files("qlap_point.scenarios"))).glob("*.yaml")):
        register(f"point/{path.stem}", path)
