"""Errors a user can act on: each renders as one line naming what is wrong and the fix."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any


class QlapError(Exception):
    """Base class: the CLI prints ``str(err)`` on one line and exits non-zero."""


class ScenarioError(QlapError):
    """A scenario file is missing, unreadable or has a bad value in a named field."""

    def __init__(self, path: Path | str | None, field: str | None, message: str) -> None:
        self.path = path
        self.field = field
        self.message = message
        where = str(path) if path is not None else "scenario"
        if field:
            where = f"{where}: {field}"
        super().__init__(f"{where}: {message}")


class PluginError(QlapError):
    """A plugin registered something malformed, or a name is not registered."""


class ContractError(PluginError):
    """A domain or a rule broke its contract mid-run (a NaN feature, a missing method, ...)."""


class MissingExtraError(QlapError):
    """A plugin needs an optional dependency that is not installed."""

    def __init__(self, what: str, module: str, extra: str) -> None:
        super().__init__(
            f"{what} needs the '{module}' package, which is not installed: "
            f'run pip install -e ".[{extra}]"'
        )


class InterpretationError(QlapError):
    """A language backend's reply could not be turned into a valid interpretation.

    ``trace`` holds what was sent and received (raw replies, prompt hash), so a recorded
    fallback shows what the model actually said.
    """

    def __init__(self, message: str, *, trace: Mapping[str, Any] | None = None) -> None:
        super().__init__(message)
        self.trace = dict(trace) if trace else {}


class BackendError(QlapError):
    """A language backend failed to answer (network, key, server).

    ``trace`` holds what the stage had sent and received before the failure, as for
    :class:`InterpretationError`.
    """

    def __init__(self, message: str, *, trace: Mapping[str, Any] | None = None) -> None:
        super().__init__(message)
        self.trace = dict(trace) if trace else {}
