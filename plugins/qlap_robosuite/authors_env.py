"""The authors' two-block table as a robosuite environment (robosuite_spec.md §1–§3).

Rebuilt from the facts of the authors' ``two_block_env`` and ``arm_world`` (not their code):
a 0.91 × 1.5 m table with its top at z = 0.9, a Panda starting at (0, 0.5, 0, −1.5, 0, 2.0,
0.785) rad, the composite controller "BASIC" (OSC_POSE deltas plus the gripper), a 4 cm red
block dropped by robosuite's ``UniformRandomSampler`` around (−0.2, −0.3) with random yaw, a
5 cm green block on a free joint at (0.05, −0.05), and the zone markers as the authors drew
them (10 cm off the zone positions their features use).

Randomness as in their runs: robosuite 1.5.1 draws the robot's initialisation noise and the
samplers from NumPy's global generator, seeded with the episode seed before the environment is
built and reset. :meth:`AuthorsTwoBlock.reset_seeded` replays exactly those draws (two resets'
worth: the one in robosuite's constructor and the authors' own) on NumPy's legacy generator and
restores the global state afterwards; robosuite ≥ 1.5.2 takes the generator as an argument,
1.5.1 reads the global one, so both get the same numbers.
"""

from __future__ import annotations

import logging

import numpy as np


class _Quiet(logging.Filter):
    """Drop robosuite's import-time notices; keep its errors."""

    def filter(self, record: logging.LogRecord) -> bool:
        return record.levelno >= logging.ERROR


logging.getLogger("robosuite_logs").addFilter(_Quiet())

import mujoco  # noqa: E402
from robosuite.controllers import load_composite_controller_config  # noqa: E402
from robosuite.environments.manipulation.manipulation_env import ManipulationEnv  # noqa: E402
from robosuite.models.arenas import TableArena  # noqa: E402
from robosuite.models.objects import BoxObject  # noqa: E402
from robosuite.models.tasks import ManipulationTask  # noqa: E402
from robosuite.utils.mjcf_utils import new_site  # noqa: E402
from robosuite.utils.placement_samplers import (  # noqa: E402
    SequentialCompositeSampler,
    UniformRandomSampler,
)

TABLE_SIZE = (0.91, 1.5, 0.05)
TABLE_OFFSET = np.array((0.0, 0.0, 0.9))
INITIAL_JOINTS = np.array((0.0, 0.5, 0.0, -1.5, 0.0, 2.0, 0.785))
RED_REFERENCE = TABLE_OFFSET + np.array((-0.2, -0.3, 0.02))
GREEN_REFERENCE = TABLE_OFFSET + np.array((0.05, -0.05, 0.025))
# Where the authors drew the zones (visual sites of radius 5 cm): 10 cm off the positions
# their features use (robosuite_spec.md §2, §13.7).
MARKERS = {
    "zone_a_marker": ((-0.2, -0.3, 0.92), (1, 0, 0, 0.3)),
    "zone_b_marker": ((0.2, 0.3, 0.92), (0, 1, 0, 0.3)),
    "zone_c_marker": ((-0.15, 0.25, 0.92), (0, 0, 1, 0.3)),
}


class AuthorsTwoBlock(ManipulationEnv):
    """The authors' ``TwoBlockPickPlace``: reward 0, never done, never a success."""

    def __init__(self, control_freq: int = 20) -> None:
        self.table_full_size = TABLE_SIZE
        self.table_offset = TABLE_OFFSET
        super().__init__(
            robots="Panda",
            gripper_types="default",
            controller_configs=load_composite_controller_config(controller="BASIC"),
            has_renderer=False,
            has_offscreen_renderer=False,
            use_camera_obs=False,
            control_freq=control_freq,
            horizon=10**9,
            ignore_done=True,
            # The authors' runs hard-reset (robosuite's default); a soft reset restores the
            # same model's data (mj_resetData) and is seconds faster per episode.
            hard_reset=False,
        )
        # Nothing reads robosuite's observables: positions come straight from MuJoCo's data
        # (the same arrays the observables copy), which saves their per-substep update.
        for name in list(self._observables):
            self.modify_observable(name, "enabled", False)

    def reward(self, action=None) -> float:
        return 0.0

    def _check_success(self) -> bool:
        return False

    def _load_model(self) -> None:
        super()._load_model()
        robot = self.robots[0]
        robot.robot_model.set_base_xpos(robot.robot_model.base_xpos_offset["table"](TABLE_SIZE[0]))
        robot.init_qpos = INITIAL_JOINTS
        arena = TableArena(table_full_size=TABLE_SIZE, table_offset=TABLE_OFFSET)
        arena.set_origin([0, 0, 0])
        self.red_block = BoxObject(name="red_block", size=[0.02] * 3, rgba=[1, 0, 0, 1])
        self.green_block = BoxObject(name="green_block", size=[0.025] * 3, rgba=[0, 1, 0, 1])
        self.placement_initializer = SequentialCompositeSampler(name="ObjectSampler")
        self.placement_initializer.append_sampler(
            UniformRandomSampler(
                name="RedBlockSampler",
                mujoco_objects=self.red_block,
                x_range=[-0.03, 0.03],
                y_range=[-0.03, 0.03],
                rotation=None,
                ensure_object_boundary_in_range=True,
                ensure_valid_placement=True,
                reference_pos=RED_REFERENCE,
                z_offset=0.1,
            )
        )
        self.placement_initializer.append_sampler(
            UniformRandomSampler(
                name="GreenBlockSampler",
                mujoco_objects=self.green_block,
                x_range=[0.0, 0.0],
                y_range=[0.0, 0.0],
                rotation=None,
                ensure_object_boundary_in_range=False,
                ensure_valid_placement=False,
                reference_pos=GREEN_REFERENCE,
                z_offset=0.0,
            )
        )
        for name, (pos, rgba) in MARKERS.items():
            arena.worldbody.append(new_site(name=name, pos=np.array(pos), rgba=rgba, size=(0.05,)))
        self.model = ManipulationTask(
            mujoco_arena=arena,
            mujoco_robots=[r.robot_model for r in self.robots],
            mujoco_objects=[self.red_block, self.green_block],
        )

    def _setup_references(self) -> None:
        super()._setup_references()
        robot = self.robots[0]
        self.red_body = self.sim.model.body_name2id(self.red_block.root_body)
        self.green_body = self.sim.model.body_name2id(self.green_block.root_body)
        self.eef_site = robot.eef_site_id["right"]
        self.joint_index = np.array(robot._ref_joint_pos_indexes)

    def _reset_internal(self) -> None:
        super()._reset_internal()
        self.robots[0].set_robot_joint_positions(INITIAL_JOINTS)
        for pos, quat, obj in self.placement_initializer.sample().values():
            self.sim.data.set_joint_qpos(obj.joints[0], np.concatenate([pos, quat]))

    def reset_seeded(self, seed: int) -> None:
        """Reset with the draws the authors' run makes after ``np.random.seed(seed)``: the
        constructor's reset, then their own; NumPy's global state is left as it was."""
        saved = np.random.get_state()
        try:
            np.random.seed(seed)
            rng = np.random.mtrand._rand  # the global legacy generator robosuite 1.5.1 uses
            self.rng = rng
            for sampler in self.placement_initializer.samplers.values():
                sampler.rng = rng
            for _ in range(2):
                self.reset()
        finally:
            np.random.set_state(saved)

    @property
    def ee_pos(self) -> np.ndarray:
        return np.array(self.sim.data.site_xpos[self.eef_site])

    @property
    def joint_pos(self) -> np.ndarray:
        return np.array(self.sim.data.qpos[self.joint_index])

    @property
    def red_pos(self) -> np.ndarray:
        return np.array(self.sim.data.body_xpos[self.red_body])

    @property
    def green_pos(self) -> np.ndarray:
        return np.array(self.sim.data.body_xpos[self.green_body])

    @property
    def ee_vel(self) -> np.ndarray:
        """The end effector's true linear velocity (m/s), which the authors' observation
        dictionary never carried (``robot0_eef_vel`` does not exist; they read zeros)."""
        out = np.zeros(6)
        mujoco.mj_objectVelocity(
            self.sim.model._model, self.sim.data._data, mujoco.mjtObj.mjOBJ_SITE, self.eef_site, out, 0
        )
        return out[3:]
