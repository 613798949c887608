"""The robosuite arm in the play window: robosuite's front camera rendered by MuJoCo offscreen
(EGL) and blitted into the pygame window.

The rendering runs in a child process with no X display: EGL inside a process that also has
an X window fails on displays without GPU access (Xvfb, some remote desktops). The child
loads the same MJCF model; every frame it is sent the joint positions and sends back the
pixels. The robot's counterfactual during a correction is not drawn (it has no simulator
state, only the end-effector model's).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from qlap_cli.api import Axes, QlapError

CAMERA = "frontview"  # the robot faces the person: see ArmControls below
FRAME = (480, 360)


def _render_frames(conn: Any, xml: str, size: tuple[int, int], camera: str) -> None:
    """The child process: render each joint-position vector it is sent."""
    os.environ.pop("DISPLAY", None)
    os.environ["MUJOCO_GL"] = "egl"
    os.environ["PYOPENGL_PLATFORM"] = "egl"
    import mujoco

    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    renderer = mujoco.Renderer(model, size[1], size[0])
    conn.send("ready")
    while (qpos := conn.recv()) is not None:
        data.qpos[:] = qpos
        mujoco.mj_forward(model, data)
        renderer.update_scene(data, camera=camera)
        conn.send_bytes(renderer.render().tobytes())


class RobosuiteScene:
    def __init__(self, domain: Any, scenario: Any) -> None:
        import multiprocessing

        import pygame

        self.pg = pygame
        self.domain = domain
        self.font = pygame.font.Font(None, 24)
        context = multiprocessing.get_context("spawn")
        self.conn, child = context.Pipe()
        xml = domain.env.model.get_xml()
        self.process = context.Process(
            target=_render_frames, args=(child, xml, FRAME, CAMERA), daemon=True
        )
        self.process.start()
        if not self.conn.poll(60) or self.conn.recv() != "ready":
            self.close()
            raise QlapError(
                "qlap play: MuJoCo could not render offscreen (EGL); install your GPU's EGL "
                "driver or Mesa's libegl1, or use --headless with --input script:FILE"
            )

    def close(self) -> None:
        if self.process.is_alive():
            self.conn.send(None)
            self.process.join(timeout=5)
        if self.process.is_alive():
            self.process.kill()

    def paint(self, surface: Any, world: Any, robot_world: Any | None) -> None:
        pg = self.pg
        qpos = np.array(self.domain.env.sim.data.qpos)
        self.conn.send(qpos)
        image = pg.image.frombuffer(self.conn.recv_bytes(), FRAME, "RGB")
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


class ArmControls:
    """The robosuite arm: end-effector velocity ``[vx, vy, vz]`` (m/s, world frame).

    Seen from robosuite's front camera, the robot faces the person: pushing forward moves the
    hand away from the person (towards the robot's base, −x), right is the robot's left (+y).
    Full deflection is the transport speed bound.
    """

    size = 3

    def __init__(self, speed: float, dt: float = 0.05) -> None:
        self.speed = speed
        self.dt = dt

    @classmethod
    def for_domain(cls, domain: Any) -> ArmControls:
        return cls(domain.task.transport.speed, dt=domain.task.dt)

    def control(self, axes: Axes, world: Any) -> np.ndarray:
        return self.speed * np.array([-axes.forward, axes.right, axes.up])
