"""Tables and files at the end of a sweep; ``qlap report`` rebuilds them from results.csv."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from qlap_cli import outputs
from qlap_cli.errors import QlapError
from qlap_cli.sweep import figures, summary
from qlap_cli.sweep.results import RESULTS, read_results, result_columns


def _cell(entry: dict[str, Any] | None) -> str:
    """``mean ± SEM`` of a cell's ok rows, then how many rows were left out of it."""
    if entry is None:
        return "—"
    value = "—" if not entry["episodes"] else f"{entry['nmse']:.4f} ± {entry['sem']:.4f}"
    left = [f"{entry[k]} {k}" for k in ("degraded", "failed") if entry.get(k)]
    return f"{value} ({', '.join(left)})" if left else value


def left_out_line(data: dict[str, Any]) -> str | None:
    """One line saying how many rows no mean includes, or ``None`` when every row is ok."""
    if not (data["degraded"] or data["failed"]):
        return None
    return (
        f"{data['degraded']} degraded and {data['failed']} failed of {data['episodes']} rows "
        f"are left out of every mean (counted in brackets); see status, fallback_reasons "
        f"and error in results.csv"
    )


def print_summary(data: dict[str, Any], console) -> None:
    from rich.table import Table

    methods = data["methods"]
    for group, title in (
        ("scenario", "NMSE by scenario (mean ± SEM across utterances)"),
        ("utterance", "NMSE by utterance (mean ± SEM over scenarios and seeds)"),
    ):
        table = Table(title=title)
        table.add_column(group)
        for m in methods:
            table.add_column(m, justify="right")
        cells = {(c[group], c["method"]): c for c in data[f"by_{group}"]}
        for name in data[f"{group}s"]:
            table.add_row(name, *(_cell(cells.get((name, m))) for m in methods))
        console.print(table)

    curves = {c["method"]: c["curve"] for c in data["convergence"]}
    steps = max((len(c) for c in curves.values()), default=0)
    table = Table(title="Convergence: mean NMSE after each intervention")
    table.add_column("method")
    for k in range(1, steps + 1):
        table.add_column(f"after {k}", justify="right")
    for m in methods:
        table.add_row(m, *(f"{p['nmse']:.4f}" for p in curves.get(m, [])))
    console.print(table)
    line = left_out_line(data)
    if line:
        console.print(line, style="yellow")


def write_all(
    rows: list[dict[str, Any]], out_dir: Path, console, *, files: bool = True
) -> dict[str, Any]:
    """Summary JSON, the three figures (unless not ``files``) and the terminal tables."""
    data = summary.summarise(rows)
    if files:
        outputs.write_json(out_dir / "summary.json", data)
        if data["ok"]:
            figures.draw(data, out_dir)
    print_summary(data, console)
    return data


#: Folders of single episodes that ``qlap report`` also reads: ``qlap run --out`` writes
#: ``result.json``, ``qlap play --out`` writes ``session.json``; both hold the run contract.
RUN_FILES = ("result.json", "session.json")


def rows_from(out_dir: Path, warn=None) -> list[dict[str, Any]]:
    """A sweep's rows from ``results.csv`` (``warn`` hears each line left out), else one row
    per run or session folder in or under ``out_dir`` (their ``utterance`` is the folder, when
    the words were a person's)."""
    path = out_dir / RESULTS
    if path.is_file():
        rows = read_results(path, warn=warn)
        if not rows:
            raise QlapError(f"{path}: has no result rows yet")
        return rows
    runs = sorted(p for name in RUN_FILES for p in out_dir.rglob(name))
    if not runs:
        raise QlapError(
            f"{out_dir}: has no {RESULTS}, {' or '.join(RUN_FILES)}; pass the --out directory "
            "of a sweep, a run or a session"
        )
    return [_run_row(p, out_dir) for p in runs]


def _run_row(path: Path, root: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        label = data["utterance"] or f"session {path.parent.relative_to(root).as_posix()}"
        return {
            "scenario": data["scenario"],
            "method": data["method"],
            "utterance": label,
            "seed": data["seed"],
            **result_columns(data, data["wall_s"]),
        }
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError) as err:
        raise QlapError(f"{path}: is not a qlap result ({type(err).__name__}: {err})") from None
