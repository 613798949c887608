"""The two-block table as a robosuite environment, and the arm's kinematics for the MPC.

Imported only when a simulation is built. robosuite registers every environment class
globally by name, hence the ``Qlap`` prefix.
"""

from __future__ import annotations

import logging

import numpy as np


class _Quiet(logging.Filter):
    """Drop robosuite's import-time notices ("No private macro file found!", missing optional
    robot models, controller-config INFO lines); keep its errors."""

    def filter(self, record: logging.LogRecord) -> bool:
        return record.levelno >= logging.ERROR


logging.getLogger("robosuite_logs").addFilter(_Quiet())

import mujoco  # noqa: E402
from robosuite.controllers import load_part_controller_config  # noqa: E402
from robosuite.controllers.composite.composite_controller_factory import (  # noqa: E402
    refactor_composite_controller_config,
)
from robosuite.environments.manipulation.manipulation_env import ManipulationEnv  # noqa: E402
from robosuite.models.arenas import TableArena  # noqa: E402
from robosuite.models.objects import BoxObject, CylinderObject  # noqa: E402
from robosuite.models.tasks import ManipulationTask  # noqa: E402

from qlap_robosuite.config import TABLE_HALF, TABLE_TOP, TaskConfig  # noqa: E402
from qlap_robosuite.features import Layout  # noqa: E402

ZONE_THICKNESS = 0.0005
COLOURS = {
    "red": (0.85, 0.1, 0.1, 1.0),
    "green": (0.1, 0.7, 0.2, 1.0),
    "zone_a": (0.95, 0.5, 0.5, 0.5),
    "zone_b": (0.3, 0.75, 0.3, 0.5),
    "zone_c": (0.3, 0.5, 0.95, 0.5),  # the paper's blue region
}


class QlapTwoBlockPickPlace(ManipulationEnv):
    """A Panda, a red block in Zone A to carry to Zone B, a fixed green block on the way and
    Zone C (the paper's blue region) beside the detour. Zones are visual only (no collisions).

    Set :attr:`layout` before :meth:`reset`; the green block and the red block are moved to it.
    """

    def __init__(self, task: TaskConfig, layout: Layout) -> None:
        self.task = task
        self.layout = layout
        self.table_full_size = (2 * TABLE_HALF, 2 * TABLE_HALF, 0.05)
        part = load_part_controller_config(default_controller="OSC_POSITION")
        controller = refactor_composite_controller_config(part, "Panda", ["right"])
        super().__init__(
            robots="Panda",
            controller_configs=controller,
            base_types="default",
            gripper_types="default",
            initialization_noise=None,
            use_camera_obs=False,
            has_renderer=False,
            has_offscreen_renderer=False,
            control_freq=task.control_freq,
            horizon=10**9,
            ignore_done=True,
            hard_reset=False,
        )

    def reward(self, action=None) -> float:
        return 0.0

    def _load_model(self) -> None:
        super()._load_model()
        robot = self.robots[0].robot_model
        robot.set_base_xpos(robot.base_xpos_offset["table"](self.table_full_size[0]))
        arena = TableArena(
            table_full_size=self.table_full_size, table_offset=np.array((0.0, 0.0, TABLE_TOP))
        )
        arena.set_origin([0, 0, 0])
        t, lay = self.task, self.layout
        self.red = BoxObject(
            "red_block", size=list(lay.block_half), rgba=COLOURS["red"], density=300,
            friction=(2.0, 0.005, 0.0001),
        )  # fmt: skip
        self.green = BoxObject(
            "green_block", size=list(lay.green_half), rgba=COLOURS["green"], joints=None
        )
        zones = [
            CylinderObject(
                name, size=[disc.radius, ZONE_THICKNESS], rgba=COLOURS[name], joints=None,
                obj_type="visual",
            )
            for name, disc in (("zone_a", t.zone_a), ("zone_b", t.zone_b), ("zone_c", t.zone_c))
        ]  # fmt: skip
        z = TABLE_TOP + ZONE_THICKNESS
        for obj, d in zip(zones, (t.zone_a, t.zone_b, t.zone_c), strict=True):
            obj.get_obj().set("pos", f"{d.x} {d.y} {z}")
        self.green.get_obj().set("pos", " ".join(map(str, lay.green)))
        self.model = ManipulationTask(
            mujoco_arena=arena,
            mujoco_robots=[r.robot_model for r in self.robots],
            mujoco_objects=[self.red, self.green, *zones],
        )

    def _setup_references(self) -> None:
        super()._setup_references()
        self.red_body = self.sim.model.body_name2id(self.red.root_body)
        self.green_body = self.sim.model.body_name2id(self.green.root_body)

    def _reset_internal(self) -> None:
        super()._reset_internal()
        # A fixed body's pose lives in the model, so the seed's jitter moves it there.
        self.sim.model.body_pos[self.green_body] = self.layout.green
        self.sim.data.set_joint_qpos(self.red.joints[0], np.r_[self.layout.red_start, 1, 0, 0, 0])

    @property
    def block_pos(self) -> np.ndarray:
        return np.array(self.sim.data.body_xpos[self.red_body])

    @property
    def ee_pos(self) -> np.ndarray:
        robot = self.robots[0]
        return np.array(self.sim.data.site_xpos[robot.eef_site_id["right"]])

    @property
    def joint_pos(self) -> np.ndarray:
        return np.array(self.robots[0]._joint_positions)

    @property
    def joint_limits(self) -> np.ndarray:
        return np.array(self.sim.model.jnt_range[self.robots[0]._ref_joint_indexes])


class Kinematics:
    """Joint motion that moves the end effector without turning it (6-D damped least squares
    on the Panda's site Jacobian), computed on a scratch copy of the simulator's data."""

    DAMPING = 0.05

    def __init__(self, env: QlapTwoBlockPickPlace) -> None:
        self.model = env.sim.model._model
        self.data = mujoco.MjData(self.model)
        robot = env.robots[0]
        self.qpos = np.array(robot._ref_joint_pos_indexes)
        self.dofs = np.array(robot._ref_joint_vel_indexes)
        self.site = robot.eef_site_id["right"]

    def dq_dp(self, q: np.ndarray) -> np.ndarray:
        """(7 × 3): joint change per metre of end-effector translation at configuration ``q``."""
        self.data.qpos[self.qpos] = q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        jacp = np.zeros((3, self.model.nv))
        jacr = np.zeros((3, self.model.nv))
        mujoco.mj_jacSite(self.model, self.data, jacp, jacr, self.site)
        J = np.vstack((jacp[:, self.dofs], jacr[:, self.dofs]))
        inverse = J.T @ np.linalg.inv(J @ J.T + self.DAMPING**2 * np.eye(6))
        return inverse[:, :3]
