"""What ``qlap parse`` reports: one interpretation and the Δθ every rule would apply to it."""

from __future__ import annotations

from typing import Any

import numpy as np

from qlap_cli.boundary import rule_delta, rule_terms
from qlap_cli.errors import BackendError, InterpretationError
from qlap_cli.interpretation import Interpretation
from qlap_cli.interpreter import Interpreter
from qlap_cli.scenario import Scenario
from qlap_cli.serialize import jsonable
from qlap_cli.updaters import FULL, UpdateInputs, Updater


def default_methods(rules: list[Updater]) -> list[Updater]:
    """The rules ``qlap parse`` shows unless told: every rule that uses the words or ΔΦ, but
    not those that need a second reading without ΔΦ or the weights (``no-context``,
    ``no-context-reference``): name them to see them."""
    return [r for r in rules if (r.uses_language or r.uses_dphi) and r.context and r.show_weights]


def explain(
    scn: Scenario,
    interpreter: Interpreter,
    updaters: dict[str, Updater],
    utterance: str,
    dphi: np.ndarray,
    weights: np.ndarray,
) -> dict[str, Any]:
    """Interpret ``utterance`` as each rule's interpreter sees it (rules that withhold ΔΦ or the
    weights get their own reading), then apply each rule in ``updaters``. The result is plain
    JSON-ready data; ``withheld`` has one entry per reading that withheld something.

    Silence (blank words) asks no model: as in ``qlap run``, it reads as gate 1, confidence 0,
    μ 0 (:func:`~qlap_cli.interpretation.silence`), and every rule handles it.
    A failure of the main reading (ΔΦ and weights shown) raises; a failure of a withheld
    reading is reported in its ``withheld`` entry (``error``, ``trace``), and only the rules
    that need it go without Δθ. ``terms`` holds, for each rule with an ``explain()``, the
    named terms it reports of its Δθ (QuickLAP: μ capped, w_φ, w_μ).
    """
    readings: dict[tuple[bool, bool], Interpretation] = {}
    failures: dict[tuple[bool, bool], dict[str, Any]] = {}

    def reading(context: bool, show_weights: bool) -> Interpretation | None:
        key = (context, show_weights)
        if key in failures:
            return None
        if key not in readings:
            readings[key] = interpreter.interpret(
                utterance,
                dphi if context else None,
                weights if show_weights else None,
                stages=FULL,
            )
        return readings[key]

    def secondary(context: bool, show_weights: bool) -> Interpretation | None:
        try:
            return reading(context, show_weights)
        except (InterpretationError, BackendError) as err:
            failures[(context, show_weights)] = {"error": str(err), "trace": jsonable(err.trace)}
            return None

    with_context = reading(True, True)
    names = scn.feature_names
    delta: dict[str, dict[str, float]] = {}
    terms: dict[str, dict[str, dict[str, float]]] = {}
    shown_to: dict[tuple[bool, bool], list[str]] = {}
    for name, upd in updaters.items():
        interp = None
        if upd.uses_language:
            shown_to.setdefault((upd.context, upd.show_weights), []).append(name)
            interp = secondary(upd.context, upd.show_weights)
            if interp is None:
                continue
        inputs = UpdateInputs(
            theta=weights,
            dphi=dphi,
            interpretation=interp,
            params=scn.learning,
            ground_truth=scn.ground_truth,
        )
        step = rule_delta(upd, inputs, names, 0)
        delta[name] = dict(zip(names, map(float, step), strict=True))
        explained = rule_terms(upd, inputs, names)
        if explained:
            terms[name] = {
                key: dict(zip(names, map(float, values), strict=True))
                for key, values in explained.items()
            }
    p = scn.learning
    out: dict[str, Any] = {
        "scenario": scn.name,
        "utterance": utterance,
        "features": list(names),
        "dphi": dict(zip(names, map(float, dphi), strict=True)),
        "weights": dict(zip(names, map(float, weights), strict=True)),
        **with_context.as_dict(names),
        "delta": delta,
        "terms": terms,
        "params": p.as_dict(),
        "backend": dict(interpreter.backend.describe()),
        "trace": jsonable(with_context.trace),
    }
    out["silent"] = not utterance.strip()
    out["withheld"] = [
        {
            "methods": methods,
            "dphi_shown": context,
            "weights_shown": show_weights,
            **(
                failures[(context, show_weights)]
                if (context, show_weights) in failures
                else readings[(context, show_weights)].as_dict(names)
            ),
        }
        for (context, show_weights), methods in shown_to.items()
        if not (context and show_weights)
    ]
    return out
