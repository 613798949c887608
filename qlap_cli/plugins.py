"""The plugin manager: built-in plugins register directly, third-party ones via entry points.

Loading can never break qlap. A plugin that does not import, implements a hook qlap does not
have, or whose hooks raise or register something malformed is skipped with one warning line
naming it and the cause; every other plugin and command keeps working.
"""

from __future__ import annotations

import importlib
import os
import re
import sys
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import pluggy

from qlap_cli import __version__, hookspecs
from qlap_cli.errors import PluginError, QlapError
from qlap_cli.human_model import HumanModel
from qlap_cli.registry import Check, Entry, Registry
from qlap_cli.updaters import Updater

# Built-ins are registered like any plugin but never listed as entry points too (pluggy would
# see the module twice and refuse it).
DEFAULT_PLUGINS = (
    "qlap_updaters",
    "qlap_humans",
    "qlap_mock",
    "qlap_driving",
    "qlap_litellm",
    "qlap_robosuite",
    "qlap_study",
    "qlap_scenarios",
)
ENTRY_POINT_GROUP = "qlap"

pm = pluggy.PluginManager("qlap")
pm.add_hookspecs(hookspecs)


def _instance_of(cls: type) -> Check:
    """A registration check: the object is a ``cls`` named as it was registered."""
    kind = cls.__name__
    where = f"qlap_cli.api.{kind}"  # where a plugin imports it from

    def check(entry: Entry, obj: Any) -> str | None:
        if not isinstance(obj, cls):
            return f"'{entry.name}' as {type(obj).__name__}, not a {where}"
        if obj.name != entry.name:
            return (
                f"'{entry.name}', but its {kind} is named '{obj.name}'; give register() and "
                f"{kind}() the same name"
            )
        return None

    return check


def _check_factory(entry: Entry, obj: Any) -> str | None:
    if callable(obj) or callable(getattr(obj, "from_scenario", None)):
        return None
    return f"'{entry.name}' as {type(obj).__name__}, which is neither a class nor a function"


def _check_scenario(entry: Entry, obj: Any) -> str | None:
    if re.fullmatch(r"[\w.-]+(/[\w.-]+)*", entry.name) is None or entry.name.endswith(".yaml"):
        return f"'{entry.name}': a short name is words joined by '/', e.g. 'point/slow-zone'"
    if not Path(str(obj)).is_file():
        return f"'{entry.name}' as {obj}, which is not a file; ship the YAML as package data"
    return None


@dataclass(frozen=True)
class Kind:
    """One ``register_*`` hook: what it registers, the keywords its ``register`` callback takes
    besides ``description``, and how a registered object is checked."""

    hook: str
    kind: str
    label: str
    keywords: tuple[str, ...] = ()
    check: Check | None = None
    #: False when a text target is data (a file path), not a ``"module:attr"`` to import.
    lazy: bool = True


KINDS = (
    Kind("register_domains", "domain", "domains", ("features", "extra", "cost"), _check_factory),
    Kind("register_llm_backends", "language backend", "backends", ("extra",), _check_factory),
    Kind("register_updaters", "updater", "updaters", (), _instance_of(Updater)),
    Kind("register_humans", "human model", "humans", (), _instance_of(HumanModel)),
    Kind("register_scenarios", "scenario", "scenarios", (), _check_scenario, lazy=False),
)


@dataclass(frozen=True)
class PluginInfo:
    """Where a plugin comes from, as ``qlap plugins`` shows it."""

    name: str
    builtin: bool
    distribution: str | None
    version: str | None
    description: str
    #: The module the plugin's code lives in (what a resumed sweep fingerprints).
    module: str | None


@dataclass
class _State:
    key: tuple = ()
    registries: dict[str, Registry] = field(default_factory=dict)
    problems: dict[str, str] = field(default_factory=dict)


_loaded = False
_infos: dict[str, PluginInfo] = {}
#: Plugins that could not even be registered (import failure, bad hook signature), with why.
_not_loaded: dict[str, tuple[PluginInfo, str]] = {}
_state = _State()
#: While the registries are built: every rule registered so far (built-ins first), the rules a
#: ``register_updaters`` hook may compose from; ``None`` the rest of the time.
_rules_so_far: dict[str, Entry] | None = None


def load_plugins() -> pluggy.PluginManager:
    """Register the built-ins and installed third-party plugins once per process.

    ``QLAP_LOAD_PLUGINS`` (comma-separated plugin or distribution names, empty for none)
    restricts which third-party plugins load; an unknown name is a :class:`QlapError`. Tests
    skip entry points entirely.
    """
    global _loaded
    if _loaded:
        return pm
    _loaded = True
    for name in DEFAULT_PLUGINS:
        if pm.get_plugin(name) is None:
            about = PluginInfo(name, True, "qlap", __version__, "", name)
            _add(name, lambda name=name: importlib.import_module(name), about)
    if not getattr(sys, "_called_from_test", False):
        for ep, about in _chosen_entry_points(os.environ.get("QLAP_LOAD_PLUGINS")):
            _add(ep.name, ep.load, about)
    return pm


def _chosen_entry_points(allowed: str | None) -> list[tuple[Any, PluginInfo]]:
    from importlib.metadata import entry_points

    found: dict[tuple[str, str | None], tuple[Any, PluginInfo]] = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        dist = getattr(ep, "dist", None)
        dist_name = dist.name if dist is not None else None
        about = PluginInfo(
            name=ep.name,
            builtin=False,
            distribution=dist_name,
            version=dist.version if dist is not None else None,
            description=(dist.metadata.get("Summary") or "") if dist is not None else "",
            module=ep.module,
        )
        found.setdefault((ep.name, dist_name), (ep, about))
    if allowed is None:
        return list(found.values())
    wanted = {_normal(n) for n in allowed.split(",") if n.strip()}
    known = {_normal(n) for n in (*DEFAULT_PLUGINS, "qlap")}
    chosen = []
    for ep, about in found.values():
        names = {_normal(ep.name), _normal(about.distribution or "")}
        if names & wanted:
            chosen.append((ep, about))
            known |= names
    unknown = sorted(wanted - known)
    if unknown:
        installed = (
            ", ".join(f"{ep.name} ({about.distribution})" for ep, about in found.values()) or "none"
        )
        raise QlapError(
            f"QLAP_LOAD_PLUGINS names {', '.join(unknown)}, which is no installed qlap plugin "
            f"(installed: {installed}); give plugin or distribution names, or unset it to "
            "load every plugin"
        )
    return chosen


def _normal(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name.strip()).lower()


def _add(name: str, load: Callable[[], Any], about: PluginInfo) -> None:
    """Import and register one plugin; on any failure skip it with a warning."""
    if pm.get_plugin(name) is not None:
        # Two distributions with one plugin name: list the second apart from the first.
        about = replace(about, name=f"{name}@{about.distribution}")
        _skip_unloaded(about, f"its name clashes with plugin '{name}' already loaded")
        return
    try:
        plugin = load()
    except Exception as err:  # noqa: BLE001 - a plugin that fails to import is skipped
        _skip_unloaded(about, f"it does not import ({type(err).__name__}: {_one_line(err)})")
        return
    try:
        pm.register(plugin, name=name)
    except (pluggy.PluginValidationError, ValueError) as err:
        _skip_unloaded(about, _one_line(err))
        return
    _infos[name] = about if about.description else replace(about, description=_summary(plugin))


def _skip_unloaded(about: PluginInfo, reason: str) -> None:
    _not_loaded[about.name] = (about, reason)
    warn(f"{plugin_label(about.name, about)} skipped: {reason}")


def warn(message: str) -> None:
    """One warning line on stderr (results on stdout stay clean)."""
    print(f"warning: {message}", file=sys.stderr)


def _one_line(err: BaseException) -> str:
    return " ".join(str(err).split())


def info(name: str) -> PluginInfo:
    """What is known about plugin ``name`` (a plugin registered by hand has no distribution)."""
    if name in _infos:
        return _infos[name]
    if name in _not_loaded:
        return _not_loaded[name][0]
    plugin = pm.get_plugin(name)
    module = getattr(plugin, "__name__", None) or type(plugin).__module__
    return PluginInfo(name, False, None, None, _summary(plugin), module)


def _summary(plugin: Any) -> str:
    """The first paragraph of a plugin's docstring, on one line."""
    doc = (getattr(plugin, "__doc__", None) or "").strip().split("\n\n")[0]
    return " ".join(doc.replace("``", "").split())


def plugin_label(name: str, about: PluginInfo | None = None) -> str:
    """``plugin 'point' (qlap-point-robot 0.1.0)``, how messages name a plugin."""
    about = about or info(name)
    if about.builtin:
        return f"built-in plugin '{name}'"
    dist = " ".join(x for x in (about.distribution, about.version) if x)
    return f"plugin '{name}'" + (f" ({dist})" if dist else "")


def _registries() -> _State:
    """The registries of every plugin that registered cleanly, rebuilt when the set of
    plugins changes (tests add and remove plugins)."""
    if _rules_so_far is not None:
        raise PluginError(
            "a register_* hook looked up qlap's registries, which are being built from those "
            "hooks; inside a hook, compose only rules registered before it (rules.get), and "
            "look anything else up when a command runs"
        )
    load_plugins()
    key = tuple((n, p) for n, p in pm.list_name_plugin() if p is not None)
    if key != _state.key:
        _state.registries, _state.problems = _build(key)
        _state.key = key
    return _state


def _build(plugins: tuple[tuple[str, Any], ...]) -> tuple[dict[str, Registry], dict[str, str]]:
    global _rules_so_far
    _rules_so_far = {}
    try:
        return _build_registries(plugins)
    finally:
        _rules_so_far = None


def _build_registries(
    plugins: tuple[tuple[str, Any], ...],
) -> tuple[dict[str, Registry], dict[str, str]]:
    problems: dict[str, str] = {}
    registries = {k.hook: Registry(k.kind, k.check) for k in KINDS}
    for name, plugin in plugins:
        for attr in _undecorated_hooks(plugin):
            warn(
                f"{plugin_label(name)}: {attr}() has no @hookimpl, so qlap never calls it; "
                "decorate it with @qlap_cli.hookimpl"
            )
        try:
            entries = _entries_of(name, plugin)
            for kind, entry in entries:
                if entry.name in registries[kind.hook]:
                    other = registries[kind.hook].get(entry.name).plugin
                    raise _Rejected(
                        f"its {kind.kind} '{entry.name}' is already registered by "
                        f"{plugin_label(other)}; rename it"
                    )
        except _Rejected as err:
            _forget_rules_of(name)
            problems[name] = str(err)
            warn(f"{plugin_label(name)} skipped: {err}")
            continue
        for kind, entry in entries:
            registries[kind.hook].add(entry)
    skipped = [*problems, *_not_loaded]
    if skipped:
        plural = "s" if len(skipped) > 1 else ""
        hint = f"skipped plugin{plural} {', '.join(skipped)}: see qlap plugins"
        for registry in registries.values():
            registry.skipped = hint
    return registries, problems


class _Rejected(Exception):
    """A plugin's registration is malformed; the message says how."""


def _entries_of(name: str, plugin: Any) -> list[tuple[Kind, Entry]]:
    """Everything ``plugin`` registers, or :class:`_Rejected` saying what is wrong."""
    hooks = {k.hook for k in KINDS} | {"register_commands"}
    for caller in pm.get_hookcallers(plugin) or []:
        if caller.name not in hooks:
            raise _Rejected(
                f"it implements {caller.name}, which is not a qlap hook; the hooks are "
                f"{', '.join(sorted(hooks))}"
            )
    out: list[tuple[Kind, Entry]] = []
    for kind in KINDS:
        for impl in getattr(pm.hook, kind.hook).get_hookimpls():
            if impl.plugin is not plugin:
                continue
            try:
                impl.function(register=_register_into(out, kind, name))
            except _Rejected as err:
                raise _Rejected(f"{kind.hook}: {err}") from None
            except Exception as err:  # noqa: BLE001 - a hook that raises skips its plugin
                raise _Rejected(
                    f"{kind.hook} raised {type(err).__name__}: {_one_line(err)}"
                ) from None
    return out


def _register_into(out: list[tuple[Kind, Entry]], kind: Kind, plugin: str) -> Callable[..., None]:
    allowed = (*kind.keywords, "description")

    def register(name: Any, target: Any, /, **kwargs: Any) -> None:
        unknown = sorted(set(kwargs) - set(allowed))
        if unknown:
            raise _Rejected(
                f"register() got unknown keyword{'s' if len(unknown) > 1 else ''} "
                f"{', '.join(unknown)}; it takes {', '.join(allowed)}"
            )
        if not isinstance(name, str) or not name.strip():
            raise _Rejected(f"register() needs a name as text, not {name!r}")
        if kind.lazy and re.fullmatch(r"[^\s,]+", name) is None:
            raise _Rejected(
                f"register() got the {kind.kind} name {name!r}; a name has no spaces or commas "
                "(commas separate names in --methods and --human)"
            )
        if not kind.lazy:
            target = Path(str(target))
        extra = kwargs.pop("extra", None)
        entry = Entry(
            kind=kind.kind,
            name=name,
            plugin=plugin,
            target=target,
            extra=extra,
            description=str(kwargs.pop("description", "")),
            meta=kwargs,
        )
        eager = not (kind.lazy and isinstance(target, str))
        problem = kind.check(entry, target) if kind.check and eager else None
        if problem:
            raise _Rejected(f"registered {kind.kind} {problem}")
        if kind.hook == "register_updaters" and eager:
            problem = _param_clash(target)
            if problem:
                raise _Rejected(problem)
        out.append((kind, entry))
        if kind.hook == "register_updaters" and _rules_so_far is not None:
            _rules_so_far.setdefault(name, entry)

    return register


#: ``learning:`` keys the core reads itself, which no rule may declare as a parameter.
RESERVED_PARAMS = ("lr", "extra")


def _param_clash(rule: Updater) -> str | None:
    """Why ``rule``'s declared parameters cannot join those registered before it, or None:
    a reserved name, or a name another rule declares differently (declaring it the same way
    shares it, as QuickLAP's rules share ``alpha``)."""
    for param in rule.params:
        if param.name in RESERVED_PARAMS:
            return (
                f"rule '{rule.name}' declares parameter '{param.name}', which the scenario's "
                f"learning: block reserves ({', '.join(RESERVED_PARAMS)}); rename it"
            )
        for entry in (_rules_so_far or {}).values():
            other = entry.target
            if not isinstance(other, Updater) or other.name == rule.name:
                continue
            theirs = next((q for q in other.params if q.name == param.name), None)
            if theirs is not None and theirs != param:
                return (
                    f"rule '{rule.name}' declares parameter '{param.name}' unlike rule "
                    f"'{other.name}' of {plugin_label(entry.plugin)} ({_param_text(param)} "
                    f"vs {_param_text(theirs)}); declare it the same way or rename it"
                )
    return None


def _param_text(param: Any) -> str:
    bounds = f", [{param.low}, {param.high}]" if (param.low, param.high) != (None, None) else ""
    return f"{param.type.__name__} {param.default}{bounds}"


def _forget_rules_of(plugin: str) -> None:
    """A skipped plugin's rules are no longer there for later hooks to compose from."""
    if _rules_so_far is not None:
        for name in [n for n, e in _rules_so_far.items() if e.plugin == plugin]:
            del _rules_so_far[name]


def rule(name: str, *, builtin_only: bool = False) -> Updater:
    """The rule registered as ``name`` (a :class:`PluginError` listing the choices if none is).

    Inside a ``register_updaters`` hook the registries are being built, so the rule is looked
    up among those registered so far (qlap's own register first); ``builtin_only`` looks only
    at qlap's own rules.
    """
    entries = rule_entries()
    entry = entries.get(name)
    if entry is not None and builtin_only and not info(entry.plugin).builtin:
        entry = None
    if entry is None:
        choices = [n for n, e in entries.items() if not builtin_only or info(e.plugin).builtin]
        kind = "built-in rule" if builtin_only else "rule"
        so_far = " registered so far" if _rules_so_far is not None else ""
        raise PluginError(f"no {kind} '{name}'{so_far}; choose from {', '.join(choices) or 'none'}")
    checked = Registry("updater", _instance_of(Updater))
    checked.add(entry)
    return checked.load(name)


def rule_entries() -> dict[str, Entry]:
    """Every registered rule by name; inside a hook, those registered so far."""
    if _rules_so_far is not None:
        return dict(_rules_so_far)
    return {e.name: e for e in updaters()}


def _undecorated_hooks(plugin: Any) -> list[str]:
    """``register_*`` functions a plugin defines without ``@hookimpl`` (qlap never calls them)."""
    module = getattr(plugin, "__name__", None) if isinstance(plugin, type(sys)) else None
    out = []
    for attr in dir(plugin):
        fn = getattr(plugin, attr, None)
        if not attr.startswith("register_") or not callable(fn) or hasattr(fn, "qlap_impl"):
            continue
        if module is None or getattr(fn, "__module__", None) == module:
            out.append(attr)
    return out


def add_commands(app: Any) -> None:
    """Let every cleanly loaded plugin add its commands; one that raises is skipped."""
    state = _registries()
    for impl in pm.hook.register_commands.get_hookimpls():
        if impl.plugin_name in state.problems:
            continue
        try:
            impl.function(app=app)
        except Exception as err:  # noqa: BLE001 - a broken plugin never breaks the CLI
            warn(
                f"{plugin_label(impl.plugin_name)}: register_commands raised "
                f"{type(err).__name__}: {_one_line(err)}; its commands are missing"
            )


def registry(hook: str) -> Registry:
    """The names registered through ``hook`` (e.g. ``"register_domains"``)."""
    return _registries().registries[hook]


def domains() -> Registry:
    return registry("register_domains")


def backends() -> Registry:
    return registry("register_llm_backends")


def updaters() -> Registry:
    return registry("register_updaters")


def humans() -> Registry:
    return registry("register_humans")


def scenarios() -> Registry:
    return registry("register_scenarios")


def label(hook: str, name: str, *, fallback: str) -> str:
    """``domain 'point' of plugin 'point' (qlap-point-robot 0.1.0)``: how a registered name
    is named in messages; ``fallback`` when nothing is registered under ``name``."""
    reg = registry(hook)
    if name not in reg:
        return fallback
    entry = reg.get(name)
    return f"{reg.kind} '{name}' of {plugin_label(entry.plugin)}"


def plugin_summaries() -> list[dict[str, Any]]:
    """Every plugin: where it comes from, its hooks, what it registered, or why it was skipped."""
    state = _registries()
    registered: dict[str, dict[str, list[Entry]]] = {}
    for kind in KINDS:
        for entry in state.registries[kind.hook]:
            registered.setdefault(entry.plugin, {}).setdefault(kind.label, []).append(entry)
    rows = [
        (name, sorted(h.name for h in pm.get_hookcallers(plugin) or []), state.problems.get(name))
        for name, plugin in state.key
    ]
    rows += [(name, [], reason) for name, (_, reason) in _not_loaded.items()]
    out = []
    for name, hooks, problem in sorted(rows):
        about = info(name)
        mine = registered.get(name, {})
        out.append(
            {
                "name": name,
                "builtin": about.builtin,
                "distribution": about.distribution,
                "version": about.version,
                "description": about.description,
                "status": "skipped" if problem else "ok",
                "problem": problem,
                "hooks": hooks,
                **{k.label: [e.name for e in mine.get(k.label, [])] for k in KINDS},
                "registered": [
                    {"kind": e.kind, "name": e.name, "description": e.description}
                    for k in KINDS
                    for e in mine.get(k.label, [])
                ],
            }
        )
    return out
