"""The robosuite arm in the play window: robosuite's front camera rendered by MuJoCo offscreen
(EGL) and blitted into the pygame window.

The rendering runs in a child process with no X display: EGL inside a process that also has
an X window fails on displays without GPU access (Xvfb, some remote desktops). The child
loads the same MJCF model; every frame it is sent the joint positions and sends back the
pixels. Frames are asked for asynchronously: :meth:`RobosuiteScene.paint` shows the newest
frame that has arrived and asks for the next one, and never waits for the renderer (except
for the very first frame), so a slow software renderer lowers the frame rate but never
slows the arm. The frame is rendered small (``FRAME``) and scaled up. The robot's
counterfactual during a correction is not drawn (it has no simulator state, only the
end-effector model's).
"""

from __future__ import annotations

import atexit
import os
from typing import Any

import numpy as np

from qlap_cli.errors import QlapError

CAMERA = "frontview"  # the robot faces the person: see qlap_study.controls.ArmControls
FRAME = (320, 240)  # software EGL: cost grows with pixels; scaled up to the panel


def _render_frames(conn: Any, xml: str, size: tuple[int, int], camera: str) -> None:
    """The child process: render each joint-position vector it is sent, until ``None`` or
    the parent is gone; the renderer is closed here, not at interpreter exit (where MuJoCo's
    EGL teardown prints tracebacks)."""
    os.environ.pop("DISPLAY", None)
    os.environ["MUJOCO_GL"] = "egl"
    os.environ["PYOPENGL_PLATFORM"] = "egl"
    import mujoco

    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    renderer = mujoco.Renderer(model, size[1], size[0])
    try:
        conn.send("ready")
        while (qpos := conn.recv()) is not None:
            data.qpos[:] = qpos
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=camera)
            conn.send_bytes(renderer.render().tobytes())
    except (EOFError, BrokenPipeError, ConnectionResetError, KeyboardInterrupt):
        pass  # the parent ended (or was interrupted): just stop
    finally:
        renderer.close()


#: Rendering children no scene uses right now, by model XML: a study opens a scene for every
#: demonstration, block and learned-behaviour view, and starting a child (Python, MuJoCo,
#: EGL) costs seconds, so a closed scene's child waits here for the next scene of the model.
_IDLE: dict[str, tuple[Any, Any]] = {}


def shutdown() -> None:
    """Stop every idle rendering child (also at exit)."""
    while _IDLE:
        _, (process, conn) = _IDLE.popitem()
        _stop(process, conn)


def _stop(process: Any, conn: Any) -> None:
    if process.is_alive():
        try:
            conn.send(None)
        except (BrokenPipeError, EOFError, OSError):
            pass
        process.join(timeout=5)
    if process.is_alive():
        process.kill()


atexit.register(shutdown)


class RobosuiteScene:
    def __init__(self, domain: Any, scenario: Any) -> None:
        import multiprocessing

        import pygame

        self.pg = pygame
        self.domain = domain
        self.font = pygame.font.Font(None, 24)
        self._asked = False  # a frame is being rendered
        self._image: Any = None  # the newest frame that arrived
        self.frames = 0  # frames received (for the benchmark)
        self._xml = domain.env.model.get_xml()
        idle = _IDLE.pop(self._xml, None)
        if idle is not None and idle[0].is_alive():
            self.process, self.conn = idle
            return
        context = multiprocessing.get_context("spawn")
        self.conn, child = context.Pipe()
        self.process = context.Process(
            target=_render_frames, args=(child, self._xml, FRAME, CAMERA), daemon=True
        )
        self.process.start()
        if not self.conn.poll(60) or self.conn.recv() != "ready":
            self.close()
            raise QlapError(
                "qlap play: MuJoCo could not render offscreen (EGL); install your GPU's EGL "
                "driver or Mesa's libegl1, or use --headless with --input script:FILE"
            )

    def close(self) -> None:
        """Done with this scene: its rendering child waits for the next scene of the same
        model (one per model; :func:`shutdown` stops them)."""
        try:
            if self._asked and self.conn.poll(5):
                self.conn.recv_bytes()  # the frame in flight
            self._asked = False
        except (BrokenPipeError, EOFError, OSError):
            pass
        if self.process.is_alive() and self._xml not in _IDLE:
            _IDLE[self._xml] = (self.process, self.conn)
        else:
            _stop(self.process, self.conn)

    def _frame(self) -> Any:
        """The newest frame, asking for the next one; waits only while there is none yet."""
        if self._asked and (self._image is None or self.conn.poll()):
            self._image = self.pg.image.frombuffer(self.conn.recv_bytes(), FRAME, "RGB")
            self.frames += 1
            self._asked = False
        if not self._asked:
            self.conn.send(np.array(self.domain.env.sim.data.qpos))
            self._asked = True
        if self._image is None:
            return self._frame()
        return self._image

    def paint(self, surface: Any, world: Any, robot_world: Any | None) -> None:
        pg = self.pg
        image = self._frame()
        width, height = surface.get_size()
        scale = min(width / FRAME[0], height / FRAME[1])
        shown = pg.transform.smoothscale(image, (int(FRAME[0] * scale), int(FRAME[1] * scale)))
        surface.fill((20, 20, 20))
        surface.blit(shown, ((width - shown.get_width()) // 2, 0))
        facts = self.domain.describe(world)
        lines = [
            f"phase: {facts['phase']}",
            f"block to Zone B: {facts['zone_b_distance'] * 100:.1f} cm · "
            f"to the green block: {facts['green_distance'] * 100:.1f} cm",
            "arrows/WASD: away from you, towards you, left, right · R/F: up, down",
        ]
        y = shown.get_height() + 16
        for line in lines:
            surface.blit(self.font.render(line, True, (230, 230, 230)), (16, y))
            y += 26
