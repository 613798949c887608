"""The interface of a language backend: two stages, as the paper's LM_att and LM_pref.

A backend answers with raw values (lists or mappings keyed by feature name); the
:class:`~qlap_cli.interpreter.Interpreter` validates them, so a backend never needs to be trusted.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from qlap_cli.interpretation import InterpretationRequest


@dataclass(frozen=True)
class StageResult:
    """A stage's answer: ``values`` holds ``gate`` (attention) or ``confidence`` and ``mu``
    (preference); ``trace`` what was sent and received, for the result files."""

    values: Mapping[str, Any]
    trace: Mapping[str, Any] = field(default_factory=dict)


class LanguageBackend(ABC):
    """Turns an utterance in its physical context into gate, confidence and shift."""

    name: ClassVar[str]

    @abstractmethod
    def attend(self, request: InterpretationRequest) -> StageResult:
        """LM_att: which features the words attend to (``values["gate"]``, one per feature)."""

    @abstractmethod
    def prefer(self, request: InterpretationRequest) -> StageResult:
        """LM_pref: ``values["confidence"]`` and ``values["mu"]``; ``request.gate`` is set."""

    def describe(self) -> Mapping[str, Any]:
        """Settings worth recording in results (model, api base), never secrets."""
        return {"backend": self.name}
