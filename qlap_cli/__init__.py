"""qlap: QuickLAP preference learning from physical corrections and language.

A plugin imports from :mod:`qlap_cli.api`; the names here load on first use, so importing the
package (as every ``qlap`` command does) costs nothing.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from qlap_cli.errors import QlapError, ScenarioError
    from qlap_cli.hookspecs import hookimpl
    from qlap_cli.scenario import FeatureSpec, Scenario, load_scenario

_NAMES = {
    "FeatureSpec": "qlap_cli.scenario",
    "QlapError": "qlap_cli.errors",
    "Scenario": "qlap_cli.scenario",
    "ScenarioError": "qlap_cli.errors",
    "hookimpl": "qlap_cli.hookspecs",
    "load_scenario": "qlap_cli.scenario",
}
__all__ = ["FeatureSpec", "QlapError", "Scenario", "ScenarioError", "hookimpl", "load_scenario"]
__version__ = "0.1.0"


def __getattr__(name: str) -> Any:
    if name not in _NAMES:
        raise AttributeError(f"module 'qlap_cli' has no attribute '{name}'")
    return getattr(importlib.import_module(_NAMES[name]), name)
