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
#: What every error bar shows.
INTERVAL = (
    "bars: mean; whiskers: 95 % two-way bootstrap CI of the mean (utterances × seeds: "
    "copies add no width; see docs/statistics.md)"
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
        # Missing cells and measures (None) are gaps; a cell without an interval (one
        # distinct outcome) has no bar.
        pairs = [cells.get((g, method)) or (None, None) for g in groups]
        means = np.array([np.nan if m is None else m for m, _ in pairs], dtype=float)
        ax.bar(
            x + (i - (len(methods) - 1) / 2) * width,
            means,
            width,
            yerr=_error_bars(means, [ci for _, ci in pairs]),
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


def _error_bars(means: np.ndarray, intervals: list) -> np.ndarray:
    """Matplotlib's asymmetric ``yerr`` (below, above) from each bar's interval; the
    interval's centre (the mean of the distinct outcomes) may sit off the bar, so a bar
    never gets a negative length."""
    below, above = np.zeros(len(means)), np.zeros(len(means))
    for i, (mean, ci) in enumerate(zip(means, intervals, strict=True)):
        if ci is not None and np.isfinite(mean):
            below[i], above[i] = max(mean - ci[0], 0.0), max(ci[1] - mean, 0.0)
    return np.vstack([below, above])


def _interval_key(metric: str) -> str:
    return "ci" if metric == "nmse" else f"{metric}_ci"


def _grouped(summary: dict[str, Any], group: str, metric: str):
    """The bar groups of a ``by_<group>`` table (one per value, × person when there are
    several) and its cells keyed by (group name, method label): (mean, interval)."""
    rows = table_rows(summary, group)
    names = [with_human(g, h, summary) for g, h in rows]
    cells = {
        (with_human(c[group], c.get("human", "expert"), summary), c["label"]): (
            c.get(metric),
            c.get(_interval_key(metric)),
        )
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
    scenarios, cells = _grouped(summary, "scenario", "nmse")
    width = min(MAX_WIDTH, max(6, 1.6 * len(scenarios) + 2))
    left = summary["degraded"] + summary["failed"]
    note = (
        f"ok rows only: {summary['degraded']} degraded and {summary['failed']} failed rows "
        f"left out (see results.csv)"
        if left
        else ""
    )

    fig, ax = plt.subplots(figsize=(width, 4.2))
    _grouped_bars(ax, scenarios, methods, cells, "NMSE by scenario")
    paths.append(_save(fig, out_dir / FIGURES[0], plt, note, INTERVAL))

    people = summary.get("humans", ["expert"])
    # A few curves keep their legend inside; more would hide them, so it goes beside.
    inside = len(people) == 1 and len(methods) <= 4
    fig, ax = plt.subplots(figsize=(6.5 if inside else 10, 4.4))
    # One colour per method; with several people, one line style per person.
    colours = {m: f"C{i % 10}" for i, m in enumerate(methods)}
    styles = {h: STYLES[i % len(STYLES)] for i, h in enumerate(people)}
    for entry in summary["convergence"]:
        curve = entry["curve"]
        if not curve:
            continue
        k = np.array([c["after"] for c in curve])
        mean = np.array([c["nmse"] for c in curve])
        bounds = [(c["nmse"], c["nmse"]) if c.get("ci") is None else c["ci"] for c in curve]
        low, high = np.array(bounds, dtype=float).T
        human = entry.get("human", "expert")
        colour = colours.get(entry["label"])
        name = with_human(entry["label"], human, summary)
        distinct = entry.get("distinct_episodes", entry["episodes"])
        name += f" ({distinct} of {entry['episodes']} episodes distinct)"
        ax.plot(k, mean, marker="o", color=colour, linestyle=styles.get(human), label=_label(name))
        ax.fill_between(k, low, high, alpha=0.2 / len(people), color=colour)
    ax.set_xlabel("interventions so far")
    ax.set_ylabel("NMSE (sum form)")
    ax.set_title(
        "Convergence: mean and 95 % bootstrap CI over distinct episodes\n"
        "(rows that repeat another episode bit for bit are counted once)",
        fontsize=10,
    )
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.grid(alpha=0.3)
    if inside:
        ax.legend(title="method", fontsize=7)
    else:
        ax.legend(
            title="method" if len(people) == 1 else "method · human",
            fontsize=7,
            loc="upper left",
            bbox_to_anchor=(1.01, 1.0),
        )
    paths.append(_save(fig, out_dir / FIGURES[1], plt, note))

    utterances, cells = _grouped(summary, "utterance", "nmse")
    fig, ax = plt.subplots(figsize=(min(MAX_WIDTH, max(7, 1.5 * len(utterances) + 2)), 4.6))
    _grouped_bars(
        ax,
        utterances,
        methods,
        cells,
        "NMSE by utterance, over scenarios and seeds",
    )
    paths.append(_save(fig, out_dir / FIGURES[2], plt, note, INTERVAL))

    fig, axes = plt.subplots(2, 1, figsize=(width, 7.6))
    for ax, metric, title in zip(
        axes,
        ("replay_regret_direction", "replay_regret"),
        (
            "Replay regret of the learned direction, rescaled to ‖θ*‖",
            "Raw replay regret: the weights as learned (depends on their scale)",
        ),
        strict=True,
    ):
        _, cells = _grouped(summary, "scenario", metric)
        _grouped_bars(
            ax,
            scenarios,
            methods,
            cells,
            title,
            "θ*-return lost in replay (lower is better)",
        )
        ax.axhline(0.0, color="black", linewidth=0.8)
    paths.append(_save(fig, out_dir / FIGURES[3], plt, note, INTERVAL))
    if len(summary.get("humans", [])) > 1:
        paths.append(_robustness(summary, out_dir / ROBUSTNESS, plt, note))
    return paths


def _robustness(summary: dict[str, Any], path: Path, plt, note: str) -> Path:
    """Per rule, NMSE and replay regret with each simulated person: which rule degrades
    gracefully when the person is not the paper's expert."""
    humans = summary["humans"]
    methods = summary["labels"]
    spread = (
        "whiskers: 95 % bootstrap CI across scenarios"
        if len(summary["scenarios"]) > 1
        else INTERVAL
    )
    fig, axes = plt.subplots(2, 1, figsize=(min(MAX_WIDTH, max(7, 1.3 * len(humans) + 3)), 7.6))
    for ax, (metric, title, ylabel) in zip(
        axes,
        (
            ("nmse", "NMSE", "NMSE (sum form; lower is better)"),
            (
                "replay_regret_direction",
                "Replay regret (direction at ‖θ*‖)",
                "θ*-return lost in replay (lower is better)",
            ),
        ),
        strict=True,
    ):
        cells = {
            (c["human"], c["label"]): (c.get(metric), c.get(_interval_key(metric)))
            for c in summary["by_human"]
        }
        _grouped_bars(
            ax,
            humans,
            methods,
            cells,
            f"{title} by simulated person (mean over {', '.join(summary['scenarios'])}; {spread})",
            ylabel,
        )
        ax.set_xlabel("simulated person (--human)")
    axes[1].axhline(0.0, color="black", linewidth=0.8)
    return _save(fig, path, plt, note, spread)


def _save(fig, path: Path, plt, note: str = "", caption: str = "") -> Path:
    """Write ``fig``; ``caption`` (what the error bars show) and ``note`` (rows left out)
    go under it."""
    lines = int(bool(note)) + int(bool(caption))
    fig.tight_layout(rect=(0, 0.035 * lines * 4.2 / fig.get_figheight(), 1, 1) if lines else None)
    if caption:
        fig.text(0.01, 0.005, caption, fontsize=7, color="#404040", ha="left", va="bottom")
    if note:
        height = 0.03 * 4.2 / fig.get_figheight() if caption else 0.005
        fig.text(0.01, height, note, fontsize=7, color="#a05000", ha="left", va="bottom")
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    tmp.replace(path)
    return path
