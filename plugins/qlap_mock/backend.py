"""The ``mock`` language backend: :mod:`qlap_mock.interpreter` behind the two-stage interface."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from qlap_cli.api import InterpretationRequest, LanguageBackend, StageResult
from qlap_mock.interpreter import UNATTENDED_CONFIDENCE, Reading, interpret


def _read(request: InterpretationRequest) -> Reading:
    # A tuple makes the reading cacheable: attend and prefer on one request read once.
    dphi = None if request.dphi is None else tuple(np.asarray(request.dphi, dtype=float).tolist())
    return interpret(request.utterance, request.features, dphi)


class MockBackend(LanguageBackend):
    """Offline, deterministic and sub-millisecond; it reads the words and grounds vague ones in ΔΦ.

    Both stages come from one reading, so they always agree with each other.
    """

    name: ClassVar[str] = "mock"

    def __init__(self, model: str | None = None, api_base: str | None = None, **_: Any) -> None:
        """Accept and ignore network settings, so a scenario can switch backends unedited."""

    def attend(self, request: InterpretationRequest) -> StageResult:
        reading = _read(request)
        attended = [f.name for f, g in zip(request.features, reading.gate, strict=True) if g]
        return StageResult(
            values={"gate": list(reading.gate)},
            trace={"reason": reading.summary, "attended": attended},
        )

    def prefer(self, request: InterpretationRequest) -> StageResult:
        reading = _read(request)
        confidence, mu = list(reading.confidence), list(reading.mu)
        reasons = dict(zip(request.feature_names, reading.reasons, strict=True))
        if request.gate is not None:
            # LM_pref is told which features LM_att chose: a feature a different gate left out
            # gets no shift, one it added that the words do not touch stays unsure.
            for i, g in enumerate(np.asarray(request.gate, dtype=float).tolist()):
                if g <= 0.0 and mu[i] != 0.0:
                    confidence[i], mu[i] = UNATTENDED_CONFIDENCE, 0.0
                    reasons[request.feature_names[i]] = "left out by the gate"
        return StageResult(
            values={"confidence": confidence, "mu": mu},
            trace={"reason": reading.summary, "features": {k: v for k, v in reasons.items() if v}},
        )
