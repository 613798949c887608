"""Reading checked values out of parsed YAML, with one-line errors that name the field.

The scenario loader and the domain plugins share this, so a bad value reads the same way
wherever it sits: ``<file>: <field>: <what is wrong>; <the fix>``.
"""

from __future__ import annotations

import math
import reprlib
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import yaml

#: Builds the exception for a bad ``field`` (``None`` for the whole file) and a message.
ErrorFactory = Callable[[str | None, str], Exception]

#: Most values a YAML document may hold once its aliases are expanded (a scenario has hundreds).
MAX_YAML_VALUES = 1_000_000
#: The longest YAML text read, in characters: a scenario is a few thousand, and parsing a
#: million written-out values would take minutes and gigabytes before any check could run.
MAX_YAML_CHARS = 1_000_000

_short = reprlib.Repr()
_short.maxlevel, _short.maxlist, _short.maxtuple, _short.maxdict = 3, 6, 6, 6
_short.maxstring, _short.maxother, _short.maxlong = 60, 60, 40


def short(value: Any) -> str:
    """A bounded repr for error messages: a huge or deeply aliased value prints in a line."""
    return _short.repr(value)


def describe(value: Any) -> str:
    """A short phrase for a value in an error message (``the text 'big'``, ``a list``)."""
    if value is None:
        return "nothing"
    if isinstance(value, bool):
        return f"the boolean {value}"
    if isinstance(value, str):
        return f"the text {short(value)}"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, Mapping):
        return "a mapping"
    return f"{type(value).__name__} {short(value)}"


class _StrictLoader(yaml.SafeLoader):
    """YAML's safe loader, except that a key given twice in one mapping is an error (plain
    YAML silently keeps the last)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen: dict[Any, Any] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                first = seen.setdefault(key, key_node)
            except TypeError:  # an unhashable key: the base class reports it
                break
            if first is not key_node:
                raise yaml.constructor.ConstructorError(
                    "while reading a mapping",
                    node.start_mark,
                    f"the key {short(key)} is given twice (first on line "
                    f"{first.start_mark.line + 1})",
                    key_node.start_mark,
                )
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node: yaml.ScalarNode) -> int:
        # Python refuses to read an integer of more than sys.get_int_max_str_digits() digits
        # (a ValueError from deep inside the loader).
        try:
            return super().construct_yaml_int(node)
        except ValueError:
            raise yaml.constructor.ConstructorError(
                None,
                None,
                f"the integer {short(node.value)} has {len(node.value):,} digits, too many to be "
                "a number qlap can use",
                node.start_mark,
            ) from None


_StrictLoader.add_constructor("tag:yaml.org,2002:int", _StrictLoader.construct_yaml_int)


def load_yaml(text: str) -> Any:
    """Parse ``text`` as YAML: duplicate keys are a ``yaml.YAMLError``, and so are an integer
    too long for Python to read, a text over :data:`MAX_YAML_CHARS` characters and a document
    whose aliases expand to more than :data:`MAX_YAML_VALUES` values (a "billion laughs")."""
    if len(text) > MAX_YAML_CHARS:
        raise yaml.YAMLError(
            f"it is {len(text):,} characters long and qlap reads at most {MAX_YAML_CHARS:,} "
            "(a scenario is a few thousand: is a long list written out in full?)"
        )
    data = yaml.load(text, Loader=_StrictLoader)  # noqa: S506 - a SafeLoader subclass
    if _expanded_size(data, {}) > MAX_YAML_VALUES:
        raise yaml.YAMLError(
            f"its aliases expand to more than {MAX_YAML_VALUES} values; write the data out"
        )
    return data


def _expanded_size(value: Any, memo: dict[int, int]) -> int:
    """How many values ``value`` holds with every alias expanded, counting each shared node
    once (so the count takes time linear in the document, not in its expansion)."""
    if not isinstance(value, list | dict):
        return 1
    known = memo.get(id(value))
    if known is not None:
        return known
    memo[id(value)] = 1  # a self-referencing alias counts once
    items = value.values() if isinstance(value, dict) else value
    total = 1
    for item in items:
        total += _expanded_size(item, memo)
        if total > MAX_YAML_VALUES:
            break
    memo[id(value)] = total
    return total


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
        if any("\ud800" <= c <= "\udfff" for c in value):  # e.g. a "\udcff" escape in YAML
            raise self.error(where, "is not valid Unicode text (it holds a lone surrogate)")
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

    def declared(self, value: Any, where: str, param: Any) -> Any:
        """``value`` checked against a declared :class:`qlap_cli.updaters.Param` (its type
        and range)."""
        if param.type is bool:
            return self.boolean(value, where)
        if param.type is int:
            return self.integer(value, where, minimum=param.low, maximum=param.high)
        return self.number(
            value,
            where,
            minimum=param.low,
            maximum=param.high,
            positive=getattr(param, "positive", False),
        )

    def boolean(self, value: Any, where: str) -> bool:
        if not isinstance(value, bool):
            raise self.error(where, f"must be true or false, not {describe(value)}")
        return value

    def choice(self, value: Any, where: str, options: Sequence[str]) -> str:
        if value not in options:
            raise self.error(where, f"is {short(value)}; choose one of {', '.join(options)}")
        return value

    def numbers(self, value: Any, where: str, n: int, shape: str) -> list[float]:
        """Exactly ``n`` numbers, e.g. ``shape="[x, y]"`` for a point."""
        if not isinstance(value, list | tuple) or len(value) != n:
            raise self.error(where, f"must be {n} numbers {shape}, not {short(value)}")
        return [self.number(x, f"{where}[{i}]") for i, x in enumerate(value)]
