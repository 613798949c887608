"""The paper's figures from a sweep summary (matplotlib, written as PNG files)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from qlap_cli.terminal import inert

FIGURES = ("nmse_by_scenario.png", "convergence.png", "utterances.png")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _label(text: Any) -> str:
    """Untrusted text as a literal label: control characters escaped, no mathtext ($…$)."""
    return inert(text, 60).replace("$", r"\$")


def _grouped_bars(ax, groups: list[str], methods: list[str], cells: dict, label: str) -> None:
    width = 0.8 / max(len(methods), 1)
    x = np.arange(len(groups))
    for i, method in enumerate(methods):
        means = [cells.get((g, method), (np.nan, np.nan))[0] for g in groups]
        sems = [cells.get((g, method), (np.nan, np.nan))[1] for g in groups]
        ax.bar(
            x + (i - (len(methods) - 1) / 2) * width,
            means,
            width,
            yerr=sems,
            capsize=3,
            label=_label(method),
        )
    ax.set_xticks(
        x,
        [_label(g) for g in groups],
        rotation=15 if max(map(len, groups), default=0) > 12 else 0,
        ha="right" if max(map(len, groups), default=0) > 12 else "center",
    )
    ax.set_ylabel("NMSE (sum form; lower is better)")
    ax.set_title(label)
    # Outside the axes, so the legend never hides a bar.
    ax.legend(title="method", fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(axis="y", alpha=0.3)


def draw(summary: dict[str, Any], out_dir: Path) -> list[Path]:
    """Write the three figures into ``out_dir``; returns their paths. Like the tables, they
    show ok rows only, and say so in a footnote when any row was left out."""
    plt = _pyplot()
    methods = summary["methods"]
    paths = []
    left = summary["degraded"] + summary["failed"]
    note = (
        f"ok rows only: {summary['degraded']} degraded and {summary['failed']} failed rows "
        f"left out (see results.csv)"
        if left
        else ""
    )

    fig, ax = plt.subplots(figsize=(max(6, 1.6 * len(summary["scenarios"]) + 2), 4.2))
    cells = {(c["scenario"], c["method"]): (c["nmse"], c["sem"]) for c in summary["by_scenario"]}
    _grouped_bars(
        ax, summary["scenarios"], methods, cells, "NMSE by scenario (mean ± SEM across utterances)"
    )
    paths.append(_save(fig, out_dir / FIGURES[0], plt, note))

    fig, ax = plt.subplots(figsize=(6, 4.2))
    for entry in summary["convergence"]:
        curve = entry["curve"]
        if not curve:
            continue
        k = np.array([c["after"] for c in curve])
        mean = np.array([c["nmse"] for c in curve])
        sem = np.array([c["sem"] for c in curve])
        (line,) = ax.plot(k, mean, marker="o", label=_label(entry["method"]))
        ax.fill_between(k, mean - sem, mean + sem, alpha=0.2, color=line.get_color())
    ax.set_xlabel("interventions so far")
    ax.set_ylabel("NMSE (sum form)")
    ax.set_title("Convergence (mean ± SEM over all episodes)")
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.grid(alpha=0.3)
    ax.legend(title="method", fontsize=8)
    paths.append(_save(fig, out_dir / FIGURES[1], plt, note))

    fig, ax = plt.subplots(figsize=(max(7, 1.5 * len(summary["utterances"]) + 2), 4.6))
    cells = {(c["utterance"], c["method"]): (c["nmse"], c["sem"]) for c in summary["by_utterance"]}
    _grouped_bars(
        ax,
        summary["utterances"],
        methods,
        cells,
        "NMSE by utterance (mean ± SEM over scenarios and seeds)",
    )
    paths.append(_save(fig, out_dir / FIGURES[2], plt, note))
    return paths


def _save(fig, path: Path, plt, note: str = "") -> Path:
    fig.tight_layout(rect=(0, 0.04, 1, 1) if note else None)
    if note:
        fig.text(0.01, 0.005, note, fontsize=7, color="#a05000", ha="left", va="bottom")
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    tmp.replace(path)
    return path
