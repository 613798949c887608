"""The ``robosuite`` domain: the paper's two-block pick-and-place with a Panda arm.

Importing this module imports no simulator: robosuite loads only when a scenario's simulation
is built (``pip install -e ".[robot]"``).
"""

from __future__ import annotations

from qlap_cli.api import hookimpl
from qlap_robosuite.feature_names import FEATURES


@hookimpl
def register_domains(register):
    register(
        "robosuite",
        "qlap_robosuite.domain:RobosuiteDomain",
        features=FEATURES,
        # What one step costs, for qlap's estimate of an episode (qlap_cli/budget.py).
        cost={"simulation.mpc.horizon": 10, "simulation.mpc.iterations": 30},
        extra="robot",
        description="Panda pick-and-place past a green block and keep-out Zone C (robosuite)",
    )
    register(
        "robosuite_authors",
        "qlap_robosuite.authors_domain:AuthorsDomain",
        features=FEATURES,
        extra="robot",
        description="the authors' robosuite two-block experiment, as their code runs it",
    )
