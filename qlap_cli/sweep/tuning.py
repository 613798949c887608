"""Choosing each rule's setting on one part of a sweep and reporting it on another (``--tune-on``).

A rule run at several settings (``--tune``, ``--set``) is shown in the tuned table at one
setting per (scenario, simulated person). Which rows chose it is the *split*:

* ``reported`` — the rows the table reports (in-sample: the choice saw the numbers it shows;
  qlap's default, and what every table before ``--tune-on`` did);
* ``seeds:K`` — the K smallest seeds of each scenario choose, the other seeds are reported;
* ``scenarios`` — leave one scenario out: a scenario's setting is the one with the lowest mean
  over the *other* scenarios (every setting they all ran), reported on that scenario's rows.

The selection metric is ``--tune-by`` (``nmse`` or ``replay_regret``), the same per-scenario
mean the tables show (mean over seeds per utterance, then over utterances). Pure: rows in,
tables out.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from qlap_cli.errors import QlapError

SPLITS = ("reported", "seeds:K", "scenarios")
METRIC_WORDS = {
    "nmse": "mean NMSE against θ*",
    "replay_regret": "mean replay regret (θ*-return lost by the final weights)",
}


@dataclass(frozen=True)
class Split:
    """Where the choice of a setting is made: ``kind`` is reported, seeds or scenarios."""

    kind: str = "reported"
    k: int = 0

    @property
    def text(self) -> str:
        return f"seeds:{self.k}" if self.kind == "seeds" else self.kind


def parse_split(text: str) -> Split:
    """``reported``, ``seeds:K`` (K ≥ 1) or ``scenarios`` (``--tune-on``)."""
    name, sep, count = text.strip().partition(":")
    if name == "seeds" and sep:
        if not (count.isdigit() and int(count) > 0):
            raise QlapError(f"--tune-on {text}: seeds:K needs a whole number K ≥ 1, e.g. seeds:2")
        return Split("seeds", int(count))
    if name in ("reported", "scenarios") and not sep:
        return Split(name)
    raise QlapError(f"--tune-on {text}: choose one of {', '.join(SPLITS)}")


def check_split(split: Split, scenario_count: int, seed_count: int | None) -> None:
    """A split the sweep can make, before anything runs: ``seeds:K`` needs more than K seeds
    per scenario, ``scenarios`` more than one scenario (``seed_count`` ``None``: unknown)."""
    if split.kind == "seeds" and seed_count is not None and seed_count <= split.k:
        raise QlapError(
            f"--tune-on {split.text}: the sweep has {seed_count} seed"
            f"{'' if seed_count == 1 else 's'} per scenario, so none would be left to report; "
            f"give --seeds more than {split.k}"
        )
    if split.kind == "scenarios" and scenario_count < 2:
        raise QlapError(
            "--tune-on scenarios: leave-one-scenario-out needs at least two scenarios; "
            "name more scenarios or use --tune-on seeds:K"
        )


def _finite(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _lowest(candidates: dict[str, float]) -> tuple[str, float] | None:
    """The setting with the lowest finite value (the first given on a tie)."""
    finite = [(o, v) for o, v in candidates.items() if _finite(v)]
    return min(finite, key=lambda item: item[1]) if finite else None


def budget(cells: Sequence[dict[str, Any]]) -> dict[str, int]:
    """How many candidate settings each rule had (the most any scenario gave it)."""
    settings: dict[tuple[str, str, str], set[str]] = defaultdict(set)
    for c in cells:
        settings[(c["scenario"], c["human"], c["method"])].add(c["overrides"])
    out: dict[str, int] = {}
    for (_, _, method), seen in settings.items():
        out[method] = max(out.get(method, 0), len(seen))
    return out


def tables(
    rows: Sequence[dict[str, Any]],
    cells: Sequence[dict[str, Any]],
    metric: str,
    split: Split,
    by_scenario: Any,
) -> dict[str, Any]:
    """``tune_on`` (the split, its seeds or scenarios, the metric, each rule's budget),
    ``tuning`` (each choice and what it was chosen on) and ``tuned`` (each chosen cell, from
    the report split's rows). ``cells`` are ``by_scenario(rows)``; ``by_scenario`` builds
    cells from any subset of rows. ``tuned`` is empty when no rule ran at two settings."""
    rules = budget(cells)
    info: dict[str, Any] = {
        "split": split.text,
        "metric": metric,
        "selection": f"lowest {METRIC_WORDS[metric]} (--tune-by {metric})",
        "budget": rules,
    }
    if all(n <= 1 for n in rules.values()):
        return {"tune_on": {**info, "description": "nothing tuned"}, "tuning": [], "tuned": []}
    if split.kind == "seeds":
        return _on_seeds(rows, metric, split.k, info, by_scenario)
    if split.kind == "scenarios":
        return _leave_one_scenario_out(cells, metric, info)
    choices, tuned = _choose(cells, cells, metric, lambda scenario: {"rows": "reported"})
    info["description"] = (
        "in-sample: each setting was chosen on the very rows reported (use --tune-on seeds:K "
        "or --tune-on scenarios for a held-out choice)"
    )
    return {"tune_on": info, "tuning": choices, "tuned": tuned}


def _key(c: dict[str, Any]) -> tuple[str, str, str]:
    return (c["scenario"], c["human"], c["method"])


def _choose(
    choose_from: Sequence[dict[str, Any]],
    report_from: Sequence[dict[str, Any]],
    metric: str,
    chosen_on: Any,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Per (scenario, human, method): the lowest setting among ``choose_from``'s cells, and
    ``report_from``'s cell at that setting."""
    candidates: dict[tuple, dict[str, float]] = defaultdict(dict)
    for c in choose_from:
        candidates[_key(c)][c["overrides"]] = c[metric]
    report = {(*_key(c), c["overrides"]): c for c in report_from}
    choices, tuned = [], []
    for key, options in candidates.items():
        pick = _lowest(options)
        if pick is None:
            continue
        overrides, value = pick
        choices.append(_choice(key, overrides, value, len(options), chosen_on(key[0])))
        cell = report.get((*key, overrides))
        if cell is not None:
            tuned.append({**cell, "chosen_on": chosen_on(key[0])})
    return choices, tuned


def _choice(
    key: tuple[str, str, str], overrides: str, value: float, candidates: int, chosen_on: Any
) -> dict[str, Any]:
    scenario, human, method = key
    return {
        "scenario": scenario,
        "human": human,
        "method": method,
        "overrides": overrides,
        "selection_value": value,
        "candidates": candidates,
        "chosen_on": chosen_on,
    }


def split_seeds(rows: Sequence[dict[str, Any]], k: int) -> dict[str, tuple[list[int], list[int]]]:
    """Per scenario, its K smallest seeds (tuning) and the others (report)."""
    seeds: dict[str, set[int]] = defaultdict(set)
    for r in rows:
        seeds[r["scenario"]].add(int(r["seed"]))
    out = {}
    for scenario, mine in seeds.items():
        ordered = sorted(mine)
        if len(ordered) <= k:
            raise QlapError(
                f"--tune-on seeds:{k}: scenario {scenario} has {len(ordered)} seed"
                f"{'' if len(ordered) == 1 else 's'} in these rows, so none would be left to "
                f"report; run more than {k} seeds"
            )
        out[scenario] = (ordered[:k], ordered[k:])
    return out


def _on_seeds(
    rows: Sequence[dict[str, Any]], metric: str, k: int, info: dict[str, Any], by_scenario: Any
) -> dict[str, Any]:
    halves = split_seeds(rows, k)
    tuning_rows = [r for r in rows if int(r["seed"]) in halves[r["scenario"]][0]]
    report_rows = [r for r in rows if int(r["seed"]) in halves[r["scenario"]][1]]
    choices, tuned = _choose(
        by_scenario(tuning_rows),
        by_scenario(report_rows),
        metric,
        lambda scenario: {"seeds": halves[scenario][0]},
    )
    info["tuning_seeds"] = {s: tune for s, (tune, _) in halves.items()}
    info["report_seeds"] = {s: report for s, (_, report) in halves.items()}
    counts = sorted({(len(t), len(r)) for t, r in halves.values()})
    shown = "; ".join(f"{t} seed{'' if t == 1 else 's'} chose, {r} reported" for t, r in counts)
    info["description"] = (
        f"held-out seeds: each scenario's {k} smallest seed{'' if k == 1 else 's'} chose the "
        f"setting, the table reports only the other seeds ({shown} per scenario)"
    )
    return {"tune_on": info, "tuning": choices, "tuned": tuned}


def _leave_one_scenario_out(
    cells: Sequence[dict[str, Any]], metric: str, info: dict[str, Any]
) -> dict[str, Any]:
    scenarios = list(dict.fromkeys(c["scenario"] for c in cells))
    by: dict[tuple[str, str], dict[str, dict[str, dict[str, Any]]]] = defaultdict(
        lambda: defaultdict(dict)
    )
    for c in cells:
        by[(c["human"], c["method"])][c["scenario"]][c["overrides"]] = c
    choices, tuned = [], []
    for (human, method), per_scenario in by.items():
        for held_out in scenarios:
            if held_out not in per_scenario:
                continue
            others = [s for s in scenarios if s != held_out and s in per_scenario]
            if not others:
                continue
            shared = set.intersection(*(set(per_scenario[s]) for s in others))
            means = {}
            for overrides in dict.fromkeys(o for s in others for o in per_scenario[s]):
                values = [per_scenario[s][overrides][metric] for s in others]
                if overrides in shared and all(_finite(v) for v in values):
                    means[overrides] = float(np.mean(values))
            pick = _lowest(means)
            if pick is None:
                continue
            chosen_on = {"scenarios": others}
            key = (held_out, human, method)
            choices.append(_choice(key, pick[0], pick[1], len(means), chosen_on))
            cell = per_scenario[held_out].get(pick[0])
            if cell is not None:
                tuned.append({**cell, "chosen_on": chosen_on})
    info["description"] = (
        "leave one scenario out: each scenario's setting was chosen by the mean over the other "
        "scenarios and is reported on this scenario's rows only"
    )
    return {"tune_on": info, "tuning": choices, "tuned": tuned}


def headline(data: dict[str, Any]) -> str:
    """One line saying where the tuned table's settings were chosen, by what, and the budget."""
    info = data["tune_on"]
    rules = ", ".join(f"{m} {n}" for m, n in info["budget"].items() if n > 1)
    return (
        f"tuned on {info['split']}: {info['description']}; selected by {info['selection']}; "
        f"candidate settings per rule: {rules}"
    )


def unequal_budget(data: dict[str, Any]) -> str | None:
    """A warning when the tuned rules had different numbers of candidate settings."""
    tuned = {m: n for m, n in data["tune_on"]["budget"].items() if n > 1}
    if len(set(tuned.values())) <= 1:
        return None
    shown = ", ".join(f"{m} {n}" for m, n in tuned.items())
    return (
        f"the tuned rules had different budgets ({shown} candidate settings); give each the "
        "same number of --tune values for a fair comparison"
    )
