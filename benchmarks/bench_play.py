"""How much of a real-time step the play window's work takes, and a scripted session's cost.

Run: ``python benchmarks/bench_play.py`` from the repository root (needs the driving extra;
the robosuite frame needs the robot extra and EGL). Prints milliseconds per drawn frame of
the driving scene and the panel (SDL's dummy video driver: the drawing itself, no display),
of the robosuite front-camera frame through the rendering child process, and the wall time
of a headless scripted session on driving/c (two corrections, mock backend).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
ROOT = Path(__file__).resolve().parents[1]


def _frames(scene_painter, world, n: int) -> float:
    import pygame

    surface = pygame.Surface((720, 720))
    scene_painter.paint(surface, world, None)  # the first frame builds caches
    started = time.perf_counter()
    for _ in range(n):
        scene_painter.paint(surface, world, world)
    return (time.perf_counter() - started) / n * 1000


def driving() -> None:
    from qlap_cli import assemble
    from qlap_cli.episode import Moment
    from qlap_study.window import Window

    scn = assemble.scenario("driving/cpc4")
    dom = assemble.domain(scn)
    window = Window("bench", speed=1e6)
    try:
        window.prepare(scn, "bench")
        window.start(scn, dom)
        world = dom.reset(scn.seed)
        window.moment = Moment(1, world, np.asarray(scn.initial_weights), True, world)
        window.draw()
        started = time.perf_counter()
        for _ in range(200):
            window.draw()
        whole = (time.perf_counter() - started) / 200 * 1000
        scene = _frames(window.scene, world, 200)
    finally:
        window.close()
    dt = dom.config.dt * 1000
    print(f"driving (cpc4): scene {scene:.2f} ms, whole window {whole:.2f} ms per frame; "
          f"a step lasts {dt:.0f} ms")  # fmt: skip


def robosuite() -> None:
    import pygame

    from qlap_cli import assemble
    from qlap_robosuite.live import RobosuiteScene

    scn = assemble.scenario("robosuite/two_block")
    dom = assemble.domain(scn)
    world = dom.reset(scn.seed)
    pygame.display.init()
    pygame.font.init()
    scene = RobosuiteScene(dom, scn)
    try:
        ms = _frames(scene, world, 20)
    finally:
        scene.close()
        pygame.quit()
    print(f"robosuite: front-camera frame {ms:.0f} ms; a step lasts {dom.task.dt * 1000:.0f} ms")


def scripted_session() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "two.jsonl"
        lines = [{"step": k, "control": [0.0, 1.0 if k < 50 else -1.0]} for k in range(45, 56)]
        lines += [{"step": k, "control": [0.0, 1.0 if k < 90 else -1.0]} for k in range(85, 96)]
        lines += [{"step": 45, "say": "Steer clear of the cone."}]
        script.write_text("\n".join(json.dumps(x) for x in lines))
        started = time.perf_counter()
        qlap = [sys.executable, "-c", "from qlap_cli.cli import main; main()"]
        args = ["play", "driving/c", "--input", f"script:{script}", "--headless"]
        out = ["--out", str(Path(tmp) / "s"), "--json"]
        subprocess.run([*qlap, *args, *out], check=True, capture_output=True, cwd=ROOT)
        print(f"headless scripted session, driving/c, whole command: "
              f"{time.perf_counter() - started:.2f} s")  # fmt: skip


if __name__ == "__main__":
    driving()
    scripted_session()
    if "--no-robot" not in sys.argv:
        robosuite()
