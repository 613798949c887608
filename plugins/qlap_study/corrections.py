"""One session's corrections as tidy rows (``corrections.csv``, written beside each session
and gathered by ``qlap study export``): its steps, words, ΔΦ, what the words were read as,
the effective Δθ per feature and one sentence saying what changed."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from qlap_cli.api import atomic_write_text, csv_text
from qlap_study.effects import effective_delta, words_effect

CORRECTIONS = "corrections.csv"


def correction_rows(data: Mapping[str, Any], base: Mapping[str, Any] | None = None) -> list[dict]:
    """One row per correction of the session ``data`` (``base``: columns every row gets)."""
    names = list(data["features"])
    initial = [data["weights_initial"][n] for n in names]
    weights = [initial, *data["weights_per_update"]]
    fallbacks = {f["update"]: f for f in data.get("fallbacks", [])}
    interps = data.get("interpretations") or [None] * len(data["corrections"])
    rows = []
    for i, corr in enumerate(data["corrections"]):
        delta = effective_delta(weights[i], weights[i + 1])
        dphi = data["dphi_per_update"][i]
        interp = interps[i] if i < len(interps) else None
        fallback = fallbacks.get(i + 1)
        row: dict[str, Any] = {**(base or {}), "correction": i + 1,
                               "start_step": corr["steps"][0], "end_step": corr["steps"][1],
                               "words": corr["words"] or ""}  # fmt: skip
        row["words_effect"] = words_effect(corr["words"], dphi, delta, names, interp, fallback)
        row["fallback"] = fallback["reason"] if fallback else ""
        for j, n in enumerate(names):
            row[f"dphi_{n}"] = dphi[j]
            row[f"dtheta_{n}"] = float(delta[j])
            row[f"theta_{n}"] = weights[i + 1][j]
            for key in ("gate", "confidence", "mu"):
                value = (interp or {}).get(key, {})
                row[f"{key}_{n}"] = value.get(n, "") if isinstance(value, Mapping) else ""
        rows.append(row)
    return rows


def session_base(data: Mapping[str, Any]) -> dict[str, Any]:
    """The provenance columns of a session's rows."""
    about = data.get("provenance", {})
    study = data.get("study", {})
    return {
        "participant": study.get("participant", ""),
        "stage": study.get("stage", ""),
        "block": study.get("block", ""),
        "code": study.get("code", ""),
        "method": data["method"],
        "scenario": data["scenario"],
        "qlap_version": about.get("qlap_version", ""),
        "plan": study.get("plan", ""),
        "plan_sha256": study.get("plan_sha256", ""),
        "session_started": about.get("started", ""),
        "device": about.get("device", ""),
    }


def write_beside(folder: Path, data: Mapping[str, Any]) -> None:
    """``corrections.csv`` in the session folder."""
    rows = same_columns(correction_rows(data, session_base(data)))
    atomic_write_text(folder / CORRECTIONS, csv_text(rows))


def same_columns(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Every row with the union of the columns (scenarios differ in their features), in
    first-seen order; a missing cell is empty."""
    columns = list(dict.fromkeys(k for r in rows for k in r))
    return [{c: r.get(c, "") for c in columns} for r in rows]
