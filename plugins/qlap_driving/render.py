"""Pictures of a driving episode for ``qlap run ... --render PATH``.

* ``.png``: the whole episode from above, the road laid left to right and split into rows, the
  lateral axis stretched so that swerves around cones show: road and lane lines, cones,
  puddles, the other cars' tracks and their places at each correction, the driven path, the
  human-driven window segments and the robot's counterfactual segments.
* ``.gif``: an animation following the car, drawn by highway-env (:mod:`qlap_driving.env`),
  with the robot's counterfactual shown as a translucent red car during each correction.

Both are written atomically (a temporary file beside the target, then ``os.replace``).
"""

from __future__ import annotations

import math
import os
import secrets
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from qlap_cli.api import MissingExtraError, QlapError
from qlap_driving.dynamics import CarState

if TYPE_CHECKING:
    from qlap_cli.api import RunResult
    from qlap_driving.domain import DrivingDomain

SUFFIXES = (".png", ".gif")

ROW_LENGTH = 6.0  # at most this much road (simulator units) per row of the PNG
ROW_HEIGHT_IN = 1.9  # target height of one row, inches
FIG_WIDTH_IN = 15.0

ROAD = "#a3a3a3"
VERGE = "#dfe8d2"
CONE, CONE_EDGE = "#ff8c00", "#7a3d00"
PUDDLE, PUDDLE_EDGE = "#3d85c6", "#12406e"
CAR = "#a03cc8"
PATH = "#111111"
HUMAN = "#1a9641"
ROBOT = "#e8282a"

GIF_EVERY = 4  # steps per GIF frame outside the corrections
GIF_FRAME_MS = 100
GIF_LAST_FRAME_MS = 1500
GIF_CAPTION_PX = 62


def render_episode(domain: DrivingDomain, result: RunResult, path: str | Path) -> None:
    """Draw ``result`` (an episode of ``domain``) to ``path``:
    a top-down PNG of the whole episode, or a GIF that follows the car."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise QlapError(f"--render {path}: the picture must end in .png or .gif")
    folder = path.parent
    if not folder.is_dir():
        raise QlapError(f"--render {path}: the folder {folder} does not exist")
    if suffix == ".gif":
        _atomic(path, lambda tmp: _write_gif(result, tmp))
    else:
        _atomic(path, lambda tmp: _write_png(domain, result, tmp))


def _atomic(path: Path, write: Callable[[Path], None]) -> None:
    # Same folder, so os.replace is a rename; a plain open keeps the user's umask.
    tmp = path.with_name(f".{path.stem}.{secrets.token_hex(4)}.tmp{path.suffix}")
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as err:
        raise QlapError(f"--render {path}: cannot write it ({err.strerror or err})") from None
    finally:
        tmp.unlink(missing_ok=True)


# -- the PNG -------------------------------------------------------------------------------


def _title(result: RunResult) -> str:
    scn = result.scenario
    data = result.as_dict()
    said = f'"{result.utterance}"' if result.utterance else "no language"
    names = scn.feature_names
    final = ", ".join(f"{n} {w:.3g}" for n, w in zip(names, result.final_weights, strict=True))
    truth = ", ".join(f"{w:.3g}" for w in scn.ground_truth)
    return (
        f"{scn.title or scn.name} · method {result.method} · {said} · seed {result.seed} · "
        f"NMSE {data['nmse']:.4f}\nfinal weights: {final}   (ground truth {truth})"
    )


def _write_png(domain: DrivingDomain, result: RunResult, out: Path) -> None:
    from matplotlib.figure import Figure  # Agg canvas, no pyplot state
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    ep = result.episode
    road = domain.config.road
    world = domain.reset(result.seed)
    start, layout = world.ego, world.layout
    xs = np.array([start.x] + [r["x"] for r in ep.records])
    ys = np.array([start.y] + [r["y"] for r in ep.records])
    # A window (a, b) starts from the state after step a - 1; note the other cars there.
    starts = [a - 1 for a, _ in result.scenario.episode.windows[: len(ep.human_segments)]]
    cars_at: dict[int, np.ndarray] = {}
    for k in range(len(ep.records)):  # the windows all start before the last step
        if k in starts:
            cars_at[k] = world.cars
        world = domain.step(world, np.zeros(2))
    tracks = list(zip(domain.reset(result.seed).cars, world.cars, strict=True))

    seg_x = [s["x"] for seg in (*ep.human_segments, *ep.robot_segments) for s in seg]
    lat_lo = min(road.left_limit, xs.min(), *seg_x) - 0.06
    lat_hi = max(road.right_limit, xs.max(), *seg_x) + 0.06
    y0, y1 = ys.min() - 0.4, ys.max() + 0.4
    rows = max(1, math.ceil((y1 - y0) / ROW_LENGTH))
    span = (y1 - y0) / rows
    stretch = ROW_HEIGHT_IN * span / ((lat_hi - lat_lo) * (FIG_WIDTH_IN - 1.0))

    fig = Figure(figsize=(FIG_WIDTH_IN, rows * (ROW_HEIGHT_IN + 0.4) + 1.3), layout="constrained")
    axes = fig.subplots(rows, 1, squeeze=False)[:, 0]
    box = _car_box(domain.config.car_size)
    lanes = sorted(road.lanes)
    for row, ax in enumerate(axes):
        _draw_road(ax, road, lanes, layout.obstacles)
        _draw_cars(ax, box, tracks, cars_at, starts)
        ax.plot(ys, xs, color=PATH, lw=1.1, zorder=6)
        ax.add_patch(box(start.x, start.y, start.heading, fc="white", ec=PATH, zorder=7))
        _draw_corrections(ax, box, result, lat_lo)
        ax.set_xlim(y0 + row * span, y0 + (row + 1) * span)
        ax.set_ylim(lat_hi, lat_lo)  # x grows downwards: the driver's right, driving rightwards
        ax.set_aspect(stretch)
        ax.set_yticks(lanes, [f"{x:+.2f}" for x in lanes], fontsize=8)
        ax.tick_params(axis="x", labelsize=8)
        ax.set_ylabel("x (lane)", fontsize=8)
    axes[-1].set_xlabel(
        f"y, along the road (the car drives left to right; lateral axis stretched ×{stretch:.1f})",
        fontsize=9,
    )
    fig.suptitle(_title(result), fontsize=11)
    handles = [
        Line2D([], [], color=PATH, lw=1.2, label="driven path"),
        Line2D([], [], color=HUMAN, lw=5, alpha=0.85, label="human-driven correction"),
        Line2D([], [], color=ROBOT, lw=2.2, marker=">", label="robot's counterfactual"),
        Patch(fc="white", ec=PATH, label="ego at the start and at each correction"),
    ]
    if layout.cones:
        handles.append(Patch(fc=CONE, ec=CONE_EDGE, label="cone"))
    if layout.puddles:
        handles.append(Patch(fc=PUDDLE, ec=PUDDLE_EDGE, label="puddle"))
    if tracks:
        handles.append(Patch(fc=CAR, alpha=0.8, label="other car at correction n (and its track)"))
    fig.legend(handles=handles, loc="outside lower center", ncol=4, fontsize=8, frameon=False)
    fig.savefig(out, dpi=110, format="png")


def _draw_road(ax: Any, road: Any, lanes: Sequence[float], obstacles: Sequence[Any]) -> None:
    from matplotlib.patches import Rectangle

    ax.set_facecolor(VERGE)
    width = road.right_limit - road.left_limit
    length = road.end_y - road.start_y
    ax.add_patch(Rectangle((road.start_y, road.left_limit), length, width, color=ROAD, zorder=0))
    along = {"xmin": road.start_y, "xmax": road.end_y, "color": "white", "zorder": 1}
    ax.hlines([road.left_limit, road.right_limit], lw=2.2, **along)
    dividers = [(a + b) / 2 for a, b in zip(lanes, lanes[1:], strict=False)]
    ax.hlines(dividers, lw=1.4, ls=(0, (6, 6)), **along)
    for o in obstacles:
        fc, ec = (CONE, CONE_EDGE) if o.kind == "cone" else (PUDDLE, PUDDLE_EDGE)
        corner = (o.y - o.height / 2, o.x - o.width / 2)
        ax.add_patch(Rectangle(corner, o.height, o.width, fc=fc, ec=ec, lw=0.8, zorder=2))


def _draw_cars(
    ax: Any,
    box: Callable[..., Any],
    tracks: Sequence[tuple[np.ndarray, np.ndarray]],
    cars_at: Mapping[int, np.ndarray],
    starts: Sequence[int],
) -> None:
    """The other cars: faded tracks, and boxes numbered by the correction they were seen at."""
    for first, last in tracks:
        ax.plot([first[1], last[1]], [first[0], last[0]], color=CAR, lw=6, alpha=0.15, zorder=2)
    for k, cars in cars_at.items():
        for x, y, _, heading in cars:
            ax.add_patch(box(x, y, heading, facecolor=CAR, alpha=0.8, zorder=3))
            ax.text(
                y,
                x,
                str(starts.index(k) + 1),
                color="white",
                fontsize=7,
                ha="center",
                va="center",
                zorder=4,
                clip_on=True,
            )


def _draw_corrections(ax: Any, box: Callable[..., Any], result: RunResult, top: float) -> None:
    """Each window: the human-driven states, the robot's counterfactual, a numbered label."""
    ep = result.episode
    pairs = zip(ep.human_segments, ep.robot_segments, result.scenario.episode.windows, strict=False)
    for i, (human, robot, (a, b)) in enumerate(pairs):
        (hy, hx), (ry, rx) = _track(human), _track(robot)
        ax.plot(hy, hx, color=HUMAN, lw=5, alpha=0.85, solid_capstyle="round", zorder=5)
        ax.plot(ry, rx, color=ROBOT, lw=2.2, zorder=6)
        ax.plot(ry[-1], rx[-1], marker=">", color=ROBOT, ms=6, zorder=6)
        h0 = human[0]
        ax.add_patch(box(h0["x"], h0["y"], h0["heading"], fc="none", ec=PATH, zorder=7))
        ax.text(
            h0["y"],
            top + 0.012,
            f"correction {i + 1} (steps {a}-{b})",
            fontsize=8,
            ha="left",
            va="top",
            zorder=8,
            clip_on=True,
            bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": HUMAN, "lw": 0.8},
        )


def _car_box(size: tuple[float, float]) -> Callable[..., Any]:
    """A factory of car outlines (length along the heading) in (y, x) plot coordinates."""
    from matplotlib.patches import Polygon

    length, width = size

    def box(x: float, y: float, heading: float, **style: Any) -> Polygon:
        c, s = math.cos(heading), math.sin(heading)
        corners = [
            (y + s * u * length / 2 + c * v * width / 2, x + c * u * length / 2 - s * v * width / 2)
            for u, v in ((-1, -1), (-1, 1), (1, 1), (1, -1))
        ]
        return Polygon(corners, closed=True, lw=1.1, **style)

    return box


def _track(states: Sequence[Mapping[str, Any]]) -> tuple[list[float], list[float]]:
    return [s["y"] for s in states], [s["x"] for s in states]


# -- the GIF -------------------------------------------------------------------------------


def _write_gif(result: RunResult, out: Path) -> None:
    try:
        from qlap_driving.env import DrivingEnv
    except ImportError as err:
        if (err.name or "").split(".")[0] not in ("highway_env", "gymnasium", "pygame"):
            raise
        raise MissingExtraError("--render with a .gif", "highway-env", "driving") from None
    from PIL import Image

    ep = result.episode
    scn = result.scenario
    steps = len(ep.records)
    ghosts = _ghosts(scn.episode.windows, ep.robot_segments)
    env = DrivingEnv(config={"scenario": scn, "seed": result.seed}, render_mode="rgb_array")
    layout = env.world.layout
    present = {"cones": layout.cones, "puddles": layout.puddles, "cars": len(env.world.cars)}
    caption = _Caption(result, steps, [k for k, there in present.items() if there])
    frames = []
    try:
        # Every GIF_EVERY-th step, and every step of a correction (slow motion) to follow it.
        for k in sorted({*range(0, steps, GIF_EVERY), *ghosts, steps}):
            env.show(_state(ep.records[k - 1]) if k else env.world.ego, k, ghosts.get(k))
            frame = caption.above(Image.fromarray(env.render()), k, k in ghosts)
            # Fast octree quantising looks the same here and is twice as fast as the default.
            frames.append(frame.quantize(colors=255, method=Image.Quantize.FASTOCTREE))
    finally:
        env.close()
    # Hold the last frame so that the loop's restart is plain.
    durations = [GIF_FRAME_MS] * (len(frames) - 1) + [GIF_LAST_FRAME_MS]
    frames[0].save(
        out, format="GIF", save_all=True, append_images=frames[1:], duration=durations, loop=0
    )


class _Caption:
    """Three lines of text above a frame: the run, the moment, the colours."""

    KEY = {"cars": "purple: other cars", "cones": "yellow: cones", "puddles": "blue: puddles"}

    def __init__(self, result: RunResult, steps: int, shown: Sequence[str]) -> None:
        from PIL import ImageFont

        scn = result.scenario
        said = f'"{result.utterance}"' if result.utterance else "no language"
        self.head = f"{scn.title or scn.name} · {result.method} · {said} · seed {result.seed}"
        self.steps = steps
        try:
            self.font = ImageFont.load_default(size=14)
        except TypeError:  # Pillow < 10.1 has only its small bitmap font
            self.font = ImageFont.load_default()
        key = ["green: the car", "red: the robot's counterfactual", *(self.KEY[k] for k in shown)]
        self.key = " · ".join(key)

    def above(self, picture: Any, step: int, correcting: bool) -> Any:
        from PIL import Image, ImageDraw

        width, height = picture.size
        canvas = Image.new("RGB", (width, height + GIF_CAPTION_PX), "white")
        canvas.paste(picture, (0, GIF_CAPTION_PX))
        draw = ImageDraw.Draw(canvas)
        if correcting:
            status, color = "correction (slow motion): the human drives", HUMAN
        else:
            status, color = "the robot drives", "black"
        draw.text((8, 3), self.head, fill="black", font=self.font)
        draw.text((8, 22), f"step {step}/{self.steps} · {status}", fill=color, font=self.font)
        draw.text((8, 41), self.key, fill="#555555", font=self.font)
        return canvas


def _ghosts(
    windows: Sequence[tuple[int, int]], robot_segments: Sequence[Sequence[Mapping[str, Any]]]
) -> dict[int, CarState]:
    # A window (a, b) starts from the state after step a - 1: its j-th state is after a - 1 + j.
    out = {}
    for (a, _), segment in zip(windows, robot_segments, strict=False):
        for j, state in enumerate(segment):
            out[a - 1 + j] = _state(state)
    return out


def _state(record: Mapping[str, Any]) -> CarState:
    return CarState(record["x"], record["y"], record["speed"], record["heading"])
