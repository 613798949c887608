"""What a language backend is asked (:class:`InterpretationRequest`) and what it must give back
(:class:`Interpretation`), plus the validation every reply goes through.

Everything a backend returns is untrusted: :func:`validate_vector` checks length, type,
finiteness and range before any number reaches an update rule.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from qlap_cli.errors import InterpretationError
from qlap_cli.fields import short
from qlap_cli.scenario import FeatureSpec

# The paper's LM_pref prompt asks for mu between 0 and 6; signed shifts are allowed (the
# prompt also asks for a direction) but anything far outside that scale is a malformed reply.
MU_LIMIT = 100.0


@dataclass(frozen=True)
class InterpretationRequest:
    """One correction to interpret.

    ``dphi`` is ``None`` when the method withholds the physical context, ``weights`` when it
    withholds the current weights (the paper's No-Context baseline withholds both).
    ``gate`` is filled in for the preference stage with the attention stage's answer (paper
    Algorithm 1 passes r̂ to LM_pref). ``seed`` (the episode's) makes a sampling model's answer
    repeatable where the backend supports it.
    """

    utterance: str
    features: tuple[FeatureSpec, ...]
    dphi: np.ndarray | None
    weights: np.ndarray | None
    environment: str = ""
    gate: np.ndarray | None = None
    seed: int | None = None

    @property
    def feature_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.features)


@dataclass(frozen=True)
class Interpretation:
    """Gate r ∈ [0,1]^d, confidence m ∈ [0,1]^d and shift μ ∈ ℝ^d over the features.

    ``trace`` records, per language-model stage, what was sent and received (prompt hashes,
    raw replies, latency, repairs), for the result files.
    """

    gate: np.ndarray
    confidence: np.ndarray
    mu: np.ndarray
    trace: Mapping[str, Any] = field(default_factory=dict)

    def as_dict(self, names: Sequence[str]) -> dict[str, dict[str, float]]:
        return {
            "gate": dict(zip(names, map(float, self.gate), strict=True)),
            "confidence": dict(zip(names, map(float, self.confidence), strict=True)),
            "mu": dict(zip(names, map(float, self.mu), strict=True)),
        }


def silence(n: int) -> Interpretation:
    """What a correction without words says: every feature may matter (gate 1), nothing is
    asked for (μ 0) and nothing is said with any confidence (m 0).

    The physical correction is then in charge: QuickLAP's step becomes w_φΔΦ with
    w_φ = σ²/(σ²/(α(1 + ε_prior)) + 1) ≈ α (σ² = k²/ε_var^p, 1.44·10⁶ at the defaults), the
    authors' reference rule likewise, masked pHRI becomes lr(1 + ε_prior)ΔΦ, and the rules
    without a physical term (language-only, no-context) leave the weights where they are.
    """
    ones = np.ones(n)
    zeros = np.zeros(n)
    return Interpretation(gate=ones, confidence=zeros, mu=zeros.copy(), trace={"silence": True})


def validate_vector(
    value: Any,
    names: Sequence[str],
    key: str,
    *,
    low: float | None = None,
    high: float | None = None,
) -> np.ndarray:
    """Turn a backend's ``key`` answer into a float vector over ``names``, or raise.

    Accepts a list with one number per feature or a mapping keyed by feature name. Raises
    :class:`InterpretationError` with a message that can be shown to the model on a retry.
    """
    if isinstance(value, Mapping):
        unknown = [k for k in value if k not in names]
        if unknown:
            raise InterpretationError(
                f"'{key}' names unknown features: {', '.join(short(k) for k in unknown[:5])}"
            )
        missing = [n for n in names if n not in value]
        if missing:
            raise InterpretationError(f"'{key}' has no value for {', '.join(missing)}")
        items = [value[n] for n in names]
    elif isinstance(value, list | tuple):
        if len(value) != len(names):
            raise InterpretationError(
                f"'{key}' has {len(value)} values but there are {len(names)} features"
            )
        items = list(value)
    elif value is None:
        raise InterpretationError(f"the reply has no '{key}'")
    else:
        raise InterpretationError(
            f"'{key}' must be an object with a number for each of the {len(names)} features"
        )
    out = np.empty(len(names))
    for i, (name, item) in enumerate(zip(names, items, strict=True)):
        if isinstance(item, bool) or not isinstance(item, int | float):
            raise InterpretationError(f"'{key}' for {name} is {short(item)}, not a number")
        if not math.isfinite(item):
            raise InterpretationError(f"'{key}' for {name} is {item}, not a finite number")
        if (low is not None and item < low) or (high is not None and item > high):
            raise InterpretationError(f"'{key}' for {name} is {item}, outside [{low}, {high}]")
        out[i] = float(item)
    return out
