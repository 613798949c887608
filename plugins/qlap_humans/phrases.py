"""The shipped phrase banks (``prompts/humans.yaml``), filled from a scenario's feature metadata."""

from __future__ import annotations

from functools import cache
from importlib.resources import files
from typing import Any

import numpy as np
import yaml

from qlap_cli.api import FeatureSpec, QlapError

BANK = "humans.yaml"
MORE, LESS = "more", "less"


@cache
def bank() -> dict[str, Any]:
    """The parsed phrase banks shipped in the ``qlap_prompts`` package."""
    resource = files("qlap_prompts") / BANK
    if not resource.is_file():
        raise QlapError(f"the phrase bank {BANK} is missing from the qlap_prompts package")
    return yaml.safe_load(resource.read_text(encoding="utf-8"))


def word_for(feature: FeatureSpec) -> str:
    """How a person names ``feature``: the first of its ``words``, else its name in words."""
    return feature.words[0] if feature.words else feature.name.replace("_", " ")


def request(model: str, direction: str, feature: FeatureSpec, rng: np.random.Generator) -> str:
    """A phrase of ``model``'s bank asking for ``direction`` (more or less) of ``feature``."""
    options = bank()[model][direction]["hazard" if feature.hazard else "other"]
    return str(rng.choice(options)).format(word=word_for(feature))


def phrase(model: str, rng: np.random.Generator) -> str:
    """A phrase of ``model``'s bank that needs no feature."""
    return str(rng.choice(bank()[model]))
