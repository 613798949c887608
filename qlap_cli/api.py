"""Everything a qlap plugin may use, and nothing else: import it from here.

    from qlap_cli.api import FieldReader, QlapError, Scenario, hookimpl

qlap's own plugins (``plugins/``) and the examples import only this module; ``lint-imports``
(import-linter, run in CI) refuses a plugin that imports any other ``qlap_cli`` module. A name
listed here keeps its meaning across releases; the modules behind it may move.

Names are loaded on first use, so a plugin that imports ``hookimpl`` to register its domain
costs ``qlap --help`` no numpy, no simulator and no network client.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # what the lazy table below loads, spelled out for type checkers and linters
    pass

#: Each public name and the ``module:attribute`` it is, grouped by what a plugin writes.
EXPORTS: dict[str, str] = {
    # Hooks and errors: every plugin.
    "hookimpl": "qlap_cli.hookspecs:hookimpl",
    "Deferred": "qlap_cli.registry:Deferred",
    "QlapError": "qlap_cli.errors:QlapError",
    "ScenarioError": "qlap_cli.errors:ScenarioError",
    "PluginError": "qlap_cli.errors:PluginError",
    "ContractError": "qlap_cli.errors:ContractError",
    "MissingExtraError": "qlap_cli.errors:MissingExtraError",
    "InterpretationError": "qlap_cli.errors:InterpretationError",
    "BackendError": "qlap_cli.errors:BackendError",
    # Scenarios and reading a domain's settings (docs/domains.md).
    "Scenario": "qlap_cli.scenario:Scenario",
    "FeatureSpec": "qlap_cli.scenario:FeatureSpec",
    "EpisodeSpec": "qlap_cli.scenario:EpisodeSpec",
    "HumanSpec": "qlap_cli.scenario:HumanSpec",
    "LearningParams": "qlap_cli.scenario:LearningParams",
    "FieldReader": "qlap_cli.fields:FieldReader",
    "ErrorFactory": "qlap_cli.fields:ErrorFactory",
    "short": "qlap_cli.fields:short",
    "describe": "qlap_cli.fields:describe",
    "Domain": "qlap_cli.domain:Domain",
    "Axes": "qlap_cli.domain:Axes",
    # Learning rules (docs/plugins.md).
    "Updater": "qlap_cli.updaters:Updater",
    "Param": "qlap_cli.updaters:Param",
    "UpdateInputs": "qlap_cli.updaters:UpdateInputs",
    "NO_LANGUAGE": "qlap_cli.updaters:NO_LANGUAGE",
    "ATTENTION": "qlap_cli.updaters:ATTENTION",
    "FULL": "qlap_cli.updaters:FULL",
    "scaled": "qlap_cli.rules:scaled",
    "blend": "qlap_cli.rules:blend",
    "get_rule": "qlap_cli.rules:get",
    "rule_names": "qlap_cli.rules:names",
    # Simulated people (docs/humans.md) and the episode they take part in.
    "HumanModel": "qlap_cli.human_model:HumanModel",
    "HumanContext": "qlap_cli.human_model:HumanContext",
    "Person": "qlap_cli.episode:Person",
    "SimulatedExpert": "qlap_cli.episode:SimulatedExpert",
    "Moment": "qlap_cli.episode:Moment",
    "Correction": "qlap_cli.episode:Correction",
    "run_episode": "qlap_cli.episode:run_episode",
    # Language backends.
    "LanguageBackend": "qlap_cli.backends:LanguageBackend",
    "StageResult": "qlap_cli.backends:StageResult",
    "ChatBackend": "qlap_cli.chat:ChatBackend",
    "ReplyFormat": "qlap_cli.chat:ReplyFormat",
    "Interpretation": "qlap_cli.interpretation:Interpretation",
    "InterpretationRequest": "qlap_cli.interpretation:InterpretationRequest",
    "Interpreter": "qlap_cli.interpreter:Interpreter",
    "ReplyCache": "qlap_cli.cache:ReplyCache",
    "default_cache_dir": "qlap_cli.cache:default_cache_dir",
    "request_key": "qlap_cli.cache:request_key",
    "MissingKeyError": "qlap_cli.keys:MissingKeyError",
    "resolve_key": "qlap_cli.keys:resolve_key",
    "known_secrets": "qlap_cli.keys:known_secrets",
    "scrub": "qlap_cli.keys:scrub",
    # Running and scoring episodes.
    "evaluate": "qlap_cli.evaluation:evaluate",
    "RunResult": "qlap_cli.runner:RunResult",
    "Update": "qlap_cli.runner:Update",
    "FAILED": "qlap_cli.runner:FAILED",
    "apply_rule": "qlap_cli.runner:apply_rule",
    "Interpret": "qlap_cli.runner:Interpret",
    "interpreter_reader": "qlap_cli.runner:interpreter_reader",
    "nmse": "qlap_cli.metrics:nmse",
    "nmse_mean": "qlap_cli.metrics:nmse_mean",
    "mean_sem": "qlap_cli.sweep.summary:mean_sem",
    "jsonable": "qlap_cli.serialize:jsonable",
    "__version__": "qlap_cli:__version__",
    # Building the pieces a command needs from names (scenarios, rules, domains, backends).
    "load_scenario": "qlap_cli.assemble:scenario",
    "resolve_scenario_path": "qlap_cli.assemble:resolve_scenario_path",
    "build_domain": "qlap_cli.assemble:domain",
    "build_backend": "qlap_cli.assemble:backend",
    "rule_option": "qlap_cli.assemble:updater_option",
    "rule_list": "qlap_cli.assemble:method_list",
    # Commands a plugin adds (register_commands): shared flags, errors, output.
    "backend_options": "qlap_cli.cli.common:backend_options",
    "BackendChoice": "qlap_cli.cli.common:BackendChoice",
    "DEFAULT_BACKEND": "qlap_cli.cli.common:DEFAULT_BACKEND",
    "user_errors": "qlap_cli.cli.common:user_errors",
    "echo_json": "qlap_cli.cli.common:echo_json",
    "make_console": "qlap_cli.cli.common:make_console",
    "print_run": "qlap_cli.cli.run:print_run",
    "EpisodeProgress": "qlap_cli.progress:EpisodeProgress",
    "output_dir": "qlap_cli.outputs:output_dir",
    "write_json": "qlap_cli.outputs:write_json",
    "atomic_write_text": "qlap_cli.outputs:atomic_write_text",
    "csv_text": "qlap_cli.outputs:csv_text",
    # Testing a plugin.
    "registered": "qlap_cli.testing:registered",
    "invoke": "qlap_cli.testing:invoke",
    "one_line_error": "qlap_cli.testing:one_line_error",
    "ScriptedChat": "qlap_cli.testing:ScriptedChat",
}

__all__ = sorted(n for n in EXPORTS if not n.startswith("_"))


def __getattr__(name: str) -> Any:
    try:
        module, _, attr = EXPORTS[name].partition(":")
    except KeyError:
        raise AttributeError(
            f"qlap_cli.api has no '{name}'; a plugin may use only what qlap_cli.api lists "
            "(see docs/plugins.md)"
        ) from None
    value = getattr(importlib.import_module(module), attr)
    globals()[name] = value  # the next lookup is a plain attribute
    return value


def __dir__() -> list[str]:
    return __all__
