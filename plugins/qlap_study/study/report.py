"""``qlap study report``: per-method results over participants.

Per method: the NMSE of the weights each participant taught it, the replay regret where the
sessions carry one (a ``replay`` block with ``regret``; absent otherwise), the ranking score
(n for the most preferred, 1 for the least, as the paper's Fig. 5b) and the questionnaire's
construct scores, each mean ± SEM over participants; a Friedman test (scipy) on the rankings
and on NMSE when there are three or more methods and every participant did all of them.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from qlap_cli import outputs
from qlap_cli.errors import QlapError
from qlap_cli.sweep.summary import mean_sem
from qlap_study.session import SESSION, read_session
from qlap_study.study.protocol import PARTICIPANT, QUESTIONNAIRE, block_name
from qlap_study.study.questionnaire import construct_scores, rank_score

SUMMARY = "study_summary.json"
SUMMARY_CSV = "study_summary.csv"
FIGURE = "study.png"
#: Below this many participants a test's p-value is no evidence (Friedman's χ² approximation
#: is poor, and power is tiny); the report says so beside it.
FEW_PARTICIPANTS = 8


def caveat(n: int) -> str | None:
    """What to say beside a result over ``n`` participants, ``None`` when nothing."""
    if n >= FEW_PARTICIPANTS:
        return None
    return (
        f"N = {n}: fewer than {FEW_PARTICIPANTS} participants, so this is a pilot; "
        "read the p-value as descriptive, not as evidence"
    )


def collect(folder: Path) -> list[dict[str, Any]]:
    """One record per finished block of every participant under ``folder``."""
    found = sorted(folder.glob(f"*/{PARTICIPANT}"))
    if not found:
        raise QlapError(
            f"{folder}: holds no participants (no */{PARTICIPANT}); pass the --out folder "
            "of qlap study"
        )
    records = []
    for path in found:
        person = json.loads(path.read_text(encoding="utf-8"))
        answers_path = path.parent / QUESTIONNAIRE
        answers = (
            json.loads(answers_path.read_text(encoding="utf-8")) if answers_path.is_file() else {}
        )
        for block in person["blocks"]:
            session_dir = path.parent / block_name(block["block"])
            if not (session_dir / SESSION).is_file():
                continue
            data = read_session(session_dir)
            replay = data.get("replay")
            records.append(
                {
                    "participant": person["participant"],
                    "block": block["block"],
                    "code": block["code"],
                    "method": data["method"],
                    "scenario": data["scenario"],
                    "corrections": len(data["corrections"]),
                    "nmse": data["nmse"],
                    "replay_regret": replay.get("regret") if isinstance(replay, dict) else None,
                    "rank": rank_score(answers, block["code"]),
                    "constructs": construct_scores(answers, block["code"]),
                    "scale": answers.get("scale"),
                }
            )
    return records


def _stat(values: Sequence[float | None]) -> dict[str, Any] | None:
    known = [float(v) for v in values if v is not None]
    if not known:
        return None
    mean, sem = mean_sem(known)
    return {"mean": mean, "sem": sem, "n": len(known)}


def summarise(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    methods = list(dict.fromkeys(r["method"] for r in records))
    participants = list(dict.fromkeys(r["participant"] for r in records))
    constructs = list(dict.fromkeys(c for r in records for c in r["constructs"]))
    per_method = []
    for m in methods:
        mine = [r for r in records if r["method"] == m]
        per_method.append(
            {
                "method": m,
                "participants": len(mine),
                "nmse": _stat([r["nmse"] for r in mine]),
                "replay_regret": _stat([r["replay_regret"] for r in mine]),
                "rank": _stat([r["rank"] for r in mine]),
                "constructs": {
                    c: _stat([r["constructs"].get(c) for r in mine]) for c in constructs
                },
            }
        )
    scales = [r["scale"] for r in records if r.get("scale")]
    return {
        "participants": participants,
        "methods": methods,
        "scale": max(scales) if scales else None,
        "constructs": constructs,
        "per_method": per_method,
        "tests": {key: _friedman(records, methods, participants, key) for key in ("rank", "nmse")},
        "records": list(records),
    }


def _friedman(
    records: Sequence[Mapping[str, Any]], methods: list[str], participants: list[str], key: str
) -> dict[str, Any] | None:
    """Friedman's test over participants who have ``key`` for every method."""
    if len(methods) < 3:
        return None
    table = {(r["participant"], r["method"]): r[key] for r in records}
    complete = [p for p in participants if all(table.get((p, m)) is not None for m in methods)]
    if len(complete) < 2:
        return None
    from scipy.stats import friedmanchisquare

    columns = [[float(table[(p, m)]) for p in complete] for m in methods]
    stat, p_value = friedmanchisquare(*columns)
    if not np.isfinite(stat):
        return None
    return {
        "statistic": float(stat),
        "p": float(p_value),
        "participants": len(complete),
        "caveat": caveat(len(complete)),
    }


def _cell(stat: Mapping[str, Any] | None, digits: int = 4) -> str:
    return "—" if stat is None else f"{stat['mean']:.{digits}f} ± {stat['sem']:.{digits}f}"


def print_summary(summary: Mapping[str, Any], console: Any) -> None:
    from rich.table import Table

    n = len(summary["participants"])
    table = Table(title=f"Study: {n} participant{'' if n == 1 else 's'} (mean ± SEM)")
    for column in ("method", "blocks", "NMSE", "replay regret", "ranking"):
        table.add_column(column, justify="left" if column == "method" else "right")
    for c in summary["constructs"]:
        table.add_column(c, justify="right")
    for row in summary["per_method"]:
        table.add_row(
            row["method"],
            str(row["participants"]),
            _cell(row["nmse"]),
            _cell(row["replay_regret"], 2),
            _cell(row["rank"], 2),
            *(_cell(row["constructs"][c], 2) for c in summary["constructs"]),
        )
    console.print(table)
    if all(r["replay_regret"] is None for r in summary["per_method"]):
        console.print("replay regret: not recorded in these sessions", markup=False)
    for key, test in summary["tests"].items():
        if test is not None:
            console.print(
                f"Friedman test on {key}: χ² = {test['statistic']:.3f}, p = {test['p']:.4f} "
                f"(N = {test['participants']} participants)",
                markup=False,
            )
            if test.get("caveat"):
                console.print(f"  caveat: {test['caveat']}", markup=False)
    blocks = Table(title="Blocks by participant")
    for column in ("participant", "block", "method", "scenario", "corrections", "NMSE", "rank"):
        blocks.add_column(column)
    for r in summary["records"]:
        blocks.add_row(
            r["participant"],
            str(r["block"]),
            r["method"],
            r["scenario"],
            str(r["corrections"]),
            f"{r['nmse']:.4f}",
            "—" if r["rank"] is None else str(r["rank"]),
        )
    console.print(blocks)


def summary_rows(summary: Mapping[str, Any]) -> list[dict[str, Any]]:
    """``study_summary.csv``: one row per method, mean, SEM and n of every measure."""
    from qlap_cli import __version__

    rows = []
    n = len(summary["participants"])
    for row in summary["per_method"]:
        out: dict[str, Any] = {"method": row["method"], "blocks": row["participants"],
                               "participants_in_study": n}  # fmt: skip
        measures = {"nmse": row["nmse"], "replay_regret": row["replay_regret"], "rank": row["rank"]}
        for c in summary["constructs"]:
            measures[f"construct_{c}"] = row["constructs"][c]
        for name, stat in measures.items():
            for part in ("mean", "sem", "n"):
                out[f"{name}_{part}"] = "" if stat is None else stat[part]
        out["caveat"] = caveat(n) or ""
        out["qlap_version"] = __version__
        rows.append(out)
    return rows


def write(summary: Mapping[str, Any], folder: Path) -> None:
    outputs.write_json(folder / SUMMARY, summary)
    outputs.atomic_write_text(folder / SUMMARY_CSV, outputs.csv_text(summary_rows(summary)))
    _figure(summary, folder / FIGURE)


def _figure(summary: Mapping[str, Any], path: Path) -> None:
    """The paper's Fig. 5 layout: constructs, ranking, NMSE per method (mean ± SEM)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = summary["per_method"]
    methods = [r["method"] for r in rows]
    constructs = summary["constructs"]
    # Constructs across the top, ranking and NMSE side by side below: every title has room.
    fig = plt.figure(figsize=(11, 7.8), layout="constrained")
    grid = fig.add_gridspec(2, 2, height_ratios=[1, 1])
    axes = [fig.add_subplot(grid[0, :]), fig.add_subplot(grid[1, 0]), fig.add_subplot(grid[1, 1])]
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]

    def bars(ax: Any, x: np.ndarray, stats: list, width: float, offset: float, **kw: Any) -> None:
        means = [np.nan if s is None else s["mean"] for s in stats]
        sems = [0.0 if s is None else s["sem"] for s in stats]
        ax.bar(x + offset, means, width, yerr=sems, capsize=3, **kw)

    ax = axes[0]
    x = np.arange(len(constructs))
    width = 0.8 / max(len(methods), 1)
    for i, row in enumerate(rows):
        offset = (i - (len(methods) - 1) / 2) * width
        stats = [row["constructs"][c] for c in constructs]
        bars(ax, x, stats, width, offset, color=colours[i % len(colours)], label=row["method"])
    ax.set_xticks(x, [c.replace("_", " ") for c in constructs])
    ax.set_ylim(0, summary["scale"] or 7)
    ax.set_title("(a) self-reported constructs (higher is better)")
    if constructs:
        ax.legend(fontsize=9, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    for ax, key, title in (
        (axes[1], "rank", f"(b) ranking ({len(methods)} = most preferred)"),
        (axes[2], "nmse", "(c) NMSE (lower is better)"),
    ):
        x = np.arange(len(methods))
        for i, row in enumerate(rows):
            bars(ax, x[i : i + 1], [row[key]], 0.7, 0.0, color=colours[i % len(colours)])
        ax.set_xticks(x, methods, rotation=20, ha="right")
        ax.set_title(title)
    axes[1].set_ylim(0, len(methods))
    axes[1].yaxis.get_major_locator().set_params(integer=True)
    for ax in axes:
        ax.grid(axis="y", alpha=0.3)
    n = len(summary["participants"])
    heading = f"N = {n} participant{'' if n == 1 else 's'} · error bars: SEM"
    warning = caveat(n)
    fig.suptitle(heading + (f"\n{warning}" if warning else ""), fontsize=10,
                 color="black" if warning is None else "#a33")  # fmt: skip
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    tmp.replace(path)
