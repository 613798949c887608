"""Reading checked values out of parsed YAML, with one-line errors that name the field.

The scenario loader and the domain plugins share this, so a bad value reads the same way
wherever it sits: ``<file>: <field>: <what is wrong>; <the fix>``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

#: Builds the exception for a bad ``field`` (``None`` for the whole file) and a message.
ErrorFactory = Callable[[str | None, str], Exception]


def describe(value: Any) -> str:
    """A short phrase for a value in an error message (``the text 'big'``, ``a list``)."""
    if value is None:
        return "nothing"
    if isinstance(value, bool):
        return f"the boolean {value}"
    if isinstance(value, str):
        return f"the text {value!r}"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, Mapping):
        return "a mapping"
    return f"{type(value).__name__} {value!r}"


class FieldReader:
    """Checks for one file; every failure raises ``error(field, message)``."""

    def __init__(self, error: ErrorFactory) -> None:
        self.error = error

    def mapping(
        self, value: Any, where: str | None, keys: Sequence[str] | None = None
    ) -> Mapping[str, Any]:
        """``value`` as a mapping; with ``keys``, any other key is an error."""
        if not isinstance(value, Mapping):
            expected = f"a mapping with keys {', '.join(keys)}" if keys else "a mapping"
            raise self.error(where, f"must be {expected}, not {describe(value)}")
        if keys is not None:
            for key in value:
                if key not in keys:
                    name = f"{where}.{key}" if where else str(key)
                    raise self.error(name, f"unknown key; expected one of {', '.join(keys)}")
        return value

    def required(self, mapping: Mapping[str, Any], key: str, where: str | None = None) -> Any:
        if mapping.get(key) is None:
            raise self.error(f"{where}.{key}" if where else key, "is required but missing")
        return mapping[key]

    def sequence(self, value: Any, where: str) -> list[Any]:
        if not isinstance(value, list):
            raise self.error(where, f"must be a list, not {describe(value)}")
        return value

    def string(self, value: Any, where: str) -> str:
        if not isinstance(value, str):
            raise self.error(where, f"must be text, not {describe(value)}")
        return value

    def number(
        self,
        value: Any,
        where: str,
        *,
        minimum: float | None = None,
        maximum: float | None = None,
        positive: bool = False,
    ) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(where, f"must be a number, not {describe(value)}")
        if not math.isfinite(value):
            raise self.error(where, f"must be a finite number, not {value}")
        if positive and value <= 0:
            raise self.error(where, f"must be positive, not {value}")
        self._in_range(value, where, minimum, maximum)
        return float(value)

    def integer(
        self, value: Any, where: str, *, minimum: int | None = None, maximum: int | None = None
    ) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(where, f"must be a whole number, not {describe(value)}")
        self._in_range(value, where, minimum, maximum)
        return value

    def _in_range(
        self, value: float, where: str, minimum: float | None, maximum: float | None
    ) -> None:
        if minimum is not None and value < minimum:
            raise self.error(where, f"must be at least {minimum}, not {value}")
        if maximum is not None and value > maximum:
            raise self.error(where, f"must be at most {maximum}, not {value}")

    def boolean(self, value: Any, where: str) -> bool:
        if not isinstance(value, bool):
            raise self.error(where, f"must be true or false, not {describe(value)}")
        return value

    def choice(self, value: Any, where: str, options: Sequence[str]) -> str:
        if value not in options:
            raise self.error(where, f"is {value!r}; choose one of {', '.join(options)}")
        return value

    def numbers(self, value: Any, where: str, n: int, shape: str) -> list[float]:
        """Exactly ``n`` numbers, e.g. ``shape="[x, y]"`` for a point."""
        if not isinstance(value, list | tuple) or len(value) != n:
            raise self.error(where, f"must be {n} numbers {shape}, not {value!r}")
        return [self.number(x, f"{where}[{i}]") for i, x in enumerate(value)]
