"""Aggregates of a sweep's rows, as the paper reports them (pure: rows in, tables out).

Rows are grouped by scenario, simulated person (the ``human`` column), method and setting (the
``overrides`` column); a method at a non-default setting is labelled ``method (overrides)`` in
tables and figures. :func:`by_human` is the robustness table: each rule with each person,
over every scenario. Every mean is over ``ok`` rows only. ``degraded`` rows (a correction fell
back to the physical-only step, so the rule was not applied as specified) and ``failed`` rows
are left out of it and counted beside it, per cell, so a table never passes off a fallback as
the method.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from qlap_cli.errors import QlapError
from qlap_cli.sweep import tuning

#: What "the best setting" of a rule may minimise (``--tune-by``).
TUNE_METRICS = ("nmse", "replay_regret")
#: What a cell is keyed by besides its group: the rule and its setting.
VARIANT = ("method", "overrides")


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


def _finite(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _ok(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    return [r for r in rows if r.get("status") == "ok" and _finite(r.get("nmse"))]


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


def _order_keys(rows: Iterable[dict[str, Any]], *keys: str) -> list[tuple]:
    return list(dict.fromkeys(tuple(r.get(k) for k in keys) for r in rows))


def _with_overrides(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows with an ``overrides`` text ("" for the defaults, and in files made before sweeps
    had axes) and a ``human`` (``expert`` in files made before human models)."""
    return [
        {**r, "overrides": str(r.get("overrides") or ""), "human": str(r.get("human") or "expert")}
        for r in rows
    ]


def _describe(method: str, overrides: str) -> dict[str, str]:
    return {"method": method, "overrides": overrides, "label": label(method, overrides)}


def _across_utterances(rows: Sequence[dict[str, Any]], metric: str) -> tuple[float, float]:
    """Mean over seeds per utterance, then mean ± SEM across utterances (the paper's way);
    with one utterance (a person who chose their own words, say), mean ± SEM across seeds."""
    per_utt: dict[str, list[float]] = defaultdict(list)
    for r in rows:
        if _finite(r.get(metric)):
            per_utt[r["utterance"]].append(float(r[metric]))
    if len(per_utt) == 1:
        return mean_sem(next(iter(per_utt.values())))
    return mean_sem([float(np.mean(v)) for v in per_utt.values()])


def by_scenario(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """NMSE and replay regret per (scenario, human, method, setting): mean over seeds per
    utterance, then mean ± SEM across utterances (the paper's per-scenario table); NaN where
    no ok row has the measure."""
    rows = _with_overrides(rows)
    keys = ("scenario", "human", *VARIANT)
    cells: dict[tuple, list[dict[str, Any]]] = {k: [] for k in _order_keys(rows, *keys)}
    for r in _ok(rows):
        cells[tuple(r[k] for k in keys)].append(r)
    left = _left_out(rows, *keys)
    out = []
    for (scenario, human, method, overrides), mine in cells.items():
        nmse, sem = _across_utterances(mine, "nmse")
        regret, regret_sem = _across_utterances(mine, "replay_regret")
        flips = [r["sign_flips"] for r in mine if _finite(r.get("sign_flips"))]
        out.append(
            {
                "scenario": scenario,
                "human": human,
                **_describe(method, overrides),
                "nmse": nmse,
                "sem": sem,
                "replay_regret": regret,
                "replay_regret_sem": regret_sem,
                "sign_flips": float(np.mean(flips)) if flips else math.nan,
                "utterances": len({r["utterance"] for r in mine}),
                "episodes": len(mine),
                **left.get((scenario, human, method, overrides), {"degraded": 0, "failed": 0}),
            }
        )
    return out


def by_human(cells: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The robustness table from :func:`by_scenario`'s cells: NMSE and replay regret per
    (human, method, setting), the mean over scenarios of each scenario's value ± SEM across
    scenarios (with one scenario, that scenario's own mean ± SEM)."""
    groups: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    for c in cells:
        groups[(c["human"], c["method"], c["overrides"])].append(c)
    out = []
    for (human, method, overrides), mine in groups.items():
        entry = {"human": human, **_describe(method, overrides), "scenarios": len(mine)}
        for metric, sem in (("nmse", "sem"), ("replay_regret", "replay_regret_sem")):
            values = [c[metric] for c in mine if _finite(c[metric])]
            if len(mine) == 1:
                entry[metric], entry[sem] = mine[0][metric], mine[0][sem]
            else:
                entry[metric], entry[sem] = mean_sem(values)
        entry["episodes"] = sum(c["episodes"] for c in mine)
        entry["degraded"] = sum(c["degraded"] for c in mine)
        entry["failed"] = sum(c["failed"] for c in mine)
        out.append(entry)
    return out


def by_utterance(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """NMSE per (utterance, human, method, setting), mean ± SEM over scenarios and seeds."""
    rows = _with_overrides(rows)
    keys = ("utterance", "human", *VARIANT)
    cells: dict[tuple, list[float]] = {k: [] for k in _order_keys(rows, *keys)}
    for r in _ok(rows):
        cells[tuple(r[k] for k in keys)].append(r["nmse"])
    left = _left_out(rows, *keys)
    out = []
    for (utterance, human, method, overrides), values in cells.items():
        mean, sem = mean_sem(values)
        out.append(
            {
                "utterance": utterance,
                "human": human,
                **_describe(method, overrides),
                "nmse": mean,
                "sem": sem,
                "episodes": len(values),
                **left.get((utterance, human, method, overrides), {"degraded": 0, "failed": 0}),
            }
        )
    return out


def convergence(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Mean ± SEM NMSE after each intervention, per human, method and setting (the paper's
    Fig. 3b)."""
    out = []
    ok = _ok(_with_overrides(rows))
    for human, method, overrides in _order_keys(ok, "human", *VARIANT):
        mine = [
            r for r in ok if (r["human"], r["method"], r["overrides"]) == (human, method, overrides)
        ]
        k = 1
        curve = []
        while any(_finite(r.get(f"nmse_after_{k}")) for r in mine):
            mean, sem = mean_sem(
                [r[f"nmse_after_{k}"] for r in mine if _finite(r.get(f"nmse_after_{k}"))]
            )
            curve.append({"after": k, "nmse": mean, "sem": sem})
            k += 1
        out.append(
            {"human": human, **_describe(method, overrides), "curve": curve, "episodes": len(mine)}
        )
    return out


def best_settings(cells: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """For each method with each simulated person and each :data:`TUNE_METRICS` metric, the
    setting with the lowest value, per scenario and over all scenarios (the mean of the
    per-scenario values, among settings every scenario ran)."""
    out = []
    scenarios = _order(c["scenario"] for c in cells)
    for human, method in _order_keys(cells, "human", "method"):
        mine = [c for c in cells if (c["human"], c["method"]) == (human, method)]
        for metric in TUNE_METRICS:
            for scenario in scenarios:
                pick = _lowest([c for c in mine if c["scenario"] == scenario], metric)
                if pick is not None:
                    out.append(
                        _best(scenario, human, method, metric, pick["overrides"], pick[metric])
                    )
            per_setting: dict[str, list[float]] = defaultdict(list)
            for c in mine:
                if _finite(c[metric]):
                    per_setting[c["overrides"]].append(c[metric])
            overall = [
                {"overrides": o, metric: float(np.mean(v))}
                for o, v in per_setting.items()
                if len(v) == len(scenarios)
            ]
            pick = _lowest(overall, metric)
            if pick is not None:
                out.append(_best(None, human, method, metric, pick["overrides"], pick[metric]))
    return out


def _lowest(cells: Sequence[dict[str, Any]], metric: str) -> dict[str, Any] | None:
    finite = [c for c in cells if _finite(c[metric])]
    return min(finite, key=lambda c: c[metric]) if finite else None


def _best(
    scenario: str | None, human: str, method: str, metric: str, overrides: str, value: float
) -> dict[str, Any]:
    return {
        "scenario": scenario,
        "human": human,
        "method": method,
        "metric": metric,
        "overrides": overrides,
        "value": value,
    }


def with_human(name: str, human: str, data: dict[str, Any]) -> str:
    """A row's name, with its simulated person unless every row had the paper's expert."""
    return name if data.get("humans", ["expert"]) == ["expert"] else f"{name} · {human}"


def table_rows(data: dict[str, Any], group: str) -> list[tuple[str, str]]:
    """The (group value, human) pairs a table has rows for, in the sweep's order."""
    present = {(c[group], c.get("human", "expert")) for c in data[f"by_{group}"]}
    humans = data.get("humans", ["expert"])
    return [(g, h) for g in data[f"{group}s"] for h in humans if (g, h) in present]


def summarise(
    rows: Sequence[dict[str, Any]], tune_by: str = "nmse", tune_on: str = "reported"
) -> dict[str, Any]:
    """Counts and tables of ``rows``; NaN stands for a mean with no ok row (null in JSON).
    ``tune_on`` is the split the tuned table's settings are chosen on (:mod:`.tuning`)."""
    rows = _with_overrides(rows)
    left = _left_out(rows)
    counts = left.get((), {"degraded": 0, "failed": 0})
    cells = by_scenario(rows)
    best = best_settings(cells)
    return {
        "episodes": len(rows),
        "ok": len(rows) - counts["degraded"] - counts["failed"],
        "degraded": counts["degraded"],
        "failed": counts["failed"],
        "means_over": "ok rows only; degraded and failed rows are left out and counted",
        "scenarios": _order(r["scenario"] for r in rows),
        "humans": _order(r["human"] for r in rows),
        "methods": _order(r["method"] for r in rows),
        "labels": _order(label(r["method"], r["overrides"]) for r in rows),
        "utterances": _order(r["utterance"] for r in rows),
        "by_scenario": cells,
        "by_human": by_human(cells),
        "by_utterance": by_utterance(rows),
        "convergence": convergence(rows),
        "best": best,
        "tune_by": tune_by,
        **tuning.tables(rows, cells, tune_by, tuning.parse_split(tune_on), by_scenario),
    }
