"""Open-loop replay: what other rules learn from a recorded session's corrections and words.

Each correction's recorded ΔΦ and words are handed, in order, to each rule, starting from the
scenario's initial weights. Where the rule would ask the language model exactly what was
asked live (same stages, same context, bitwise the same weights), the live interpretation is
reused, so replaying the live rule reproduces its weights exactly; anywhere else the words
are interpreted anew with the backend.

What it can tell: how each rule would have read this person's words and weighed this
person's physical corrections. What it cannot: the robot never drives with the replayed
weights, so neither the person's later corrections (they reacted to the live robot) nor ΔΦ
itself (measured against the live robot's counterfactual plan) follow the replayed rule.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from qlap_cli.api import (
    Correction,
    Interpret,
    Interpretation,
    InterpretationError,
    Interpreter,
    QlapError,
    Updater,
    apply_rule,
    get_rule,
    interpreter_reader,
    nmse,
    nmse_mean,
    rule_names,
)

REPLAY = "replay.json"


def replay(
    data: Mapping[str, Any], scn: Any, updaters: Sequence[Updater], backend: Any | None
) -> dict[str, Any]:
    """Replay ``updaters`` on the session ``data`` of scenario ``scn``."""
    names = scn.feature_names
    if list(data["features"]) != list(names):
        raise QlapError(
            f"scenario {scn.name}: its features {', '.join(names)} are not the session's "
            f"({', '.join(data['features'])}); replay with the session's own scenario.yaml"
        )
    initial = np.array([data["weights_initial"][n] for n in names], dtype=float)
    if not np.array_equal(initial, scn.initial_weights):
        raise QlapError(
            f"scenario {scn.name}: its initial weights are not the session's; "
            "replay with the session's own scenario.yaml"
        )
    corrections = [
        Correction(i, c["steps"][0], c["steps"][1], np.array(d, dtype=float), c["words"])
        for i, (c, d) in enumerate(zip(data["corrections"], data["dphi_per_update"], strict=True))
    ]
    live = [initial, *(np.array(w, dtype=float) for w in data["weights_per_update"])]
    live_rule = get_rule(data["method"]) if data["method"] in rule_names() else None
    reasons = {f["update"]: f["reason"] for f in data.get("fallbacks", [])}
    fresh = None
    if backend is not None:
        fresh = interpreter_reader(
            Interpreter(backend, scn.features, scn.environment, seed=data.get("seed"))
        )
    truth = scn.ground_truth
    rows = []
    for upd in updaters:
        if upd.uses_language and fresh is None:
            raise QlapError(f"--methods: {upd.name} reads the words; give it a --backend")
        theta = initial.copy()
        weights, fallbacks, reused = [], [], 0
        for i, corr in enumerate(corrections):
            same = (
                live_rule is not None
                and upd.uses_language
                and (upd.language, upd.context) == (live_rule.language, live_rule.context)
                and np.array_equal(theta, live[i])
            )
            interpret = fresh
            if same:
                interpret = _recorded(data["interpretations"][i], reasons.get(i + 1), names)
                reused += 1
            done = apply_rule(scn, upd, corr, theta, interpret)
            theta = done.after
            weights.append(theta)
            if done.fallback is not None:
                fallbacks.append(done.fallback)
        rows.append(
            {
                "method": upd.name,
                "final_weights": scn.weights_dict(theta),
                "weights_per_update": [list(map(float, w)) for w in weights],
                "nmse": nmse(theta, truth),
                "nmse_mean": nmse_mean(theta, truth),
                "nmse_per_update": [nmse(w, truth) for w in weights],
                "interpretations_reused": reused,
                "fallbacks": fallbacks,
            }
        )
    return {
        "scenario": scn.name,
        "live_method": data["method"],
        "live_final_weights": data["final_weights"],
        "live_nmse": data["nmse"],
        "corrections": len(corrections),
        "backend": dict(backend.describe()) if backend is not None else {"backend": None},
        "methods": rows,
    }


def _recorded(
    entry: Mapping[str, Any] | None, reason: str | None, names: Sequence[str]
) -> Interpret:
    """Reads words by handing back what the live session got: its interpretation, or the
    same failure."""

    def interpret(correction: Correction, theta: np.ndarray, updater: Updater) -> Interpretation:
        if entry is None:
            raise InterpretationError(reason or "the live session had no interpretation here")
        return Interpretation(
            gate=np.array([entry["gate"][n] for n in names], dtype=float),
            confidence=np.array([entry["confidence"][n] for n in names], dtype=float),
            mu=np.array([entry["mu"][n] for n in names], dtype=float),
            trace={"reused": "the live session's interpretation", **entry.get("trace", {})},
        )

    return interpret


def print_replay(report: Mapping[str, Any], console: Any) -> None:
    from rich.table import Table

    rows = report["methods"]
    names = list(rows[0]["final_weights"]) if rows else []
    table = Table(
        title=f"open-loop replay of {report['corrections']} corrections · {report['scenario']} "
        f"(live: {report['live_method']})"
    )
    table.add_column("method")
    for name in names:
        table.add_column(name, justify="right")
    table.add_column("NMSE", justify="right")
    table.add_column("reused", justify="right")
    table.add_row(
        f"live {report['live_method']}",
        *(f"{report['live_final_weights'][n]:.3f}" for n in names),
        f"{report['live_nmse']:.4f}",
        "",
        style="bold",
    )
    for row in rows:
        table.add_row(
            row["method"],
            *(f"{row['final_weights'][n]:.3f}" for n in names),
            f"{row['nmse']:.4f}",
            str(row["interpretations_reused"]),
        )
    console.print(table)
    for row in rows:
        for fb in row["fallbacks"]:
            console.print(
                f"{row['method']} update {fb['update']}: physical-only — {fb['reason']}",
                markup=False,
            )
