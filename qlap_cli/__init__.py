"""qlap: QuickLAP preference learning from physical corrections and language."""

from typing import Any

from qlap_cli.errors import QlapError, ScenarioError
from qlap_cli.hookspecs import hookimpl

__all__ = ["FeatureSpec", "QlapError", "Scenario", "ScenarioError", "hookimpl", "load_scenario"]
__version__ = "0.1.0"

_FROM_SCENARIO = ("FeatureSpec", "Scenario", "load_scenario")


def __getattr__(name: str) -> Any:
    # Imported on first use: the scenario module pulls in numpy and YAML, and the ``qlap``
    # program answers Ctrl-C only once its own first lines have run (qlap_cli/entry.py).
    if name in _FROM_SCENARIO:
        from qlap_cli import scenario

        return getattr(scenario, name)
    raise AttributeError(f"module 'qlap_cli' has no attribute {name!r}")
