"""Named things plugins register (domains, language backends, updaters), with lazy loading.

A plugin hands the core either an object or a ``"module:attr"`` string; strings are imported on
first use, so listing plugins never imports a simulator or a network client.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

from qlap_cli.errors import MissingExtraError, PluginError


@dataclass(frozen=True)
class Entry:
    """One registered name and the plugin it came from."""

    kind: str
    name: str
    plugin: str
    target: Any
    extra: str | None = None
    description: str = ""
    meta: Mapping[str, Any] = field(default_factory=dict)

    def load(self) -> Any:
        """The registered object, importing a ``"module:attr"`` target on first use."""
        if not isinstance(self.target, str):
            return self.target
        module_name, _, attr = self.target.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as err:
            if self.extra and err.name and not err.name.startswith(module_name.split(".")[0]):
                raise MissingExtraError(
                    f"{self.kind} '{self.name}'", err.name, self.extra
                ) from None
            raise
        try:
            return getattr(module, attr)
        except AttributeError:
            raise PluginError(
                f"plugin '{self.plugin}' registered {self.kind} '{self.name}' as "
                f"'{self.target}', but {module_name} has no '{attr}'"
            ) from None


class Registry:
    """Names of one kind; a name registered twice is an error naming both plugins."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, Entry] = {}

    def add(self, entry: Entry) -> None:
        if not entry.name or not isinstance(entry.name, str):
            raise PluginError(f"plugin '{entry.plugin}' registered a {self.kind} with no name")
        previous = self._entries.get(entry.name)
        if previous is not None:
            raise PluginError(
                f"{self.kind} '{entry.name}' is registered by both plugin '{previous.plugin}' "
                f"and plugin '{entry.plugin}'; uninstall or rename one of them"
            )
        self._entries[entry.name] = entry

    def get(self, name: str) -> Entry:
        try:
            return self._entries[name]
        except KeyError:
            choices = ", ".join(sorted(self._entries)) or "none installed"
            raise PluginError(f"unknown {self.kind} '{name}'; choose from {choices}") from None

    def names(self) -> list[str]:
        return list(self._entries)

    def __iter__(self) -> Iterator[Entry]:
        return iter(self._entries.values())

    def __contains__(self, name: object) -> bool:
        return name in self._entries
