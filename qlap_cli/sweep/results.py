"""``results.csv``: one row per (scenario, method, overrides, utterance, seed), rewritten
atomically so an interrupted sweep always leaves a valid file."""

from __future__ import annotations

import csv
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from qlap_cli.errors import QlapError
from qlap_cli.sweep.plan import Job

RESULTS = "results.csv"
KEY_COLUMNS = ("scenario", "method", "overrides", "utterance", "seed")
# Files written before sweeps had axes have no overrides column: those rows have none.
REQUIRED_COLUMNS = ("scenario", "method", "utterance", "seed")
TEXT_COLUMNS = (
    *KEY_COLUMNS,
    "status",
    "error",
    "fallback_reasons",
    "flipped_features",
    "fingerprint",
)


def result_columns(data: dict[str, Any], wall_s: float) -> dict[str, Any]:
    """The result columns of one finished episode, from its run result contract (results
    written before a measure existed simply lack its columns)."""
    flipped = data.get("sign_flips")
    return {
        "status": "ok",
        "error": "",
        "nmse": data["nmse"],
        "nmse_mean": data["nmse_mean"],
        **{f"nmse_after_{i + 1}": x for i, x in enumerate(data["nmse_per_update"])},
        "regret": data.get("regret", ""),
        **replay_columns(data.get("replay")),
        **({} if flipped is None else {"sign_flips": len(flipped)}),
        **({} if flipped is None else {"flipped_features": " ".join(flipped)}),
        "fallbacks": len(data["fallbacks"]),
        "fallback_reasons": " | ".join(f["reason"] for f in data["fallbacks"]),
        "wall_s": wall_s,
        **{f"w_{k}": v for k, v in data["final_weights"].items()},
        **{f"err_{k}": v for k, v in data.get("weight_errors", {}).items()},
    }


def replay_columns(replay: dict[str, Any] | None) -> dict[str, float]:
    """The replay's numbers as columns (same seed, and held-out seeds if any)."""
    if replay is None:
        return {}
    out = {
        "replay_return": replay["return"],
        "replay_oracle_return": replay["oracle_return"],
        "replay_regret": replay["regret"],
    }
    held = replay.get("held_out")
    if held:
        out["replay_regret_held_out"] = held["regret"]
        out["replay_return_held_out"] = held["return"]
    return out


def row_key(row: dict[str, Any]) -> tuple[str, ...]:
    return tuple(str(row.get(k) or "") for k in KEY_COLUMNS)


def job_keys(job: Job) -> list[tuple[str, ...]]:
    return [(job.scenario, job.method, job.overrides, u, str(job.seed)) for u in job.reported_under]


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
    if rows and not set(REQUIRED_COLUMNS) <= set(rows[0]):
        raise QlapError(
            f"{path}: is not a qlap results file (no {', '.join(REQUIRED_COLUMNS)} columns)"
        )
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
    columns: dict[str, None] = dict.fromkeys(
        [*KEY_COLUMNS, "status", "error", "nmse", "nmse_mean", "replay_regret"]
    )
    for row in rows:
        columns.update(dict.fromkeys(row))
    table = [{c: row.get(c, "") for c in columns} for row in rows]
    atomic_write_text(path, csv_text(table))
