"""Top view of the two-block table with an episode's end-effector path (PNG, or GIF)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from qlap_robosuite.features import Layout

ROBOT, HUMAN, COUNTERFACTUAL = "#303030", "#8e24aa", "#1e88e5"
GIF_FRAMES = 40


def draw(layout: Layout, result: Any, path: Path) -> None:
    """Draw ``result`` (a :class:`qlap_cli.runner.RunResult`) on ``layout`` to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ep = result.episode
    xy = np.array([[r["x"], r["y"]] for r in ep.records])
    human = np.array([bool(r["in_window"]) for r in ep.records])
    fig, ax = plt.subplots(figsize=(7.5, 6.0), dpi=110)
    _table(ax, layout)
    for i, seg in enumerate(ep.robot_segments):
        pts = np.array([[s["x"], s["y"]] for s in seg])
        ax.plot(*pts.T, ls="--", lw=1.4, color=COUNTERFACTUAL,
                label="robot's plan during a correction" if i == 0 else None)  # fmt: skip
    lines = [ax.plot([], [], lw=1.8, color=ROBOT, label="robot (learned weights)")[0]]
    lines.append(ax.plot([], [], lw=3.2, color=HUMAN, label="human correction")[0])
    final = ep.records[-1]
    placed = _square((final["block_x"], final["block_y"]), layout.block_half[0], "#c62828", 1)
    ax.add_patch(placed)
    nmse = result.as_dict()["nmse"]
    words = f" · “{result.utterance}”" if result.utterance else ""
    ax.set_title(f"{result.scenario.name} · {result.method}{words} · NMSE {nmse:.4f}", fontsize=10)
    ax.legend(loc="lower left", fontsize=7.5, framealpha=0.9)

    def show(upto: int) -> None:
        # Each window's path starts from the state before it, so it joins the robot's line.
        for line, mask in ((lines[0], ~human), (lines[1], human)):
            pts = np.full((upto, 2), np.nan)
            keep = mask[:upto] | np.r_[mask[1:upto], False]
            pts[keep] = xy[:upto][keep]
            line.set_data(pts[:, 0], pts[:, 1])
        placed.set_visible(upto == len(xy))

    if path.suffix.lower() == ".gif":
        from matplotlib.animation import FuncAnimation, PillowWriter

        stops = np.unique(np.linspace(1, len(xy), GIF_FRAMES).astype(int))
        anim = FuncAnimation(fig, lambda k: show(int(k)), frames=stops)
        anim.save(str(path), writer=PillowWriter(fps=8))
    else:
        show(len(xy))
        fig.savefig(path, bbox_inches="tight")
    plt.close(fig)


def _square(centre, half: float, colour: str, alpha: float, **kw):
    from matplotlib.patches import Rectangle

    x, y = centre
    return Rectangle((x - half, y - half), 2 * half, 2 * half, color=colour, alpha=alpha, **kw)


def _table(ax, lay: Layout) -> None:
    from matplotlib.patches import Circle, Rectangle

    ax.set_facecolor("#efe6d8")  # the table top
    for zone, colour, label, hatch in (
        (lay.zone_a, "#ef9a9a", "Zone A (start)", None),
        (lay.zone_b, "#81c784", "Zone B (target)", None),
        (lay.zone_c, "#5c8df0", "Zone C (the blue region)", "//"),
    ):
        ax.add_patch(Circle(zone[:2], zone[2], color=colour, alpha=0.55, label=label,
                            hatch=hatch))  # fmt: skip
    g = lay.green
    ax.add_patch(Rectangle((g[0] - lay.green_half[0], g[1] - lay.green_half[1]),
                           2 * lay.green_half[0], 2 * lay.green_half[1], color="#2e7d32",
                           label="green block"))  # fmt: skip
    ax.add_patch(_square(lay.red_start[:2], lay.block_half[0], "#c62828", 0.9, fill=False,
                         lw=1.5, label="red block: start, end"))  # fmt: skip
    ax.text(-0.335, -0.005, "◀ robot base at x = −0.56", fontsize=7, color="#555")
    ax.set_xlim(-0.34, 0.24)
    ax.set_ylim(-0.24, 0.22)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m), away from the robot")
    ax.set_ylabel("y (m), robot's left")
    ax.grid(alpha=0.25)
