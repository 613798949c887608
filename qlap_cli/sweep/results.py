"""``results.csv``: one row per (scenario, method, human, overrides, utterance, seed), each
finished job's rows appended at once and the whole file rewritten atomically when its columns
change and at the end, so an interrupted sweep leaves every finished episode on disk.

A file edited or damaged by hand is read as far as it can be trusted: a line with more or fewer
fields than the header (a truncated last line, a stray comma) is left out with a warning, so its
episode runs again instead of turning into a junk row.
"""

from __future__ import annotations

import contextlib
import csv
import io
import os
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from qlap_cli.errors import QlapError
from qlap_cli.sweep.plan import Job

RESULTS = "results.csv"
KEY_COLUMNS = ("scenario", "method", "human", "overrides", "utterance", "seed")
# Files written before sweeps had axes have no overrides column: those rows have none; files
# written before human models have no human column: their person was the paper's expert.
DEFAULTS = {"human": "expert"}
REQUIRED_COLUMNS = ("scenario", "method", "utterance", "seed")
TEXT_COLUMNS = (
    *KEY_COLUMNS,
    "status",
    "error",
    "fallback_reasons",
    "flipped_features",
    "update_flipped",
    "replay_error",
    "fingerprint",
)


def result_columns(data: dict[str, Any], wall_s: float) -> dict[str, Any]:
    """The result columns of one finished episode, from its run result contract (a result
    written before results had a status counts as ``ok``; one written before a measure
    existed simply lacks its columns)."""
    flipped = data.get("sign_flips")
    return {
        "status": data.get("status", "ok"),
        "error": data.get("error", ""),
        "nmse": data["nmse"],
        "nmse_mean": data["nmse_mean"],
        **{f"nmse_after_{i + 1}": x for i, x in enumerate(data["nmse_per_update"])},
        "regret": data.get("regret", ""),
        **replay_columns(data.get("replay")),
        **({} if flipped is None else {"sign_flips": len(flipped)}),
        **({} if flipped is None else {"flipped_features": " ".join(flipped)}),
        **update_flip_columns(data.get("update_sign_flips")),
        "fallbacks": len(data["fallbacks"]),
        "model_calls": model_calls(data.get("interpretations") or []),
        "fallback_reasons": " | ".join(f["reason"] for f in data["fallbacks"]),
        "wall_s": wall_s,
        **{f"w_{k}": v for k, v in data["final_weights"].items()},
        **{f"err_{k}": v for k, v in data.get("weight_errors", {}).items()},
    }


def update_flip_columns(flips: list[dict[str, Any]] | None) -> dict[str, Any]:
    """How many weights the episode's updates turned to the opposite sign, and which
    (``update:feature``), so a row that is ``ok`` still shows an extreme reply's mark."""
    if flips is None:
        return {}
    return {
        "update_sign_flips": len(flips),
        "update_flipped": " ".join(f"{f['update']}:{f['feature']}" for f in flips),
    }


def model_calls(interpretations: list[dict[str, Any]]) -> int:
    """Requests an episode sent to a language model (retries included, cached replies not):
    each stage's trace counts its ``attempts`` (backends that call no model record none; a
    rule that reads no words has no reading at all)."""
    return sum(
        stage.get("attempts", 0)
        for reading in interpretations
        if isinstance(reading, dict)
        for stage in (reading.get("trace") or {}).values()
        if isinstance(stage, dict) and isinstance(stage.get("attempts"), int)
    )


def replay_columns(replay: dict[str, Any] | None) -> dict[str, float]:
    """The replay's numbers as columns (same seed, and held-out seeds if any)."""
    if replay is None:
        return {}
    if "error" in replay:
        return {"replay_error": replay["error"]}
    out = {
        "replay_return": replay["return"],
        "replay_oracle_return": replay["oracle_return"],
        "replay_regret": replay["regret"],
    }
    if "regret_direction" in replay:  # results written before the direction replay lack it
        out["replay_regret_direction"] = replay["regret_direction"]
        out["replay_return_direction"] = replay["return_direction"]
    held = replay.get("held_out")
    if held:
        out["replay_regret_held_out"] = held["regret"]
        out["replay_return_held_out"] = held["return"]
        if "regret_direction" in held:
            out["replay_regret_direction_held_out"] = held["regret_direction"]
    return out


def row_key(row: dict[str, Any]) -> tuple[str, ...]:
    return tuple(str(row.get(k) or DEFAULTS.get(k, "")) for k in KEY_COLUMNS)


def job_keys(job: Job) -> list[tuple[str, ...]]:
    return [
        (job.scenario, job.method, job.human, job.overrides, u, str(job.seed))
        for u in job.reported_under
    ]


def read_results(path: Path, *, warn: Callable[[str], None] | None = None) -> list[dict[str, Any]]:
    """Rows of a results.csv (numbers parsed back), or an empty list if there is none yet.

    Lines that do not fit the header are left out; ``warn`` hears one line about each.
    """
    if not path.exists():
        return []
    # A field may be as long as anything qlap writes (an error, a list of fallback reasons);
    # csv's default cap of 131,072 characters would make qlap's own folder unreadable.
    csv.field_size_limit(min(sys.maxsize, 2**31 - 1))
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            reader = csv.reader(handle)
            header = next(reader, [])
            lines = [(reader.line_num, fields) for fields in reader if fields]
    except (OSError, csv.Error, UnicodeDecodeError) as err:
        raise QlapError(
            f"{path}: cannot read the results ({err}); move it away to start afresh"
        ) from None
    if header and not set(REQUIRED_COLUMNS) <= set(header):
        raise QlapError(
            f"{path}: is not a qlap results file (no {', '.join(REQUIRED_COLUMNS)} columns)"
        )
    latest: dict[tuple[str, ...], dict[str, Any]] = {}
    for line, fields in lines:
        row = dict(zip(header, fields, strict=False))
        problem = None
        if len(fields) != len(header):
            problem = f"has {len(fields)} fields where the header has {len(header)}"
        elif not all(row[k] for k in REQUIRED_COLUMNS):
            problem = f"has an empty {'/'.join(k for k in REQUIRED_COLUMNS if not row[k])}"
        if problem is not None:
            if warn is not None:
                warn(f"{path}: line {line} {problem}; left out, so its episode runs again")
            continue
        # Keys and labels stay text (an utterance or a fingerprint may look like a number).
        # Text was written inert for spreadsheets (outputs.inert_cell): read it back as it was.
        parsed = {k: _cell(k, v) for k, v in row.items()}
        # A sweep appends a rerun's rows after the ones they replace (ResultsWriter).
        latest[row_key(parsed)] = parsed
    return list(latest.values())


def _cell(column: str, text: str) -> Any:
    from qlap_cli.outputs import read_cell

    if column in TEXT_COLUMNS:
        return read_cell(text)
    value = _number(text)
    return read_cell(value) if isinstance(value, str) else value


def _number(text: str | None) -> Any:
    """A CSV cell back as int or float where it is one; blanks and text stay as they are."""
    if not text:
        return text
    try:
        value = float(text)
    except ValueError:
        return text
    return int(value) if value.is_integer() and "." not in text and "e" not in text else value


def write_results(path: Path, rows: Iterable[dict[str, Any]]) -> list[str]:
    """Write ``rows`` to ``path`` atomically; the file's columns come back."""
    from qlap_cli.outputs import atomic_write_text, csv_text

    rows = list(rows)
    columns: dict[str, None] = dict.fromkeys(
        [
            *KEY_COLUMNS,
            "status",
            "error",
            "nmse",
            "nmse_mean",
            "replay_regret_direction",
            "replay_regret",
        ]
    )
    for row in rows:
        columns.update(dict.fromkeys(row))
    table = [{c: row.get(c, "") for c in columns} for row in rows]
    atomic_write_text(path, csv_text(table))
    return list(columns)


class ResultsWriter:
    """results.csv as a sweep goes: every finished job's rows on disk as soon as it ends.

    The first write, and a row with a column the file lacks, rewrite the whole file
    atomically; other rows are appended, one write each, since rewriting the file after each
    of thousands of episodes would cost more than the episodes. :meth:`close` rewrites it once
    more in plan order, each row once (a rerun's rows replace the ones it reran). ``ordered``
    gives every row to write, in plan order.
    """

    def __init__(self, path: Path, ordered: Callable[[], Iterable[dict[str, Any]]]) -> None:
        self.path = path
        self._ordered = ordered
        self._columns: list[str] | None = None
        self._appended = False

    def add(self, rows: list[dict[str, Any]]) -> None:
        """Put a finished job's ``rows`` (already among ``ordered()``) on disk."""
        if self._columns is None or not set().union(*rows) <= set(self._columns):
            self._rewrite()
            return
        from qlap_cli import keys
        from qlap_cli.outputs import inert_cell

        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerows([inert_cell(row.get(c, "")) for c in self._columns] for row in rows)
        from qlap_cli.outputs import write_error

        size = self.path.stat().st_size
        try:
            with self.path.open(
                "a", encoding="utf-8", errors="backslashreplace", newline=""
            ) as out:
                out.write(keys.scrub(buffer.getvalue()))
                out.flush()
        except OSError as err:
            # A full disk may take part of a row: cut the file back to its last whole row.
            with contextlib.suppress(OSError):
                os.truncate(self.path, size)
            raise write_error(self.path, err) from None
        self._appended = True

    def close(self) -> None:
        if self._appended:
            self._rewrite()

    def _rewrite(self) -> None:
        self._columns = write_results(self.path, self._ordered())
        self._appended = False
