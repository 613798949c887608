"""The ``driving`` domain: the paper's highway scenarios (pure-numpy simulation; highway-env
only for the gymnasium environment and pictures)."""

from __future__ import annotations

from qlap_cli.api import hookimpl
from qlap_driving.feature_names import FEATURES


@hookimpl
def register_domains(register):
    register(
        "driving",
        "qlap_driving.domain:DrivingDomain",
        features=FEATURES,
        # What one step costs, for qlap's estimate of an episode (qlap_cli/budget.py).
        cost={"simulation.planner.horizon": 5, "simulation.planner.iterations": 10},
        description="lanes, cones, puddles and other cars; the paper's C, CP, CPC-3, CPC-4",
    )
