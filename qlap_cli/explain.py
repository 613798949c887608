"""What ``qlap parse`` reports: one interpretation and the Δθ every rule would apply to it."""

from __future__ import annotations

from typing import Any

import numpy as np

from qlap_cli.boundary import rule_delta
from qlap_cli.errors import BackendError, InterpretationError
from qlap_cli.interpretation import Interpretation
from qlap_cli.interpreter import Interpreter
from qlap_cli.scenario import Scenario
from qlap_cli.serialize import jsonable
from qlap_cli.updaters import FULL, UpdateInputs, Updater


def default_methods(rules: list[Updater]) -> list[Updater]:
    """The rules ``qlap parse`` shows unless told: every rule that uses the words or ΔΦ, but
    not those that need a second, context-free reading (``no-context``): name them to see them."""
    return [r for r in rules if (r.uses_language or r.uses_dphi) and r.context]


def explain(
    scn: Scenario,
    interpreter: Interpreter,
    updaters: dict[str, Updater],
    utterance: str,
    dphi: np.ndarray,
    weights: np.ndarray,
) -> dict[str, Any]:
    """Interpret ``utterance`` with and (for rules that withhold it) without ΔΦ, then apply each
    rule in ``updaters``. The result is plain JSON-ready data.

    A failure of the reading with ΔΦ raises; a failure of the reading without it is reported
    under ``no_context`` (``error``, ``trace``) and only the rules needing it go without Δθ.
    """
    from qlap_updaters import rules

    with_context = interpreter.interpret(utterance, dphi, weights, stages=FULL)
    without_context: Interpretation | None = None
    no_context_failure: dict[str, Any] | None = None
    names = scn.feature_names
    delta: dict[str, dict[str, float]] = {}
    for name, upd in updaters.items():
        interp = with_context
        if upd.uses_language and not upd.context:
            if without_context is None and no_context_failure is None:
                try:
                    without_context = interpreter.interpret(utterance, None, weights, stages=FULL)
                except (InterpretationError, BackendError) as err:
                    no_context_failure = {"error": str(err), "trace": jsonable(err.trace)}
            if without_context is None:
                continue
            interp = without_context
        inputs = UpdateInputs(
            theta=weights,
            dphi=dphi,
            interpretation=interp if upd.uses_language else None,
            params=scn.learning,
            ground_truth=scn.ground_truth,
        )
        delta[name] = dict(zip(names, map(float, rule_delta(upd, inputs, names, 0)), strict=True))
    p = scn.learning
    w_phi, w_mu = rules.fusion_weights(
        with_context.gate,
        with_context.confidence,
        alpha=p.alpha,
        k=p.k,
        eps_prior=p.eps_prior,
        eps_var=p.eps_var,
        p=p.p,
    )
    capped = rules.cap_mu(with_context.mu, dphi, p.cap)
    out: dict[str, Any] = {
        "scenario": scn.name,
        "utterance": utterance,
        "features": list(names),
        "dphi": dict(zip(names, map(float, dphi), strict=True)),
        "weights": dict(zip(names, map(float, weights), strict=True)),
        **with_context.as_dict(names),
        "mu_capped": dict(zip(names, map(float, capped), strict=True)),
        "w_phi": dict(zip(names, map(float, w_phi), strict=True)),
        "w_mu": dict(zip(names, map(float, w_mu), strict=True)),
        "delta": delta,
        "params": p.as_dict(),
        "backend": dict(interpreter.backend.describe()),
        "trace": jsonable(with_context.trace),
    }
    if without_context is not None:
        out["no_context"] = {
            **without_context.as_dict(names),
            "trace": jsonable(without_context.trace),
        }
    elif no_context_failure is not None:
        out["no_context"] = no_context_failure
    return out
