"""``results.csv``: one row per (scenario, method, utterance, seed), rewritten atomically so an
interrupted sweep always leaves a valid file."""

from __future__ import annotations

import csv
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from qlap_cli.errors import QlapError
from qlap_cli.sweep.plan import Job

RESULTS = "results.csv"
KEY_COLUMNS = ("scenario", "method", "utterance", "seed")
TEXT_COLUMNS = (*KEY_COLUMNS, "status", "error", "fallback_reasons", "fingerprint")


def result_columns(data: dict[str, Any], wall_s: float) -> dict[str, Any]:
    """The result columns of one finished episode, from its run result contract."""
    return {
        "status": "ok",
        "error": "",
        "nmse": data["nmse"],
        "nmse_mean": data["nmse_mean"],
        **{f"nmse_after_{i + 1}": x for i, x in enumerate(data["nmse_per_update"])},
        "regret": data.get("regret", ""),
        "fallbacks": len(data["fallbacks"]),
        "fallback_reasons": " | ".join(f["reason"] for f in data["fallbacks"]),
        "wall_s": wall_s,
        **{f"w_{k}": v for k, v in data["final_weights"].items()},
    }


def row_key(row: dict[str, Any]) -> tuple[str, ...]:
    return tuple(str(row[k]) for k in KEY_COLUMNS)


def job_keys(job: Job) -> list[tuple[str, ...]]:
    return [(job.scenario, job.method, u, str(job.seed)) for u in job.reported_under]


def read_results(path: Path) -> list[dict[str, Any]]:
    """Rows of a results.csv (numbers parsed back), or an empty list if there is none yet."""
    if not path.exists():
        return []
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            rows = list(csv.DictReader(handle))
    except (OSError, csv.Error, UnicodeDecodeError) as err:
        raise QlapError(
            f"{path}: cannot read the results ({err}); move it away to start afresh"
        ) from None
    if rows and not set(KEY_COLUMNS) <= set(rows[0]):
        raise QlapError(f"{path}: is not a qlap results file (no {', '.join(KEY_COLUMNS)} columns)")
    # Keys and labels stay text (an utterance or a fingerprint may look like a number).
    return [{k: (v if k in TEXT_COLUMNS else _number(v)) for k, v in row.items()} for row in rows]


def _number(text: str | None) -> Any:
    """A CSV cell back as int or float where it is one; blanks and text stay as they are."""
    if not text:
        return text
    try:
        value = float(text)
    except ValueError:
        return text
    return int(value) if value.is_integer() and "." not in text and "e" not in text else value


def write_results(path: Path, rows: Iterable[dict[str, Any]]) -> None:
    from qlap_cli.outputs import atomic_write_text, csv_text

    rows = list(rows)
    columns: dict[str, None] = dict.fromkeys([*KEY_COLUMNS, "status", "error", "nmse", "nmse_mean"])
    for row in rows:
        columns.update(dict.fromkeys(row))
    table = [{c: row.get(c, "") for c in columns} for row in rows]
    atomic_write_text(path, csv_text(table))
