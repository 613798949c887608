"""Paraphrase banks: many wordings of each of the paper's six specificity levels, for any domain.

A bank (``prompts/paraphrases.yaml`` ships one; ``qlap compare --utterances FILE`` reads
another) lists per level ``hazard`` and ``other`` templates and per feature the nouns that fill
them. :func:`utterances_for` renders a bank for one scenario: about the feature its corrections
are about (:func:`target_feature`), with that feature's nouns. Every template and noun is
checked when the bank is read, with one line naming the file and the field.
"""

from __future__ import annotations

import string
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from importlib.resources import files
from typing import Any

import numpy as np
import yaml

from qlap_cli.errors import QlapError
from qlap_cli.fields import FieldReader, load_yaml

SHIPPED = "paraphrases.yaml"
KINDS = ("hazard", "other")
PLACEHOLDERS = ("object", "concept", "category")
LEVEL_KEYS = ("level", "name", "paper", *KINDS)


@dataclass(frozen=True)
class Level:
    level: int
    name: str
    paper: str
    templates: Mapping[str, tuple[str, ...]]


@dataclass(frozen=True)
class Bank:
    source: str
    levels: tuple[Level, ...]
    nouns: Mapping[str, Mapping[str, str]]


def read_bank(text: str, source: str) -> Bank:
    """Parse and check a bank's YAML ``text``; ``source`` names it in errors."""

    def error(where: str | None, message: str) -> QlapError:
        return QlapError(f"{source}: {where}: {message}" if where else f"{source}: {message}")

    try:
        raw = load_yaml(text)
    except (yaml.YAMLError, RecursionError) as err:
        raise error(None, f"not valid YAML ({getattr(err, 'problem', None) or err})") from None
    r = FieldReader(error)
    top = r.mapping(raw, None, ("levels", "features"))
    levels_raw = r.sequence(r.required(top, "levels"), "levels")
    if not levels_raw:
        raise error("levels", "must list at least one level")
    levels = []
    for i, item in enumerate(levels_raw):
        where = f"levels[{i}]"
        entry = r.mapping(item, where, LEVEL_KEYS)
        templates = {}
        for kind in KINDS:
            items = r.sequence(r.required(entry, kind, where), f"{where}.{kind}")
            if not items:
                raise error(f"{where}.{kind}", "must list at least one phrase")
            templates[kind] = tuple(
                _template(r, t, f"{where}.{kind}[{j}]", error) for j, t in enumerate(items)
            )
        levels.append(
            Level(
                level=r.integer(r.required(entry, "level", where), f"{where}.level", minimum=1),
                name=r.string(entry.get("name", ""), f"{where}.name"),
                paper=r.string(entry.get("paper", ""), f"{where}.paper"),
                templates=templates,
            )
        )
    nouns = {}
    for name, item in r.mapping(top.get("features", {}), "features").items():
        where = f"features.{name}"
        entry = r.mapping(item, where, PLACEHOLDERS)
        nouns[str(name)] = {
            k: _noun(r, r.required(entry, k, where), f"{where}.{k}", error) for k in PLACEHOLDERS
        }
    return Bank(source, tuple(levels), nouns)


def _template(r: FieldReader, value: Any, where: str, error) -> str:
    text = r.string(value, where).strip()
    if not text:
        raise error(where, "is empty; write the phrase")
    try:
        fields = [f for _, f, _, _ in string.Formatter().parse(text) if f is not None]
    except ValueError as err:
        raise error(where, f"is not a valid template ({err}); write braces as {{{{ }}}}") from None
    unknown = [f for f in fields if f not in PLACEHOLDERS]
    if unknown:
        raise error(
            where,
            f"uses {{{unknown[0]}}}; the placeholders are {', '.join(PLACEHOLDERS)}",
        )
    return text


def _noun(r: FieldReader, value: Any, where: str, error) -> str:
    text = r.string(value, where).strip()
    if not text or "{" in text or "}" in text:
        raise error(where, "must be a non-empty word or phrase without braces")
    return text


@cache
def shipped() -> Bank:
    """The bank shipped in the ``qlap_prompts`` package."""
    resource = files("qlap_prompts") / SHIPPED
    if not resource.is_file():
        raise QlapError(f"the paraphrase bank {SHIPPED} is missing from the qlap_prompts package")
    return read_bank(resource.read_text(encoding="utf-8"), f"qlap_prompts/{SHIPPED}")


def target_feature(features: Sequence[Any], initial: np.ndarray, truth: np.ndarray) -> Any:
    """The feature the corrections are about: the one whose weight moves most from the initial
    weights to the ground truth (the first on a tie)."""
    moves = np.abs(np.asarray(truth, dtype=float) - np.asarray(initial, dtype=float))
    return features[int(np.argmax(moves))]


def nouns_for(bank: Bank, feature: Any) -> dict[str, str]:
    """What the placeholders become for ``feature`` (the bank's entry, else its metadata)."""
    if feature.name in bank.nouns:
        return dict(bank.nouns[feature.name])
    words = feature.words or (feature.name.replace("_", " "),)
    return {
        "object": words[0],
        "concept": words[-1],
        "category": "obstacle" if feature.hazard else words[0],
    }


def levels_of(bank: Bank, scenario: Any) -> dict[str, int]:
    """Each rendered phrase's specificity level (1 most ambiguous)."""
    feature = target_feature(scenario.features, scenario.initial_weights, scenario.ground_truth)
    nouns = nouns_for(bank, feature)
    kind = "hazard" if feature.hazard else "other"
    out: dict[str, int] = {}
    for level in bank.levels:
        for t in level.templates[kind]:
            out.setdefault(t.format(**nouns), level.level)
    return out


def utterances_for(bank: Bank, scenario: Any) -> list[str]:
    """Every phrase of ``bank`` for ``scenario``, level by level, duplicates dropped."""
    return list(levels_of(bank, scenario))
