"""robosuite live play as a person sees it: how soon the first frame is up, how many frames a
second the window shows, and the real-time factor the arm keeps.

Run: ``nice -n 10 python benchmarks/bench_play_robosuite.py [--write]`` from the repository
root (needs the robot extra, pygame and EGL; SDL's dummy video driver, so no display is
needed). One episode of ``robosuite/two_block`` (160 steps of 0.05 s) in the real play
window at ``--speed 1`` with nobody correcting. Prints, and with ``--write`` puts into
docs/person-in-the-loop.md between the ``robosuite-live`` markers:

- first frame: seconds from opening the scene (the rendering child starting, EGL, the model)
  to the first frame on screen, and from the command's start (the robosuite domain built);
- frames/s: frames rendered and shown per wall second while the arm moved;
- real-time factor: simulated seconds over wall seconds of the whole episode, as measured
  here, beside what the window's panel showed at the end (it must agree);
- the machine: CPU count and load average, since the numbers depend on them.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
sys.path.insert(0, str(Path(__file__).resolve().parent))


def measure() -> dict[str, float]:
    started = time.perf_counter()
    from qlap_cli import assemble
    from qlap_cli.episode import Bystander
    from qlap_study import play
    from qlap_study.session import SessionLog
    from qlap_study.window import Window

    scn = assemble.scenario("robosuite/two_block")
    dom = assemble.domain(scn)
    built = time.perf_counter()
    window = Window("bench", speed=1.0)
    first: list[float] = []
    steps: list[float] = []
    show = window.show

    def timed_show(moment):
        show(moment)
        if not first and window.scene is not None and window.scene.frames:
            first.append(time.perf_counter())
        steps.append(time.perf_counter())

    window.show = timed_show
    try:
        window.prepare(scn, "bench")
        opening = time.perf_counter()
        play.play(scn, dom, assemble.updater("phri"), None, Bystander(), SessionLog("bench"),
                  window=window)  # fmt: skip
        frames = window.scene.frames if window.scene is not None else 0
        shown_pace = window._pace
    finally:
        window.close()
    wall = steps[-1] - steps[0]
    return {
        "build_s": built - started,
        "first_frame_s": first[0] - opening,
        "first_frame_from_start_s": first[0] - started,
        "frames_per_s": frames / wall,
        "real_time_factor": (len(steps) - 1) * dom.task.dt / wall,
        "shown_real_time_factor": shown_pace,
        "cpus": os.cpu_count() or 0,
        "load": os.getloadavg()[0],
    }


def main() -> None:
    m = measure()
    print(
        f"robosuite/two_block live: first frame {m['first_frame_s']:.2f} s after the scene "
        f"opened ({m['first_frame_from_start_s']:.1f} s after the start; building the domain "
        f"{m['build_s']:.1f} s), {m['frames_per_s']:.1f} frames/s, real-time factor "
        f"{m['real_time_factor']:.2f} measured ({m['shown_real_time_factor']:.2f} shown); "
        f"{m['cpus']} CPUs, load {m['load']:.1f}"
    )
    if "--write" in sys.argv:
        from readme_tables import markdown_table, replace_table

        table = markdown_table(
            ["first frame after the scene opens", "after the command starts", "frames/s",
             "real-time factor (measured)", "(shown)", "CPUs · load"],
            [[f"{m['first_frame_s']:.2f} s", f"{m['first_frame_from_start_s']:.1f} s",
              f"{m['frames_per_s']:.1f}", f"{m['real_time_factor']:.2f}",
              f"{m['shown_real_time_factor']:.2f}", f"{m['cpus']} · {m['load']:.1f}"]],
        )  # fmt: skip
        replace_table("robosuite-live", table)


if __name__ == "__main__":
    main()
