"""Aggregates of a sweep's rows, as the paper reports them (pure: rows in, tables out).

Rows are grouped by scenario, method and setting (the ``overrides`` column); a method at a
non-default setting is labelled ``method (overrides)`` in tables and figures.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from qlap_cli.errors import QlapError

#: What "the best setting" of a rule may minimise (``--tune-by``).
TUNE_METRICS = ("nmse", "replay_regret")


def tune_metric(name: str) -> str:
    if name not in TUNE_METRICS:
        raise QlapError(f"--tune-by {name}: choose one of {', '.join(TUNE_METRICS)}")
    return name


def mean_sem(values: Sequence[float]) -> tuple[float, float]:
    """Mean and standard error of the mean (0 for a single value)."""
    arr = np.asarray(values, dtype=float)
    if arr.size == 0:
        return math.nan, math.nan
    # Shifting by the first value keeps identical values exact: mean = that value, SEM = 0.
    shifted = arr - arr[0]
    sem = float(shifted.std(ddof=1) / math.sqrt(arr.size)) if arr.size > 1 else 0.0
    return float(arr[0] + shifted.mean()), sem


def label(method: str, overrides: str) -> str:
    """How tables name a method at a setting: ``phri (learning.lr.phri=2)``."""
    return f"{method} ({overrides})" if overrides else method


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _ok(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    return [r for r in rows if r.get("status") == "ok" and _number(r.get("nmse"))]


def _order(values: Iterable[str]) -> list[str]:
    return list(dict.fromkeys(values))


def _variant(row: dict[str, Any]) -> tuple[str, str]:
    return row["method"], str(row.get("overrides") or "")


def _describe(method: str, overrides: str) -> dict[str, str]:
    return {"method": method, "overrides": overrides, "label": label(method, overrides)}


def _across_utterances(rows: Sequence[dict[str, Any]], metric: str) -> tuple[float, float]:
    """Mean over seeds per utterance, then mean ± SEM across utterances (the paper's way)."""
    per_utt: dict[str, list[float]] = defaultdict(list)
    for r in rows:
        if _number(r.get(metric)):
            per_utt[r["utterance"]].append(float(r[metric]))
    return mean_sem([float(np.mean(v)) for v in per_utt.values()])


def by_scenario(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """NMSE and replay regret per (scenario, method, setting): mean over seeds per utterance,
    then mean ± SEM across utterances (the paper's per-scenario table)."""
    cells: dict[tuple[str, str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in _ok(rows):
        cells[(r["scenario"], *_variant(r))].append(r)
    out = []
    for (scenario, method, overrides), mine in cells.items():
        nmse, sem = _across_utterances(mine, "nmse")
        regret, regret_sem = _across_utterances(mine, "replay_regret")
        flips = [r["sign_flips"] for r in mine if _number(r.get("sign_flips"))]
        out.append(
            {
                "scenario": scenario,
                **_describe(method, overrides),
                "nmse": nmse,
                "sem": sem,
                # None where rows predate the measure (JSON has no NaN).
                "replay_regret": _finite(regret),
                "replay_regret_sem": _finite(regret_sem),
                "sign_flips": float(np.mean(flips)) if flips else None,
                "utterances": len({r["utterance"] for r in mine}),
                "episodes": len(mine),
            }
        )
    return out


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def by_utterance(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """NMSE per (utterance, method, setting), mean ± SEM over scenarios and seeds."""
    cells: dict[tuple[str, str, str], list[float]] = defaultdict(list)
    for r in _ok(rows):
        cells[(r["utterance"], *_variant(r))].append(r["nmse"])
    out = []
    for (utterance, method, overrides), values in cells.items():
        mean, sem = mean_sem(values)
        out.append(
            {
                "utterance": utterance,
                **_describe(method, overrides),
                "nmse": mean,
                "sem": sem,
                "episodes": len(values),
            }
        )
    return out


def convergence(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Mean ± SEM NMSE after each intervention, per method and setting (the paper's Fig. 3b)."""
    out = []
    ok = _ok(rows)
    for method, overrides in _order(_variant(r) for r in ok):
        mine = [r for r in ok if _variant(r) == (method, overrides)]
        k = 1
        curve = []
        while any(_number(r.get(f"nmse_after_{k}")) for r in mine):
            mean, sem = mean_sem(
                [r[f"nmse_after_{k}"] for r in mine if _number(r.get(f"nmse_after_{k}"))]
            )
            curve.append({"after": k, "nmse": mean, "sem": sem})
            k += 1
        out.append({**_describe(method, overrides), "curve": curve})
    return out


def best_settings(cells: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """For each method and each :data:`TUNE_METRICS` metric, the setting with the lowest value,
    per scenario and over all scenarios (the mean of the per-scenario values, among settings
    every scenario ran)."""
    out = []
    scenarios = _order(c["scenario"] for c in cells)
    for method in _order(c["method"] for c in cells):
        mine = [c for c in cells if c["method"] == method]
        for metric in TUNE_METRICS:
            for scenario in scenarios:
                pick = _lowest([c for c in mine if c["scenario"] == scenario], metric)
                if pick is not None:
                    out.append(_best(scenario, method, metric, pick["overrides"], pick[metric]))
            per_setting: dict[str, list[float]] = defaultdict(list)
            for c in mine:
                if c[metric] is not None:
                    per_setting[c["overrides"]].append(c[metric])
            overall = [
                {"overrides": o, metric: float(np.mean(v))}
                for o, v in per_setting.items()
                if len(v) == len(scenarios)
            ]
            pick = _lowest(overall, metric)
            if pick is not None:
                out.append(_best(None, method, metric, pick["overrides"], pick[metric]))
    return out


def _lowest(cells: Sequence[dict[str, Any]], metric: str) -> dict[str, Any] | None:
    finite = [c for c in cells if c[metric] is not None and math.isfinite(c[metric])]
    return min(finite, key=lambda c: c[metric]) if finite else None


def _best(scenario: str | None, method: str, metric: str, overrides: str, value: float):
    return {
        "scenario": scenario,
        "method": method,
        "metric": metric,
        "overrides": overrides,
        "value": value,
    }


def tuned(
    cells: Sequence[dict[str, Any]], best: Sequence[dict[str, Any]], metric: str
) -> list[dict[str, Any]]:
    """Each method at its best setting by ``metric``, per scenario (empty when no method ran
    at more than one setting)."""
    if len({(c["method"], c["overrides"]) for c in cells}) == len({c["method"] for c in cells}):
        return []
    chosen = {
        (b["scenario"], b["method"]): b["overrides"]
        for b in best
        if b["metric"] == metric and b["scenario"] is not None
    }
    return [c for c in cells if chosen.get((c["scenario"], c["method"])) == c["overrides"]]


def summarise(rows: Sequence[dict[str, Any]], tune_by: str = "nmse") -> dict[str, Any]:
    failed = [r for r in rows if r.get("status") != "ok"]
    cells = by_scenario(rows)
    best = best_settings(cells)
    return {
        "episodes": len(rows),
        "failed": len(failed),
        "scenarios": _order(r["scenario"] for r in rows),
        "methods": _order(r["method"] for r in rows),
        "labels": _order(label(*_variant(r)) for r in rows),
        "utterances": _order(r["utterance"] for r in rows),
        "by_scenario": cells,
        "by_utterance": by_utterance(rows),
        "convergence": convergence(rows),
        "best": best,
        "tune_by": tune_by,
        "tuned": tuned(cells, best, tune_by),
    }
