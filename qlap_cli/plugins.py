"""The plugin manager: built-in plugins register directly, third-party ones via entry points."""

from __future__ import annotations

import importlib
import os
import sys
from functools import partial
from typing import Any

import pluggy

from qlap_cli import __version__, hookspecs
from qlap_cli.registry import Entry, Registry

# Built-ins are registered like any plugin but never listed as entry points too (pluggy would
# see the module twice and refuse it).
DEFAULT_PLUGINS = (
    "qlap_updaters",
    "qlap_humans",
    "qlap_mock",
    "qlap_driving",
    "qlap_litellm",
    "qlap_robosuite",
)

pm = pluggy.PluginManager("qlap")
pm.add_hookspecs(hookspecs)

_loaded = False


def load_plugins() -> pluggy.PluginManager:
    """Register the built-ins and installed third-party plugins once per process.

    ``QLAP_LOAD_PLUGINS`` (comma-separated distribution names, empty for none) restricts which
    third-party plugins load; tests skip entry points entirely.
    """
    global _loaded
    if _loaded:
        return pm
    _loaded = True
    for name in DEFAULT_PLUGINS:
        if pm.get_plugin(name) is None:
            pm.register(importlib.import_module(name), name=name)
    if not getattr(sys, "_called_from_test", False):
        allowed = os.environ.get("QLAP_LOAD_PLUGINS")
        if allowed is None:
            pm.load_setuptools_entrypoints("qlap")
        else:
            for dist in filter(None, (d.strip() for d in allowed.split(","))):
                _load_distribution(dist)
    pm.check_pending()
    return pm


def _load_distribution(dist_name: str) -> None:
    from importlib.metadata import distribution

    for ep in distribution(dist_name).entry_points:
        if ep.group == "qlap" and pm.get_plugin(ep.name) is None:
            pm.register(ep.load(), name=ep.name)


def _collect(hook_name: str, kind: str, entry_kwargs: tuple[str, ...]) -> Registry:
    load_plugins()
    registry = Registry(kind)

    def register(plugin: str, name: str, target: Any, **kwargs: Any) -> None:
        unknown = set(kwargs) - set(entry_kwargs) - {"description"}
        if unknown:
            raise TypeError(f"register() got unexpected keyword(s) {sorted(unknown)}")
        meta = {k: kwargs.pop(k) for k in list(kwargs) if k not in ("extra", "description")}
        registry.add(Entry(kind=kind, name=name, plugin=plugin, target=target, meta=meta, **kwargs))

    for impl in getattr(pm.hook, hook_name).get_hookimpls():
        impl.function(register=partial(register, impl.plugin_name))
    return registry


def domains() -> Registry:
    return _collect("register_domains", "domain", ("features", "extra"))


def backends() -> Registry:
    return _collect("register_llm_backends", "language backend", ("extra",))


def updaters() -> Registry:
    return _collect("register_updaters", "updater", ())


def humans() -> Registry:
    return _collect("register_humans", "human model", ())


def plugin_summaries() -> list[dict[str, Any]]:
    """Every plugin with the hooks it implements and the names it registered."""
    load_plugins()
    registered: dict[str, dict[str, list[str]]] = {}
    for label, registry in (
        ("domains", domains()),
        ("backends", backends()),
        ("updaters", updaters()),
        ("humans", humans()),
    ):
        for entry in registry:
            registered.setdefault(entry.plugin, {}).setdefault(label, []).append(entry.name)
    out = []
    for name, plugin in sorted(pm.list_name_plugin(), key=lambda item: item[0]):
        hooks = sorted(h.name for h in pm.get_hookcallers(plugin) or [])
        version = __version__ if name in DEFAULT_PLUGINS else None
        for dist_plugin, dist in pm.list_plugin_distinfo():
            if dist_plugin is plugin:
                version = dist.version
        out.append(
            {
                "name": name,
                "builtin": name in DEFAULT_PLUGINS,
                "version": version,
                "hooks": hooks,
                **{
                    k: registered.get(name, {}).get(k, [])
                    for k in ("domains", "backends", "updaters", "humans")
                },
            }
        )
    return out
