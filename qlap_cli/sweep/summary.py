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

import itertools
import math
from collections import defaultdict
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from qlap_cli.errors import QlapError
from qlap_cli.sweep import stats, tuning

#: What "the best setting" of a rule may minimise (``--tune-by``).
TUNE_METRICS = ("nmse", "replay_regret")
#: What a cell is keyed by besides its group: the rule and its setting.
VARIANT = ("method", "overrides")
#: The measures every table gives an interval for, each with whether lower is better; the
#: replay of the weights' direction at ‖θ*‖ is the headline behaviour measure, the raw
#: replay (whose value depends on how large the weights grew) is kept beside it.
METRICS = {"nmse": True, "replay_regret_direction": True, "replay_regret": True}
#: What the pairwise table calls the pooled scope.
ALL_SCENARIOS = "all scenarios"
#: What makes two matched units the same unit besides the rule's setting.
UNIT = ("scenario", "human", "utterance", "seed")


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
        direction, direction_sem = _across_utterances(mine, "replay_regret_direction")
        flips = [r["sign_flips"] for r in mine if _finite(r.get("sign_flips"))]
        copies = seed_copies(mine)
        out.append(
            {
                "scenario": scenario,
                "human": human,
                **_describe(method, overrides),
                "nmse": nmse,
                "sem": sem,
                **_interval(mine, "nmse", ""),
                "replay_regret_direction": direction,
                "replay_regret_direction_sem": direction_sem,
                **_interval(mine, "replay_regret_direction"),
                "replay_regret": regret,
                "replay_regret_sem": regret_sem,
                **_interval(mine, "replay_regret"),
                "sign_flips": float(np.mean(flips)) if flips else math.nan,
                "utterances": len({r["utterance"] for r in mine}),
                "episodes": len(mine),
                "seed_copies": copies,
                "seed_spread": _seed_spread(mine, "nmse"),
                "utterance_outcomes": _utterance_outcomes(mine, "nmse"),
                "bimodal": [m for m in METRICS if bimodal_across_seeds(mine, m)],
                **left.get((scenario, human, method, overrides), {"degraded": 0, "failed": 0}),
            }
        )
    return out


def _measure(row: dict[str, Any], metric: str) -> float:
    value = row.get(metric)
    return float(value) if _finite(value) else math.nan


def _values(rows: Iterable[dict[str, Any]], metric: str) -> list[float]:
    return [float(r[metric]) for r in rows if _finite(r.get(metric))]


def _interval(
    rows: Sequence[dict[str, Any]],
    metric: str,
    prefix: str | None = None,
    factor: str = "utterance",
) -> dict:
    """A cell's ``ci`` (95 % two-way bootstrap interval of the mean over its ``factor`` ×
    seed table, :func:`~qlap_cli.sweep.stats.crossed_ci`), ``n`` (rows with the measure)
    and ``n_effective`` (distinct outcomes), keyed ``<metric>_ci`` and so on unless
    ``prefix`` is given ("" for NMSE's plain names)."""
    mine = [r for r in rows if _finite(r.get(metric))]
    values = _values(mine, metric)
    grid = stats.table(values, [r[factor] for r in mine], _seed_columns(mine))
    ci = stats.crossed_ci(grid)
    head = f"{metric}_" if prefix is None else prefix
    return {
        f"{head}ci": None if ci is None else list(ci),
        f"{head}n": len(values),
        f"{head}n_effective": stats.effective_n(values),
    }


def _seed_columns(rows: Sequence[dict[str, Any]]) -> list[int]:
    """Each row's seed as its rank among its scenario's seeds: the columns of a crossed
    table, so scenarios whose seeds differ (``--seeds N`` counts from each scenario's own)
    still share columns."""
    seeds: dict[Any, set] = defaultdict(set)
    for r in rows:
        seeds[r.get("scenario")].add(r["seed"])
    rank = {
        scenario: {seed: i for i, seed in enumerate(sorted(values, key=str))}
        for scenario, values in seeds.items()
    }
    return [rank[r.get("scenario")][r["seed"]] for r in rows]


def _outcome(row: dict[str, Any]) -> tuple:
    """What an episode ended with: its learned weights (its NMSE in files without them)."""
    weights = tuple(v for k, v in sorted(row.items()) if k.startswith("w_"))
    return weights or (row.get("nmse"),)


def seed_copies(rows: Sequence[dict[str, Any]]) -> int:
    """How many of a cell's rows end bit for bit as a row of another seed with the same
    utterance did: those seeds replayed one episode, so they are copies, not replicates."""
    seen: dict[tuple, set] = defaultdict(set)
    copies = 0
    for r in rows:
        key = (r["utterance"], _outcome(r))
        if seen[key] and r["seed"] not in seen[key]:
            copies += 1
        seen[key].add(r["seed"])
    return copies


def _seed_spread(rows: Sequence[dict[str, Any]], metric: str) -> float:
    """How much the seeds move a cell's ``metric``: the pooled standard deviation across
    seeds within each utterance (NaN with one seed)."""
    per_utt: dict[str, list[float]] = defaultdict(list)
    for r in rows:
        if _finite(r.get(metric)):
            per_utt[r["utterance"]].append(float(r[metric]))
    return stats.within_spread(list(per_utt.values()))


def _utterance_outcomes(rows: Sequence[dict[str, Any]], metric: str) -> int:
    """How many distinct per-utterance means a cell has (1 for a rule that ignores words)."""
    per_utt: dict[str, list[float]] = defaultdict(list)
    for r in rows:
        if _finite(r.get(metric)):
            per_utt[r["utterance"]].append(float(r[metric]))
    return stats.effective_n([mean_sem(v)[0] for v in per_utt.values()])


#: Seeds that move a cell's NMSE by less than this share of its mean are near-copies.
NEAR_COPIES = 1e-3


def bimodal_across_seeds(rows: Sequence[dict[str, Any]], metric: str) -> bool:
    """Whether, for any utterance, the cell's outcomes across seeds fall in two clumps
    (:func:`~qlap_cli.sweep.stats.bimodal`)."""
    per_utt: dict[str, list[float]] = defaultdict(list)
    for r in rows:
        if _finite(r.get(metric)):
            per_utt[r["utterance"]].append(float(r[metric]))
    return any(stats.bimodal(v) for v in per_utt.values())


def cell_warnings(cells: Sequence[dict[str, Any]]) -> list[str]:
    """One line per cell whose seeds are copies or whose outcome is bimodal across seeds."""
    out = []
    for c in cells:
        name = f"{c['scenario']} · {c['label']}" + (
            "" if c["human"] == "expert" else f" · {c['human']}"
        )
        if c["seed_copies"]:
            out.append(
                f"{name}: {c['seed_copies']} of {c['episodes']} rows repeat another seed's "
                f"episode bit for bit (effective n {c['n_effective']}): its seeds are copies, "
                "not replicates"
            )
        elif _finite(c.get("seed_spread")) and c["seed_spread"] < NEAR_COPIES * abs(c["nmse"]):
            out.append(
                f"{name}: its seeds move NMSE by {c['seed_spread']:.2g} (standard deviation "
                f"within an utterance, under {100 * NEAR_COPIES:g} % of its mean): they are "
                "near-copies, not replicates: "
                + (
                    f"its interval rests on its {c['utterances']} utterances alone"
                    if c["utterance_outcomes"] > 1
                    else "its interval over them is too narrow"
                )
            )
        if c["bimodal"]:
            out.append(
                f"{name}: {', '.join(c['bimodal'])} bimodal across seeds (two clumps apart): "
                "its mean describes neither"
            )
    return out


def by_human(
    cells: Sequence[dict[str, Any]], rows: Sequence[dict[str, Any]] | None = None
) -> list[dict[str, Any]]:
    """The robustness table from :func:`by_scenario`'s cells: NMSE and replay regrets per
    (human, method, setting), the mean over scenarios of each scenario's value ± SEM across
    scenarios (with one scenario, that scenario's own mean ± SEM). With the sweep's ``rows``,
    each has the two-way bootstrap interval over its (scenario, utterance) × seed table."""
    pooled: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    for r in _ok(_with_overrides(rows or [])):
        pooled[(r["human"], r["method"], r["overrides"])].append(
            {**r, "cluster": (r["scenario"], r["utterance"])}
        )
    groups: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    for c in cells:
        groups[(c["human"], c["method"], c["overrides"])].append(c)
    out = []
    for (human, method, overrides), mine in groups.items():
        entry = {"human": human, **_describe(method, overrides), "scenarios": len(mine)}
        for metric in METRICS:
            sem, head = _sem_key(metric), "" if metric == "nmse" else f"{metric}_"
            values = [c[metric] for c in mine if _finite(c.get(metric))]
            if len(mine) == 1:
                entry[metric], entry[sem] = mine[0].get(metric, math.nan), mine[0].get(sem)
            else:
                entry[metric], entry[sem] = mean_sem(values)
            group = pooled.get((human, method, overrides))
            if group:
                entry.update(_interval(group, metric, head, factor="cluster"))
            elif len(mine) == 1:
                entry[f"{head}ci"] = mine[0].get(f"{head}ci")
        entry["episodes"] = sum(c["episodes"] for c in mine)
        entry["degraded"] = sum(c["degraded"] for c in mine)
        entry["failed"] = sum(c["failed"] for c in mine)
        out.append(entry)
    return out


def by_utterance(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """NMSE per (utterance, human, method, setting), mean ± SEM over scenarios and seeds."""
    rows = _with_overrides(rows)
    keys = ("utterance", "human", *VARIANT)
    cells: dict[tuple, list[dict[str, Any]]] = {k: [] for k in _order_keys(rows, *keys)}
    for r in _ok(rows):
        cells[tuple(r[k] for k in keys)].append(r)
    left = _left_out(rows, *keys)
    out = []
    for (utterance, human, method, overrides), mine in cells.items():
        mean, sem = mean_sem(_values(mine, "nmse"))
        out.append(
            {
                "utterance": utterance,
                "human": human,
                **_describe(method, overrides),
                "nmse": mean,
                "sem": sem,
                **_interval(mine, "nmse", "", factor="scenario"),
                "episodes": len(mine),
                **left.get((utterance, human, method, overrides), {"degraded": 0, "failed": 0}),
            }
        )
    return out


def convergence(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """NMSE after each intervention, per human, method and setting (the paper's Fig. 3b): mean,
    SEM and bootstrap interval over the distinct episodes (copies counted once, see
    :func:`_distinct_curves`)."""
    out = []
    ok = _ok(_with_overrides(rows))
    for human, method, overrides in _order_keys(ok, "human", *VARIANT):
        mine = [
            r for r in ok if (r["human"], r["method"], r["overrides"]) == (human, method, overrides)
        ]
        distinct = _distinct_curves(mine)
        k = 1
        curve = []
        while any(_finite(r.get(f"nmse_after_{k}")) for r in mine):
            values = _values(distinct, f"nmse_after_{k}")
            mean, sem = mean_sem(values)
            ci = stats.bootstrap_ci(values)
            curve.append(
                {
                    "after": k,
                    "nmse": mean,
                    "sem": sem,
                    "ci": None if ci is None else list(ci),
                    "n": len(values),
                }
            )
            k += 1
        out.append(
            {
                "human": human,
                **_describe(method, overrides),
                "curve": curve,
                "episodes": len(mine),
                "distinct_episodes": len(distinct),
            }
        )
    return out


def _distinct_curves(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per distinct learning curve: a row whose NMSE after every update repeats
    another's bit for bit (the same episode reported under another utterance, or a seed
    that changed nothing) is left out, so copies do not shrink the spread."""
    seen: dict[tuple, dict[str, Any]] = {}
    for r in rows:
        k, key = 1, [r.get("scenario")]
        while f"nmse_after_{k}" in r:
            key.append(r[f"nmse_after_{k}"])
            k += 1
        seen.setdefault((*key, r.get("nmse")), r)
    return list(seen.values())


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


def _sem_key(metric: str) -> str:
    return "sem" if metric == "nmse" else f"{metric}_sem"


def _override_items(overrides: str) -> list[tuple[str, str]]:
    return [
        (item.partition("=")[0], item) for item in overrides.split("; ") if item.partition("=")[1]
    ]


def _shared_keys(rows: Sequence[dict[str, Any]]) -> set[str]:
    """The override keys every rule ran with (a ``--set`` axis, not one rule's ``--tune``)."""
    per_method: dict[str, set[str]] = defaultdict(set)
    for r in rows:
        per_method[r["method"]].update(k for k, _ in _override_items(r["overrides"]))
    return set.intersection(*per_method.values()) if per_method else set()


def reference_labels(data_labels: Sequence[str], rows: Sequence[dict[str, Any]], against: str):
    """The labels ``--against`` names: a rule's every setting, or one ``rule (setting)``."""
    if against in data_labels:
        return [against]
    mine = _order(label(r["method"], r["overrides"]) for r in rows if r["method"] == against)
    if not mine:
        raise QlapError(
            f"--against {against}: not a rule of this sweep; choose one of "
            f"{', '.join(_order([*(r['method'] for r in rows), *data_labels]))}"
        )
    return mine


#: Rows keyed by label, then by matched unit (see :func:`matched_units`).
Units = dict[str, dict[tuple, dict[str, Any]]]


def matched_units(rows: Sequence[dict[str, Any]]) -> Units:
    """The ok rows of each label, keyed by their unit: (scenario, human, utterance, seed, the
    part of the setting every rule shares), so two labels' rows on the same unit match."""
    ok = _ok(_with_overrides(rows))
    shared = _shared_keys(ok)
    out: Units = defaultdict(dict)
    for r in ok:
        setting = "; ".join(item for k, item in _override_items(r["overrides"]) if k in shared)
        out[label(r["method"], r["overrides"])][(*(str(r[k]) for k in UNIT), setting)] = r
    return out


def compare_labels(
    units: Units,
    rule: str,
    reference: str,
    metric: str,
    scenarios: Sequence[str] | None = None,
    human: str | None = None,
) -> stats.Paired:
    """``rule`` against ``reference`` on ``metric`` over their matched units, within
    ``scenarios`` and ``human`` when given (see :func:`~qlap_cli.sweep.stats.paired`)."""
    matched = [
        (units[rule][u], r)
        for u, r in units.get(reference, {}).items()
        if u in units.get(rule, {})
        and (scenarios is None or u[0] in scenarios)
        and (human is None or u[1] == human)
    ]
    references = [b for _, b in matched]
    return stats.paired(
        [_measure(a, metric) for a, _ in matched],
        [_measure(b, metric) for b in references],
        lower_is_better=METRICS.get(metric, True),
        rows=[(b["scenario"], b["human"], b["overrides"], b["utterance"]) for b in references],
        cols=_seed_columns(references),
    )


def pairwise(rows: Sequence[dict[str, Any]], against: str | None = None) -> dict[str, Any]:
    """Every other rule against the reference (``against``, default the sweep's first rule),
    per scenario and person and over all scenarios, for each measure the rows have: the
    paired difference over matched units (:func:`matched_units`), its interval, probability
    of improvement, sign-test p, Holm-adjusted p across every entry of that measure, and the
    verdict (lower is better for every measure)."""
    ok = _ok(_with_overrides(rows))
    if not ok:
        return {"against": against, "reference": [], "entries": []}
    labels = _order(label(r["method"], r["overrides"]) for r in ok)
    against = against or ok[0]["method"]
    refs = reference_labels(labels, ok, against)
    units = matched_units(ok)
    scenarios = _order(r["scenario"] for r in ok)
    humans = _order(r["human"] for r in ok)
    scopes = [(s, [s]) for s in scenarios]
    if len(scenarios) > 1:
        scopes.append((ALL_SCENARIOS, scenarios))
    entries = []
    for metric in (m for m in METRICS if any(_finite(r.get(m)) for r in ok)):
        family = []
        for human, (scope, members), ref, rule in itertools.product(
            humans, scopes, refs, [x for x in labels if x not in refs]
        ):
            result = compare_labels(units, rule, ref, metric, members, human)
            if result.n:
                family.append(
                    {
                        "scope": scope,
                        "human": human,
                        "metric": metric,
                        "rule": rule,
                        "reference": ref,
                        **result.as_dict(),
                    }
                )
        for entry, adjusted in zip(family, stats.holm([e["p_value"] for e in family]), strict=True):
            entry["p_adjusted"] = adjusted
        entries += family
    return {
        "against": against,
        "reference": refs,
        "lower_is_better": {
            m: METRICS[m] for m in METRICS if any(e["metric"] == m for e in entries)
        },
        "units": "matched on scenario, human, utterance, seed and shared setting; "
        "a pair repeating another exactly counts once",
        "correction": "Holm across every entry of a metric",
        "entries": entries,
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
    rows: Sequence[dict[str, Any]],
    tune_by: str = "nmse",
    *,
    against: str | None = None,
    tune_on: str = "reported",
) -> dict[str, Any]:
    """Counts and tables of ``rows``; NaN stands for a mean with no ok row (null in JSON).
    ``against`` is the pairwise table's reference rule (default: the first rule); ``tune_on``
    is the split the tuned table's settings are chosen on (:mod:`.tuning`)."""
    rows = _with_overrides(rows)
    left = _left_out(rows)
    counts = left.get((), {"degraded": 0, "failed": 0})
    cells = by_scenario(rows)
    best = best_settings(cells)
    pairs = pairwise(rows, against)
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
        "by_human": by_human(cells, rows),
        "by_utterance": by_utterance(rows),
        "convergence": convergence(rows),
        "best": best,
        "tune_by": tune_by,
        "pairwise": pairs,
        "warnings": cell_warnings(cells),
        **tuning.tables(rows, cells, tune_by, tuning.parse_split(tune_on), by_scenario),
    }
