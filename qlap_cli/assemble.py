"""Builds the pieces a command needs from a scenario and the registered plugins."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from qlap_cli import budget, humans, plugins
from qlap_cli.backends import LanguageBackend
from qlap_cli.boundary import CheckedDomain, plugin_crash, try_domain
from qlap_cli.errors import PluginError, QlapError
from qlap_cli.scenario import Overrides, RuleCatalog, Scenario, load_scenario
from qlap_cli.updaters import Updater

#: The scenario ``parse`` and ``run`` use when given none (``QLAP_DEFAULT_SCENARIO`` overrides).
DEFAULT_SCENARIO = "driving/c"


def resolve_scenario_path(spec: str | Path) -> Path:
    """A scenario path as given, or a registered one by short name (``driving/c``)."""
    path = Path(spec)
    if path.exists():
        return path
    name = str(spec).removesuffix(".yaml")
    registry = plugins.scenarios()
    if name in registry:
        return registry.load(name)
    return path


def registered_scenarios() -> list[str]:
    """Short names of every registered scenario (qlap's and plugins'), sorted."""
    return sorted(plugins.scenarios().names())


def default_scenario() -> str:
    return os.environ.get("QLAP_DEFAULT_SCENARIO") or DEFAULT_SCENARIO


def default_scenarios() -> list[str]:
    """What ``compare`` runs when given no scenario: every scenario the default scenario's
    plugin registers for the default scenario's domain (qlap's four driving scenarios)."""
    chosen = default_scenario()
    registry = plugins.scenarios()
    if chosen not in registry:
        return [chosen]
    owner = registry.get(chosen).plugin
    domain = scenario(chosen).domain
    return [e.name for e in registry if e.plugin == owner and scenario(e.name).domain == domain]


def scenario(spec: str | Path, overrides: Overrides = ()) -> Scenario:
    """Load a scenario (``overrides`` applied to its YAML first, see ``--set``) and check its
    domain is installed and has every listed feature, its ``learning:`` block against the
    installed rules and its ``human:`` block against the registered human models."""
    registry = plugins.domains()

    def features_of(name: str) -> tuple[str, ...] | None:
        try:
            return registry.get(name).meta.get("features")
        except PluginError as err:
            raise ValueError(str(err)) from None

    scn = load_scenario(
        resolve_scenario_path(spec),
        domain_features=features_of,
        rules=rule_catalog(),
        overrides=overrides,
    )
    # Before anything is built: an absurd episode is one line now, not hours or all memory.
    budget.check_episode_cost(scn, registry.get(scn.domain).meta.get("cost", {}))
    return humans.scenario_human(scn)


def rule_catalog() -> RuleCatalog:
    """The installed rules' names and declared parameters. A rule registered lazily (by a
    ``"module:attr"`` string) whose parameters clash with those before it is left out of the
    scenario's ``learning:`` block with one warning, like a clash found at registration."""
    params: dict[str, Any] = {}
    owners: dict[str, str] = {}
    registry = plugins.updaters()
    for name in registry.names():
        try:
            rule = registry.load(name)
        except QlapError:
            continue  # a rule that does not load says so when it is used
        clash = next(
            (
                p
                for p in rule.params
                if p.name in plugins.RESERVED_PARAMS or params.get(p.name, p) != p
            ),
            None,
        )
        if clash is not None:
            _warn_once(
                f"{plugins.label('register_updaters', name, fallback=name)}: its parameter "
                f"'{clash.name}' clashes with rule '{owners.get(clash.name, 'qlap')}'s; "
                "the scenario's learning: block leaves the rule's parameters out"
            )
            continue
        for param in rule.params:
            params.setdefault(param.name, param)
            owners.setdefault(param.name, name)
    return RuleCatalog(names=tuple(registry.names()), params=params, owners=owners)


_WARNED: set[str] = set()


def _warn_once(message: str) -> None:
    if message not in _WARNED:
        _WARNED.add(message)
        plugins.warn(message)


def domain(scn: Scenario) -> CheckedDomain:
    """The scenario's simulation (imports the domain plugin's simulator on first use), checked
    at the boundary (:class:`qlap_cli.boundary.CheckedDomain`)."""
    registry = plugins.domains()
    factory = registry.load(scn.domain)
    label = plugins.label("register_domains", scn.domain, fallback=f"domain '{scn.domain}'")
    build = getattr(factory, "from_scenario", factory)
    source = scn.path or "the scenario"
    with plugin_crash(
        lambda c: (
            f"{label}: building it from {source} raised {c}; fix the domain's from_scenario()"
        ),
        PluginError,
    ):
        inner = build(scn)
    return CheckedDomain(inner, scn.feature_names, label)


def checked_domain(scn: Scenario) -> CheckedDomain:
    """:func:`domain`, stepped a few times before any episode (:func:`qlap_cli.boundary.
    try_domain`): a domain whose numbers would be silently wrong fails here, on one line."""
    built = domain(scn)
    try_domain(built, scn)
    return built


def domain_checks() -> list[dict[str, Any]]:
    """``qlap plugins --check``: every registered domain built from the first registered
    scenario that uses it and tried (:func:`checked_domain`); ``status`` ``ok``, ``failed``
    (with the ``error``) or ``unchecked`` (no registered scenario uses it)."""
    first: dict[str, str] = {}
    for name in registered_scenarios():
        try:
            first.setdefault(scenario(name).domain, name)
        except QlapError:
            continue  # qlap scenarios reports a scenario that does not load
    out = []
    for name in plugins.domains().names():
        row: dict[str, Any] = {"domain": name, "scenario": first.get(name)}
        if name not in first:
            row.update(status="unchecked", error="no registered scenario uses it")
        else:
            try:
                checked_domain(scenario(first[name]))
                row.update(status="ok", error="")
            except QlapError as err:
                row.update(status="failed", error=str(err))
        out.append(row)
    return out


def updater(name: str) -> Updater:
    return plugins.updaters().load(name)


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
        kind = type(getattr(domain, "inner", domain)).__name__
        raise QlapError(f"--render: the {kind} domain cannot draw pictures")
    from qlap_cli.outputs import atomic_write_with

    atomic_write_with(path, lambda tmp: draw(result, tmp))


def method_list(text: str, flag: str = "--methods") -> list[Updater]:
    """``--methods phri,masked,quicklap`` as updaters, in order, each once."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise QlapError(f"{flag} is empty; give a comma-separated list such as phri,quicklap")
    return [updater_option(name, flag) for name in dict.fromkeys(names)]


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
        factory = plugins.backends().load(chosen)
    except PluginError as err:
        if name is None and scn is not None:
            raise scn.error("llm.backend", str(err)) from None
        raise QlapError(f"--backend: {err}") from None
    return factory(**merged)
