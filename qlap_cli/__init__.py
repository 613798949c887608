"""qlap: QuickLAP preference learning from physical corrections and language."""

from qlap_cli.errors import QlapError, ScenarioError
from qlap_cli.hookspecs import hookimpl
from qlap_cli.scenario import FeatureSpec, Scenario, load_scenario

__all__ = ["FeatureSpec", "QlapError", "Scenario", "ScenarioError", "hookimpl", "load_scenario"]
__version__ = "0.1.0"
