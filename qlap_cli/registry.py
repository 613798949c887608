"""Named things plugins register (domains, language backends, rules, scenarios), loaded lazily.

A plugin hands the core either an object or a ``"module:attr"`` string; strings are imported on
first use, so listing plugins never imports a simulator or a network client. An object a plugin
registers eagerly (a rule, a human model: their parameters are checked at registration) names
the function that does the work as a :class:`Deferred`, imported when it is first called.
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Callable, Iterator, Mapping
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
        where = f"plugin '{self.plugin}' registered {self.kind} '{self.name}' as '{self.target}'"
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as err:
            own = module_name.split(".")[0]
            if self.extra and err.name and not err.name.startswith(own):
                raise MissingExtraError(
                    f"{self.kind} '{self.name}'", err.name, self.extra
                ) from None
            raise PluginError(
                f"{where}, which does not import ({err}); fix the target given to register() "
                "or reinstall the plugin"
            ) from None
        except Exception as err:  # noqa: BLE001 - any import-time failure is the plugin's
            raise PluginError(
                f"{where}, which fails to import ({type(err).__name__}: {err}); fix that module"
            ) from None
        try:
            return getattr(module, attr)
        except AttributeError:
            raise PluginError(f"{where}, but {module_name} has no '{attr}'") from None


@dataclass(frozen=True)
class Deferred:
    """The function ``"module:attr"``, imported at its first call.

    ``Updater("phri", Deferred("my_rules.updates:phri"))`` registers a rule whose maths (numpy,
    a simulator) loads only when an episode updates with it, so registering costs ``qlap
    --help`` nothing. It reports the target's module as its own (``__module__``), which is
    what a sweep's code fingerprint reads.
    """

    target: str

    def __post_init__(self) -> None:
        module, colon, attr = self.target.partition(":")
        if not (module and colon and attr):
            raise ValueError(f"Deferred({self.target!r}): name a function as 'module:attr'")
        object.__setattr__(self, "__module__", module)
        object.__setattr__(self, "__name__", attr)
        object.__setattr__(self, "__qualname__", attr)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return _imported(self.target)(*args, **kwargs)


@functools.cache
def _imported(target: str) -> Callable[..., Any]:
    module, _, attr = target.partition(":")
    return getattr(importlib.import_module(module), attr)


#: Checks a loaded object against its entry; returns what is wrong, or ``None``.
Check = Callable[[Entry, Any], str | None]


class Registry:
    """Names of one kind, in registration order (built-ins first)."""

    def __init__(self, kind: str, check: Check | None = None, skipped: str = "") -> None:
        self.kind = kind
        self.check = check
        #: Said after "unknown <kind>" errors, e.g. which plugins were skipped and why.
        self.skipped = skipped
        self._entries: dict[str, Entry] = {}

    def add(self, entry: Entry) -> None:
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
            hint = f" ({self.skipped})" if self.skipped else ""
            raise PluginError(
                f"unknown {self.kind} '{name}'; choose from {choices}{hint}"
            ) from None

    def load(self, name: str) -> Any:
        """The object registered as ``name``, checked; a :class:`PluginError` if it is bad."""
        entry = self.get(name)
        obj = entry.load()
        problem = self.check(entry, obj) if self.check is not None else None
        if problem:
            raise PluginError(f"plugin '{entry.plugin}' registered {self.kind} {problem}")
        return obj

    def names(self) -> list[str]:
        return list(self._entries)

    def __iter__(self) -> Iterator[Entry]:
        return iter(self._entries.values())

    def __contains__(self, name: object) -> bool:
        return name in self._entries
