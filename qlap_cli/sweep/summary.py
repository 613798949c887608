"""Aggregates of a sweep's rows, as the paper reports them (pure: rows in, tables out).

Every mean is over ``ok`` rows only. ``degraded`` rows (a correction fell back to the
physical-only step, so the rule was not applied as specified) and ``failed`` rows are left out
of it and counted beside it, per cell, so a table never passes off a fallback as the method.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np


def mean_sem(values: Sequence[float]) -> tuple[float, float]:
    """Mean and standard error of the mean (0 for a single value)."""
    arr = np.asarray(values, dtype=float)
    if arr.size == 0:
        return math.nan, math.nan
    # Shifting by the first value keeps identical values exact: mean = that value, SEM = 0.
    shifted = arr - arr[0]
    sem = float(shifted.std(ddof=1) / math.sqrt(arr.size)) if arr.size > 1 else 0.0
    return float(arr[0] + shifted.mean()), sem


def _ok(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    return [r for r in rows if r.get("status") == "ok" and _finite(r.get("nmse"))]


def _finite(value: Any) -> bool:
    return isinstance(value, int | float) and math.isfinite(value)


def _left_out(rows: Iterable[dict[str, Any]], *keys: str) -> dict[tuple, dict[str, int]]:
    """Per group of ``keys``: how many rows are degraded and how many failed (any row that is
    not ok counts as failed)."""
    counts: dict[tuple, dict[str, int]] = defaultdict(lambda: {"degraded": 0, "failed": 0})
    for r in rows:
        if r.get("status") == "ok" and _finite(r.get("nmse")):
            continue
        kind = "degraded" if r.get("status") == "degraded" else "failed"
        counts[tuple(r.get(k) for k in keys)][kind] += 1
    return counts


def _order(values: Iterable[str]) -> list[str]:
    return list(dict.fromkeys(values))


def by_scenario(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """NMSE per (scenario, method): mean over seeds per utterance, then mean ± SEM across
    utterances (the paper's per-scenario table)."""
    cells: dict[tuple[str, str], dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    left = _left_out(rows, "scenario", "method")
    for key in _order_keys(rows, "scenario", "method"):
        cells[key]  # every group gets a cell, even one with no ok row
    for r in _ok(rows):
        cells[(r["scenario"], r["method"])][r["utterance"]].append(r["nmse"])
    out = []
    for (scenario, method), per_utt in cells.items():
        mean, sem = mean_sem([float(np.mean(v)) for v in per_utt.values()])
        n = sum(len(v) for v in per_utt.values())
        out.append(
            {
                "scenario": scenario,
                "method": method,
                "nmse": mean,
                "sem": sem,
                "utterances": len(per_utt),
                "episodes": n,
                **left.get((scenario, method), {"degraded": 0, "failed": 0}),
            }
        )
    return out


def _order_keys(rows: Iterable[dict[str, Any]], *keys: str) -> list[tuple]:
    return list(dict.fromkeys(tuple(r.get(k) for k in keys) for r in rows))


def by_utterance(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """NMSE per (utterance, method), mean ± SEM over scenarios and seeds (robustness table)."""
    cells: dict[tuple[str, str], list[float]] = {
        key: [] for key in _order_keys(rows, "utterance", "method")
    }
    for r in _ok(rows):
        cells[(r["utterance"], r["method"])].append(r["nmse"])
    left = _left_out(rows, "utterance", "method")
    return [
        {
            "utterance": u,
            "method": m,
            "nmse": mean_sem(v)[0],
            "sem": mean_sem(v)[1],
            "episodes": len(v),
            **left.get((u, m), {"degraded": 0, "failed": 0}),
        }
        for (u, m), v in cells.items()
    ]


def convergence(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Mean ± SEM NMSE after each intervention, per method (the paper's Fig. 3b)."""
    out = []
    ok = _ok(rows)
    for method in _order(r["method"] for r in ok):
        mine = [r for r in ok if r["method"] == method]
        k = 1
        curve = []
        while any(isinstance(r.get(f"nmse_after_{k}"), int | float) for r in mine):
            mean, sem = mean_sem(
                [
                    r[f"nmse_after_{k}"]
                    for r in mine
                    if isinstance(r.get(f"nmse_after_{k}"), int | float)
                ]
            )
            curve.append({"after": k, "nmse": mean, "sem": sem})
            k += 1
        out.append({"method": method, "curve": curve, "episodes": len(mine)})
    return out


def summarise(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Counts and tables of ``rows``; NaN stands for a mean with no ok row (null in JSON)."""
    left = _left_out(rows)
    counts = left.get((), {"degraded": 0, "failed": 0})
    return {
        "episodes": len(rows),
        "ok": len(rows) - counts["degraded"] - counts["failed"],
        "degraded": counts["degraded"],
        "failed": counts["failed"],
        "means_over": "ok rows only; degraded and failed rows are left out and counted",
        "scenarios": _order(r["scenario"] for r in rows),
        "methods": _order(r["method"] for r in rows),
        "utterances": _order(r["utterance"] for r in rows),
        "by_scenario": by_scenario(rows),
        "by_utterance": by_utterance(rows),
        "convergence": convergence(rows),
    }
