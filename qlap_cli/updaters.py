"""The interface of a learning rule: which language it needs, its parameters, and its pure
update function.

Declaring a rule is plain data: this module imports no numpy, so registering rules costs
``qlap --help`` nothing (the arrays and the scenario types are named only in annotations).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

    from qlap_cli.interpretation import Interpretation
    from qlap_cli.scenario import LearningParams

#: What a rule needs from the language backend.
NO_LANGUAGE = "none"
ATTENTION = "attention"
FULL = "full"
LANGUAGE_NEEDS = (NO_LANGUAGE, ATTENTION, FULL)


@dataclass(frozen=True)
class UpdateInputs:
    """Everything a rule may use at one correction; rules must not mutate the arrays.

    ``params`` is the scenario's ``learning:`` block: every parameter the installed rules
    declare, by name (``params["damping"]``, or ``params.alpha``), and each rule's learning
    rate (``params.rate("phri")``).
    """

    theta: np.ndarray
    dphi: np.ndarray
    interpretation: Interpretation | None
    params: LearningParams
    ground_truth: np.ndarray


@dataclass(frozen=True)
class Param:
    """A parameter a rule reads from the scenario's ``learning:`` block.

    ``learning: {name: value}`` is checked against ``type`` and the range [``low``, ``high``]
    (and, with ``positive``, must be above 0) when the scenario loads; a scenario that leaves
    it out gets ``default``.
    """

    name: str
    default: float | int | bool
    type: type = float
    low: float | None = None
    high: float | None = None
    description: str = ""
    positive: bool = False

    def __post_init__(self) -> None:
        if self.type not in (float, int, bool):
            raise ValueError(f"Param {self.name!r}: type must be float, int or bool")
        if self.type is bool:
            if not isinstance(self.default, bool):
                raise ValueError(f"Param {self.name!r}: the default must be True or False")
            return
        if isinstance(self.default, bool) or not isinstance(self.default, int | float):
            raise ValueError(f"Param {self.name!r}: the default must be a number")
        if self.type is int and not isinstance(self.default, int):
            raise ValueError(f"Param {self.name!r}: the default must be a whole number")
        if self.positive and self.default <= 0:
            raise ValueError(f"Param {self.name!r}: the default must be above 0")
        if not math.isfinite(self.default) or not self.in_range(self.default):
            raise ValueError(
                f"Param {self.name!r}: the default {self.default} is outside "
                f"[{self.low}, {self.high}]"
            )

    def in_range(self, value: float) -> bool:
        return (self.low is None or value >= self.low) and (self.high is None or value <= self.high)


@dataclass(frozen=True)
class Updater:
    """A named learning rule.

    ``language`` says which interpretation stages it needs (``none``, ``attention`` for the gate
    only, ``full`` for gate, confidence and shift); ``context`` is False when the interpreter
    must not see ΔΦ and ``show_weights`` False when it must not see the current weights (the
    paper's No-Context baseline withholds both); ``uses_dphi`` is False for rules whose
    ``delta`` never reads ΔΦ (``qlap parse`` leaves out rules that use neither ΔΦ nor words);
    ``params`` declares the rule's own ``learning:`` parameters. ``delta`` returns Δθ.

    ``explain``, if given, shows how the rule arrives at its Δθ in ``qlap parse``: called with
    the same inputs as ``delta``, it returns named per-feature terms (``{"w_phi": array}``),
    one number per feature each.
    """

    name: str
    delta: Callable[[UpdateInputs], np.ndarray]
    language: str = NO_LANGUAGE
    context: bool = True
    description: str = ""
    uses_dphi: bool = True
    params: tuple[Param, ...] = ()
    show_weights: bool = True
    explain: Callable[[UpdateInputs], Mapping[str, np.ndarray]] | None = None

    def __post_init__(self) -> None:
        if self.language not in LANGUAGE_NEEDS:
            raise ValueError(
                f"Updater {self.name!r}: language must be one of {', '.join(LANGUAGE_NEEDS)}"
            )
        if not callable(self.delta):
            raise ValueError(f"Updater {self.name!r}: delta must be a function of UpdateInputs")
        if self.explain is not None and not callable(self.explain):
            raise ValueError(f"Updater {self.name!r}: explain must be a function of UpdateInputs")
        object.__setattr__(self, "params", tuple(self.params))

    @property
    def uses_language(self) -> bool:
        return self.language != NO_LANGUAGE
