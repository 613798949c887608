"""The interface of a learning rule: which language it needs, and its pure update function."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from qlap_cli.interpretation import Interpretation
from qlap_cli.scenario import LearningParams

#: What a rule needs from the language backend.
NO_LANGUAGE = "none"
ATTENTION = "attention"
FULL = "full"


@dataclass(frozen=True)
class UpdateInputs:
    """Everything a rule may use at one correction; rules must not mutate the arrays."""

    theta: np.ndarray
    dphi: np.ndarray
    interpretation: Interpretation | None
    params: LearningParams
    ground_truth: np.ndarray


@dataclass(frozen=True)
class Updater:
    """A named learning rule.

    ``language`` says which interpretation stages it needs (``none``, ``attention`` for the gate
    only, ``full`` for gate, confidence and shift); ``context`` is False when the interpreter
    must not see ΔΦ and ``show_weights`` False when it must not see the current weights (the
    paper's No-Context baseline withholds both). ``delta`` returns Δθ.
    """

    name: str
    delta: Callable[[UpdateInputs], np.ndarray]
    language: str = NO_LANGUAGE
    context: bool = True
    show_weights: bool = True
    description: str = ""

    @property
    def uses_language(self) -> bool:
        return self.language != NO_LANGUAGE
