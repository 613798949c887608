"""A picture of one episode: the robot's path, the person's corrections, obstacle and zone."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from qlap_point.model import Layout


def draw(layout: Layout, result: Any, path: Path) -> None:
    """``result`` is a :class:`qlap_cli.runner.RunResult`: ``result.episode.records`` holds one
    ``describe()`` mapping per step plus ``step`` and ``in_window``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    records = result.episode.records
    fig, ax = plt.subplots(figsize=(8, 3.2), dpi=120)
    (x0, x1), (y0, y1) = layout.zone_x, layout.zone_y
    ax.add_patch(
        Rectangle((x0, y0), x1 - x0, y1 - y0, color="#c8a165", alpha=0.5, label="slow zone")
    )
    ax.add_patch(
        Circle(layout.obstacle, layout.radius, color="#d62728", alpha=0.7, label="obstacle")
    )
    ax.plot(
        [r["x"] for r in records], [r["y"] for r in records], color="#1f77b4", lw=1.5, label="robot"
    )
    for i, (start, end) in enumerate((c.start, c.end) for c in result.episode.corrections):
        part = [r for r in records if start <= r["step"] <= end]
        ax.plot(
            [r["x"] for r in part],
            [r["y"] for r in part],
            color="#2ca02c",
            lw=3,
            label="person's correction" if i == 0 else None,
        )
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(f"{result.scenario.name} · {result.method} · seed {result.seed}")
    ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
