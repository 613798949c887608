"""Runs a language backend's two stages (LM_att, then LM_pref given the gate) and validates
everything it returns."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from qlap_cli.backends import LanguageBackend
from qlap_cli.errors import BackendError, InterpretationError
from qlap_cli.interpretation import (
    MU_LIMIT,
    Interpretation,
    InterpretationRequest,
    silence,
    validate_vector,
)
from qlap_cli.scenario import FeatureSpec, utterance_problem
from qlap_cli.updaters import ATTENTION, FULL


class Interpreter:
    """Interprets utterances for one feature set with one backend; ``seed`` (the episode's) is
    passed on so that a sampling model answers the same prompt the same way."""

    def __init__(
        self,
        backend: LanguageBackend,
        features: Sequence[FeatureSpec],
        environment: str = "",
        seed: int | None = None,
    ) -> None:
        self.backend = backend
        self.features = tuple(features)
        self.environment = environment
        self.seed = seed
        self.names = tuple(f.name for f in self.features)

    def interpret(
        self,
        utterance: str | None,
        dphi: np.ndarray | None,
        weights: np.ndarray | None,
        *,
        stages: str = FULL,
    ) -> Interpretation:
        """Gate, confidence and shift for ``utterance``; ``dphi=None`` withholds the physical
        context and ``weights=None`` the current weights.

        With ``stages="attention"`` only LM_att is asked; confidence and shift are then zero.
        Silence (``None`` or blank words) asks no model: see
        :func:`~qlap_cli.interpretation.silence`.
        Raises :class:`~qlap_cli.errors.InterpretationError` on a reply that fails validation
        (or the backend's :class:`~qlap_cli.errors.BackendError`); its ``trace`` holds every
        stage that ran, by name, the attention stage with its gate when the preference failed.
        """
        if stages not in (ATTENTION, FULL):
            raise ValueError(f"stages must be {ATTENTION!r} or {FULL!r}")
        if utterance is None or not utterance.strip():
            return silence(len(self.names))
        # Words from a person model, a transcript or a study window, never checked up front.
        if (problem := utterance_problem(utterance)) is not None:
            raise InterpretationError(f"the utterance {problem}; no model was asked")
        request = InterpretationRequest(
            utterance=utterance,
            features=self.features,
            dphi=None if dphi is None else np.asarray(dphi, dtype=float),
            weights=None if weights is None else np.asarray(weights, dtype=float),
            environment=self.environment,
            seed=self.seed,
        )
        try:
            attention = self.backend.attend(request)
            gate = validate_vector(
                _plain(attention.values.get("gate")), self.names, "gate", low=0, high=1
            )
        except (InterpretationError, BackendError) as err:
            err.trace = {"attention": err.trace}
            raise
        trace = {"attention": dict(attention.trace)}
        if stages == ATTENTION:
            zeros = np.zeros(len(self.names))
            return Interpretation(gate=gate, confidence=zeros, mu=zeros.copy(), trace=trace)
        try:
            preference = self.backend.prefer(dataclasses.replace(request, gate=gate))
            values = preference.values
            confidence = validate_vector(
                _plain(values.get("confidence")), self.names, "confidence", low=0, high=1
            )
            mu = validate_vector(
                _plain(values.get("mu")), self.names, "mu", low=-MU_LIMIT, high=MU_LIMIT
            )
        except (InterpretationError, BackendError) as err:
            # The attention stage succeeded: keep its gate beside the failed preference.
            named_gate = dict(zip(self.names, map(float, gate), strict=True))
            err.trace = {
                "attention": {**trace["attention"], "gate": named_gate},
                "preference": err.trace,
            }
            raise
        trace["preference"] = dict(preference.trace)
        return Interpretation(gate=gate, confidence=confidence, mu=mu, trace=trace)


def _plain(value):
    """numpy arrays and scalars as plain Python lists/floats, so validation sees one type."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value
