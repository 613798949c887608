"""Builds the pieces a command needs from a scenario and the registered plugins."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path
from typing import Any

from qlap_cli import humans, plugins
from qlap_cli.backends import LanguageBackend
from qlap_cli.errors import PluginError, QlapError
from qlap_cli.scenario import Scenario, load_scenario
from qlap_cli.updaters import Updater


def resolve_scenario_path(spec: str | Path) -> Path:
    """A scenario path as given, or a built-in one by short name (``driving/c``)."""
    path = Path(spec)
    if path.exists():
        return path
    name = str(spec).removesuffix(".yaml")
    builtin = files("qlap_scenarios") / f"{name}.yaml"
    if builtin.is_file():
        return Path(str(builtin))
    return path


def builtin_scenarios() -> list[str]:
    """Short names of the scenarios shipped with qlap (``driving/c``, ...), sorted."""
    root = Path(str(files("qlap_scenarios")))
    return sorted(p.relative_to(root).with_suffix("").as_posix() for p in root.rglob("*.yaml"))


def scenario(spec: str | Path) -> Scenario:
    """Load a scenario and check its domain is installed and has every listed feature, and
    its ``human:`` block against the registered human models."""
    registry = plugins.domains()

    def features_of(name: str) -> tuple[str, ...] | None:
        if name not in registry:
            choices = ", ".join(registry.names()) or "none installed"
            raise ValueError(f"unknown domain '{name}'; choose from {choices}")
        return registry.get(name).meta.get("features")

    scn = load_scenario(resolve_scenario_path(spec), domain_features=features_of)
    return humans.scenario_human(scn)


def domain(scn: Scenario) -> Any:
    """The scenario's simulation (imports the domain plugin's simulator on first use)."""
    factory = plugins.domains().get(scn.domain).load()
    build = getattr(factory, "from_scenario", factory)
    return build(scn)


def updater(name: str) -> Updater:
    return plugins.updaters().get(name).load()


def updater_option(name: str, flag: str) -> Updater:
    """The updater a command-line flag names, or a one-line error listing the choices."""
    try:
        return updater(name)
    except PluginError as err:
        raise QlapError(f"{flag}: {err}") from None


def render(domain: Any, result: Any, path: Path) -> None:
    """Draw ``result`` with the domain's renderer, if it has one."""
    draw = getattr(domain, "render", None)
    if draw is None:
        raise QlapError(f"--render: the {type(domain).__name__} domain cannot draw pictures")
    draw(result, path)


def method_list(text: str) -> list[Updater]:
    """``--methods phri,masked,quicklap`` as updaters, in order, each once."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise QlapError("--methods is empty; give a comma-separated list such as phri,quicklap")
    registry = plugins.updaters()
    out = []
    for name in dict.fromkeys(names):
        if name not in registry:
            choices = ", ".join(registry.names())
            raise QlapError(f"--methods: unknown updater '{name}'; choose from {choices}")
        out.append(registry.get(name).load())
    return out


def backend(scn: Scenario | None, name: str | None = None, **settings: Any) -> LanguageBackend:
    """The language backend named on the command line, else the scenario's ``llm.backend``."""
    llm = scn.llm if scn is not None else None
    chosen = name or (llm.backend if llm else "mock")
    merged = {
        "model": llm.model if llm else None,
        "api_base": llm.api_base if llm else None,
    }
    merged.update({k: v for k, v in settings.items() if v is not None})
    try:
        factory = plugins.backends().get(chosen).load()
    except PluginError as err:
        if name is None and scn is not None:
            raise scn.error("llm.backend", str(err)) from None
        raise QlapError(f"--backend: {err}") from None
    return factory(**merged)
