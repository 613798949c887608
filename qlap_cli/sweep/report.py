"""Tables and files at the end of a sweep; ``qlap report`` rebuilds them from results.csv."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from qlap_cli import outputs
from qlap_cli.errors import QlapError
from qlap_cli.sweep import figures, summary
from qlap_cli.sweep.results import RESULTS, read_results, result_columns


def _cell(entry: dict[str, Any] | None, metric: str = "nmse") -> str:
    """A cell's mean of its ok rows, its 95 % bootstrap interval, n (and how many outcomes
    were distinct when copies made fewer), then how many rows were left out of it."""
    if entry is None:
        return "—"
    value = entry.get(metric)
    digits = 4 if metric == "nmse" else 1
    head = "" if metric == "nmse" else f"{metric}_"
    shown = "—"
    if entry["episodes"] and value is not None and math.isfinite(value):
        ci = entry.get(f"{head}ci")
        shown = f"{value:.{digits}f}" + (
            f" [{ci[0]:.{digits}f}, {ci[1]:.{digits}f}]" if ci else " [no spread]"
        )
        n, distinct = entry.get(f"{head}n"), entry.get(f"{head}n_effective")
        if n is not None:
            shown += f"\nn {n}" + (f" ({distinct} distinct)" if distinct != n else "")
    left = [f"{entry[k]} {k}" for k in ("degraded", "failed") if entry.get(k)]
    return f"{shown} ({', '.join(left)})" if left else shown


def _lines(text: str):
    """A table cell of several lines (the safe console prints a newline in a string as
    ``\\n``); each line is printed literally."""
    from rich.text import Text

    from qlap_cli.terminal import inert

    return Text("\n".join(inert(line) for line in text.split("\n")))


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

    labels = data["labels"]
    spread = "mean [95 % two-way bootstrap CI, utterances × seeds], n rows (distinct)"
    for group, metric, title in (
        ("scenario", "nmse", f"NMSE by scenario ({spread})"),
        (
            "scenario",
            "replay_regret_direction",
            "Replay regret by scenario: θ*-return lost by the final weights' direction, "
            f"replayed at ‖θ*‖ without corrections ({spread})",
        ),
        (
            "scenario",
            "replay_regret",
            f"Raw replay regret by scenario: the final weights as learned ({spread})",
        ),
        ("utterance", "nmse", f"NMSE by utterance, over scenarios and seeds ({spread})"),
    ):
        if not any(_has(c, metric) for c in data[f"by_{group}"]):
            continue
        table = Table(title=title)
        table.add_column(group)
        for name in labels:
            table.add_column(name, justify="right", overflow="fold")
        cells = {(c[group], c.get("human", "expert"), c["label"]): c for c in data[f"by_{group}"]}
        for name, human in summary.table_rows(data, group):
            table.add_row(
                summary.with_human(name, human, data),
                *(_lines(_cell(cells.get((name, human, m)), metric)) for m in labels),
            )
        console.print(table)
    if len(data.get("humans", [])) > 1:
        _print_robustness(data, console)

    curves = {(c.get("human", "expert"), c["label"]): c["curve"] for c in data["convergence"]}
    steps = max((len(c) for c in curves.values()), default=0)
    table = Table(title="Convergence: mean NMSE after each intervention")
    table.add_column("method")
    for k in range(1, steps + 1):
        table.add_column(f"after {k}", justify="right")
    for human in data.get("humans", ["expert"]):
        for m in labels:
            if (human, m) in curves:
                table.add_row(
                    summary.with_human(m, human, data),
                    *(f"{p['nmse']:.4f}" for p in curves[(human, m)]),
                )
    console.print(table)
    if data["tuned"]:
        _print_tuned(data, console)
    print_pairwise(data, console)
    for warning in data.get("warnings", []):
        console.print(f"warning: {warning}", style="yellow", markup=False)
    line = left_out_line(data)
    if line:
        console.print(line, style="yellow")


def _has(entry: dict[str, Any], metric: str) -> bool:
    value = entry.get(metric)
    return isinstance(value, int | float) and math.isfinite(value)


#: How the pairwise table names each measure.
MEASURES = {
    "nmse": "NMSE",
    "replay_regret_direction": "replay regret (direction at ‖θ*‖)",
    "replay_regret": "raw replay regret",
}


def print_pairwise(data: dict[str, Any], console) -> None:
    """Each rule against the reference, per scenario and over all of them, per measure."""
    from rich.table import Table

    pairs = data.get("pairwise") or {}
    entries = pairs.get("entries", [])
    several = len(data.get("humans", ["expert"])) > 1
    for metric, name in MEASURES.items():
        mine = [e for e in entries if e["metric"] == metric]
        if not mine:
            continue
        digits = 4 if metric == "nmse" else 1
        table = Table(
            title=f"{name}: each rule − {' / '.join(pairs['reference'])} on matched units "
            "(lower is better; 95 % bootstrap CI; p: sign test, Holm-adjusted)"
        )
        for column in ("scope", *(("human",) if several else ()), "rule", "reference"):
            table.add_column(column, overflow="fold")
        for column in ("diff", "95 % CI", "n (distinct)", "P(better)", "p adj.", "verdict"):
            table.add_column(column, justify="right")
        for e in mine:
            ci = e["ci"]
            table.add_row(
                e["scope"],
                *((e["human"],) if several else ()),
                e["rule"],
                e["reference"],
                f"{e['diff']:+.{digits}f}",
                "—" if ci is None else f"[{ci[0]:+.{digits}f}, {ci[1]:+.{digits}f}]",
                f"{e['n']}" + (f" ({e['n_effective']})" if e["n_effective"] != e["n"] else ""),
                f"{e['p_improve']:.2f}",
                f"{e['p_adjusted']:.3g}",
                e["verdict"],
            )
        console.print(table)


def _print_robustness(data: dict[str, Any], console) -> None:
    """Each rule with each simulated person, over every scenario of the sweep."""
    from rich.table import Table

    labels = data["labels"]
    cells = {(c["human"], c["label"]): c for c in data["by_human"]}
    spread = (
        "mean over scenarios ± SEM across scenarios"
        if len(data["scenarios"]) > 1
        else f"{data['scenarios'][0]}, as by scenario"
    )
    for metric, what in (
        ("nmse", "NMSE"),
        ("replay_regret_direction", "Replay regret (direction at ‖θ*‖)"),
        ("replay_regret", "Raw replay regret"),
    ):
        if not any(_has(c, metric) for c in data["by_human"]):
            continue
        table = Table(title=f"{what} by simulated person ({spread}; 95 % bootstrap CI)")
        table.add_column("human")
        for name in labels:
            table.add_column(name, justify="right", overflow="fold")
        for human in data["humans"]:
            table.add_row(human, *(_lines(_cell(cells.get((human, m)), metric)) for m in labels))
        console.print(table)


def _print_tuned(data: dict[str, Any], console) -> None:
    from rich.table import Table

    from qlap_cli.sweep import tuning

    split = data["tune_on"]["split"]
    title = (
        f"Each rule at its setting chosen on {split} by {data['tune_by']} "
        "(NMSE · replay regret · setting)"
    )
    # As wide as its title, so the title stays on one line above narrow cells.
    table = Table(title=title, min_width=min(len(title), 120))
    table.add_column("scenario")
    for m in data["methods"]:
        table.add_column(m, justify="right")
    cells = {(c["scenario"], c.get("human", "expert"), c["method"]): c for c in data["tuned"]}
    for name, human in summary.table_rows(data, "scenario"):
        row = []
        for m in data["methods"]:
            c = cells.get((name, human, m))
            row.append(
                "—"
                if c is None
                else _lines(
                    f"{_cell(c)}\n{_cell(c, 'replay_regret')}\n{c['overrides'] or 'defaults'}"
                )
            )
        table.add_row(summary.with_human(name, human, data), *row)
    console.print(table)
    console.print(tuning.headline(data), highlight=False)
    warning = tuning.unequal_budget(data)
    if warning:
        console.print(warning, style="yellow")


def write_all(
    rows: list[dict[str, Any]],
    out_dir: Path,
    console,
    *,
    files: bool = True,
    tune_by: str = "nmse",
    against: str | None = None,
    tune_on: str = "reported",
) -> dict[str, Any]:
    """Summary JSON, the figures (unless not ``files``) and the terminal tables; the pairwise
    table compares every rule with ``against`` (default: the first rule)."""
    data = summary.summarise(rows, tune_by, against=against, tune_on=tune_on)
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
