"""The paper's figures from a sweep summary (matplotlib, written as PNG files)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from qlap_cli.sweep.summary import table_rows, with_human
from qlap_cli.terminal import inert

FIGURES = (
    "nmse_by_scenario.png",
    "convergence.png",
    "utterances.png",
    "replay_regret_by_scenario.png",
)
#: Drawn when a sweep has more than one simulated person (``--human a,b``).
ROBUSTNESS = "robustness.png"
#: Inches; a grid of many scenarios and people folds its labels rather than growing wider.
MAX_WIDTH = 18
#: Line styles that tell simulated people apart in the convergence figure.
STYLES = (
    "-",
    "--",
    ":",
    "-.",
    (0, (5, 1, 1, 1, 1, 1)),
    (0, (1, 3)),
    (0, (8, 2)),
    (0, (3, 1, 1, 1)),
)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _label(text: Any) -> str:
    """Untrusted text as a literal label: control characters escaped, no mathtext ($…$)."""
    return inert(text, 60).replace("$", r"\$")


def _grouped_bars(
    ax,
    groups: list[str],
    methods: list[str],
    cells: dict,
    label: str,
    ylabel: str = "NMSE (sum form; lower is better)",
) -> None:
    width = 0.8 / max(len(methods), 1)
    x = np.arange(len(groups))
    for i, method in enumerate(methods):
        # Missing cells and measures (None) are gaps.
        pairs = [cells.get((g, method)) or (None, None) for g in groups]
        means = [np.nan if m is None else m for m, _ in pairs]
        sems = [np.nan if e is None else e for _, e in pairs]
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
    ax.set_ylabel(ylabel)
    ax.set_title(label)
    # Outside the axes, so the legend never hides a bar.
    ax.legend(title="method", fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(axis="y", alpha=0.3)


def _grouped(summary: dict[str, Any], group: str, metric: str, sem: str):
    """The bar groups of a ``by_<group>`` table (one per value, × person when there are
    several) and its cells keyed by (group name, method label)."""
    rows = table_rows(summary, group)
    names = [with_human(g, h, summary) for g, h in rows]
    cells = {
        (with_human(c[group], c.get("human", "expert"), summary), c["label"]): (c[metric], c[sem])
        for c in summary[f"by_{group}"]
    }
    return names, cells


def draw(summary: dict[str, Any], out_dir: Path) -> list[Path]:
    """Write the figures into ``out_dir`` (and ``robustness.png`` when the sweep had more
    than one simulated person); returns their paths. Like the tables, they show ok rows only,
    and say so in a footnote when any row was left out."""
    plt = _pyplot()
    methods = summary["labels"]
    paths = []
    scenarios, cells = _grouped(summary, "scenario", "nmse", "sem")
    width = min(MAX_WIDTH, max(6, 1.6 * len(scenarios) + 2))
    left = summary["degraded"] + summary["failed"]
    note = (
        f"ok rows only: {summary['degraded']} degraded and {summary['failed']} failed rows "
        f"left out (see results.csv)"
        if left
        else ""
    )

    fig, ax = plt.subplots(figsize=(width, 4.2))
    _grouped_bars(ax, scenarios, methods, cells, "NMSE by scenario (mean ± SEM across utterances)")
    paths.append(_save(fig, out_dir / FIGURES[0], plt, note))

    people = summary.get("humans", ["expert"])
    fig, ax = plt.subplots(figsize=(6 if len(people) == 1 else 8.5, 4.2))
    # One colour per method; with several people, one line style per person.
    colours = {m: f"C{i % 10}" for i, m in enumerate(methods)}
    styles = {h: STYLES[i % len(STYLES)] for i, h in enumerate(people)}
    for entry in summary["convergence"]:
        curve = entry["curve"]
        if not curve:
            continue
        k = np.array([c["after"] for c in curve])
        mean = np.array([c["nmse"] for c in curve])
        sem = np.array([c["sem"] for c in curve])
        human = entry.get("human", "expert")
        colour = colours.get(entry["label"])
        name = with_human(entry["label"], human, summary)
        ax.plot(k, mean, marker="o", color=colour, linestyle=styles.get(human), label=_label(name))
        ax.fill_between(k, mean - sem, mean + sem, alpha=0.2 / len(people), color=colour)
    ax.set_xlabel("interventions so far")
    ax.set_ylabel("NMSE (sum form)")
    ax.set_title("Convergence (mean ± SEM over all episodes)")
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.grid(alpha=0.3)
    if len(people) == 1:
        ax.legend(title="method", fontsize=8)
    else:
        ax.legend(title="method · human", fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    paths.append(_save(fig, out_dir / FIGURES[1], plt, note))

    utterances, cells = _grouped(summary, "utterance", "nmse", "sem")
    fig, ax = plt.subplots(figsize=(min(MAX_WIDTH, max(7, 1.5 * len(utterances) + 2)), 4.6))
    _grouped_bars(
        ax,
        utterances,
        methods,
        cells,
        "NMSE by utterance (mean ± SEM over scenarios and seeds)",
    )
    paths.append(_save(fig, out_dir / FIGURES[2], plt, note))

    fig, ax = plt.subplots(figsize=(width, 4.2))
    _, cells = _grouped(summary, "scenario", "replay_regret", "replay_regret_sem")
    _grouped_bars(
        ax,
        scenarios,
        methods,
        cells,
        "Replay regret by scenario (mean ± SEM across utterances)",
        "θ*-return lost in replay (lower is better)",
    )
    ax.axhline(0.0, color="black", linewidth=0.8)
    paths.append(_save(fig, out_dir / FIGURES[3], plt, note))
    if len(summary.get("humans", [])) > 1:
        paths.append(_robustness(summary, out_dir / ROBUSTNESS, plt, note))
    return paths


def _robustness(summary: dict[str, Any], path: Path, plt, note: str) -> Path:
    """Per rule, NMSE and replay regret with each simulated person: which rule degrades
    gracefully when the person is not the paper's expert."""
    humans = summary["humans"]
    methods = summary["labels"]
    spread = "SEM across scenarios" if len(summary["scenarios"]) > 1 else "SEM"
    fig, axes = plt.subplots(2, 1, figsize=(min(MAX_WIDTH, max(7, 1.3 * len(humans) + 3)), 7.6))
    for ax, (metric, sem, title, ylabel) in zip(
        axes,
        (
            ("nmse", "sem", "NMSE", "NMSE (sum form; lower is better)"),
            (
                "replay_regret",
                "replay_regret_sem",
                "Replay regret",
                "θ*-return lost in replay (lower is better)",
            ),
        ),
        strict=True,
    ):
        cells = {(c["human"], c["label"]): (c[metric], c[sem]) for c in summary["by_human"]}
        _grouped_bars(
            ax,
            humans,
            methods,
            cells,
            f"{title} by simulated person (mean over {', '.join(summary['scenarios'])}; "
            f"± {spread})",
            ylabel,
        )
        ax.set_xlabel("simulated person (--human)")
    axes[1].axhline(0.0, color="black", linewidth=0.8)
    return _save(fig, path, plt, note)


def _save(fig, path: Path, plt, note: str = "") -> Path:
    fig.tight_layout(rect=(0, 0.04, 1, 1) if note else None)
    if note:
        fig.text(0.01, 0.005, note, fontsize=7, color="#a05000", ha="left", va="bottom")
    from qlap_cli.outputs import atomic_write_with

    try:
        atomic_write_with(path, lambda tmp: fig.savefig(tmp, dpi=120))
    finally:
        plt.close(fig)
    return path
