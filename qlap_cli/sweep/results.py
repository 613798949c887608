"""``results.csv``: one row per (scenario, method, utterance, seed), rewritten atomically so an
interrupted sweep always leaves a valid file.

A file edited or damaged by hand is read as far as it can be trusted: a line with more or fewer
fields than the header (a truncated last line, a stray comma) is left out with a warning, so its
episode runs again instead of turning into a junk row.
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from qlap_cli.errors import QlapError
from qlap_cli.sweep.plan import Job

RESULTS = "results.csv"
KEY_COLUMNS = ("scenario", "method", "utterance", "seed")
TEXT_COLUMNS = (*KEY_COLUMNS, "status", "error", "fallback_reasons", "fingerprint")


def result_columns(data: dict[str, Any], wall_s: float) -> dict[str, Any]:
    """The result columns of one finished episode, from its run result contract (a result
    written before results had a status counts as ``ok``)."""
    return {
        "status": data.get("status", "ok"),
        "error": data.get("error", ""),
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


def read_results(path: Path, *, warn: Callable[[str], None] | None = None) -> list[dict[str, Any]]:
    """Rows of a results.csv (numbers parsed back), or an empty list if there is none yet.

    Lines that do not fit the header are left out; ``warn`` hears one line about each.
    """
    if not path.exists():
        return []
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            reader = csv.reader(handle)
            header = next(reader, [])
            lines = [(reader.line_num, fields) for fields in reader if fields]
    except (OSError, csv.Error, UnicodeDecodeError) as err:
        raise QlapError(
            f"{path}: cannot read the results ({err}); move it away to start afresh"
        ) from None
    if header and not set(KEY_COLUMNS) <= set(header):
        raise QlapError(f"{path}: is not a qlap results file (no {', '.join(KEY_COLUMNS)} columns)")
    rows = []
    for line, fields in lines:
        row = dict(zip(header, fields, strict=False))
        problem = None
        if len(fields) != len(header):
            problem = f"has {len(fields)} fields where the header has {len(header)}"
        elif not all(row[k] for k in KEY_COLUMNS):
            problem = f"has an empty {'/'.join(k for k in KEY_COLUMNS if not row[k])}"
        if problem is not None:
            if warn is not None:
                warn(f"{path}: line {line} {problem}; left out, so its episode runs again")
            continue
        # Keys and labels stay text (an utterance or a fingerprint may look like a number).
        rows.append({k: (v if k in TEXT_COLUMNS else _number(v)) for k, v in row.items()})
    return rows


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
