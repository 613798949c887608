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
from robosuite.utils import transform_utils as T  # noqa: E402
from robosuite.utils.control_utils import (  # noqa: E402
    nullspace_torques,
    opspace_matrices,
    orientation_error,
)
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
        self._setup_references_actuators()
        self._constants = None
        self._stale = False

    def _reset_internal(self) -> None:
        super()._reset_internal()
        self.robots[0].set_robot_joint_positions(INITIAL_JOINTS)
        for pos, quat, obj in self.placement_initializer.sample().values():
            self.sim.data.set_joint_qpos(obj.joints[0], np.concatenate([pos, quat]))

    def _pre_action(self, action, policy_step=False) -> None:
        """robosuite's robot control for the one Panda, without the per-substep action-size
        checks and the proprioception history it keeps for observables nobody reads (a third
        of the step's Python time); the controllers and the clipping are robosuite's own."""
        robot = self.robots[0]
        controller = robot.composite_controller
        controller.update_state()
        if policy_step:
            controller.set_goal(action)
        data = self.sim.data
        for part, applied in controller.run_controller(robot._enabled_parts).items():
            index, low, high = self._actuators[part]
            data.ctrl[index] = np.clip(applied, low, high)

    def _setup_references_actuators(self) -> None:
        robot = self.robots[0]
        ranges = self.sim.model.actuator_ctrlrange
        self._actuators = {
            part: (np.array(index), ranges[index, 0], ranges[index, 1])
            for part, index in robot._ref_actuators_indexes_dict.items()
        }

    def fast_step(self, action: np.ndarray) -> None:
        """One control step (25 MuJoCo substeps) exactly as :meth:`step` computes it, without
        robosuite's object machinery: the same OSC_POSE arithmetic (robosuite's own compiled
        kernels and transforms, in the same order) and the same gripper command, written
        straight into MuJoCo. About five times faster; ``tests/robot`` checks it gives the
        same bits as robosuite's ``env.step``."""
        if self._constants is None:
            self._constants = self._controllers()
        c = self._constants
        model, data = self.sim.model._model, self.sim.data._data
        qp, qv, nv = c["qpos"], c["qvel"], model.nv
        jacp, jacr = np.zeros((3, nv)), np.zeros((3, nv))
        base_p, base_r = np.zeros((3, nv)), np.zeros((3, nv))
        full = np.ndarray(shape=(nv, nv), dtype=np.float64, order="C")
        gripper = self.robots[0].gripper["right"]
        gripper.current_action = np.clip(
            gripper.current_action + np.array([-1.0, 1.0]) * gripper.speed * np.sign(action[6:7]),
            -1.0,
            1.0,
        )
        grip_goal = c["grip_scale"](gripper.current_action)
        grip_ctrl = np.clip(c["grip_bias"] + c["grip_weight"] * grip_goal, *c["grip_range"])
        for substep in range(c["substeps"]):
            mujoco.mj_step1(model, data)
            origin_pos = np.array(data.site_xpos[c["base"]])
            origin_ori = np.array(data.site_xmat[c["base"]].reshape([3, 3]))
            if self._stale:
                # robosuite's first substep after a reset reuses what its controller read
                # at the reset (it only re-reads after running once): kept for the same bits.
                arm = self.robots[0].part_controllers["right"]
                ref_pos, ref_ori = np.array(arm.ref_pos), np.array(arm.ref_ori_mat)
                ref_pos_vel, ref_ori_vel = np.array(arm.ref_pos_vel), np.array(arm.ref_ori_vel)
                J_pos, J_ori, J_full = arm.J_pos, arm.J_ori, arm.J_full
                q, qd, M = arm.joint_pos, arm.joint_vel, arm.mass_matrix
                self._stale = False
            else:
                ref_pos = np.array(data.site_xpos[c["eef"]])
                ref_ori = np.array(data.site_xmat[c["eef"]].reshape([3, 3]))
                mujoco.mj_jacSite(model, data, jacp, None, c["eef"])
                mujoco.mj_jacSite(model, data, None, jacr, c["eef"])
                ref_pos_vel = np.dot(jacp, data.qvel)
                ref_ori_vel = np.dot(jacr, data.qvel)
                J_pos, J_ori = jacp[:, qv], jacr[:, qv]
                J_full = np.vstack([J_pos, J_ori])
                q, qd = np.array(data.qpos[qp]), np.array(data.qvel[qv])
                mujoco.mj_fullM(model, full, data.qM)
                M = full[qv, :][:, qv]
            if substep == 0:
                delta = c["arm_scale"](action[:6])
                origin = T.make_pose(origin_pos, origin_ori)
                world = np.eye(4)
                world[:3, 3] = ref_pos
                goal_pos, _ = T.mat2pose(T.pose_in_A_to_pose_in_B(world, T.pose_inv(origin)))
                goal_pos = goal_pos + delta[0:3]
                ee = T.pose_in_A_to_pose_in_B(T.make_pose(ref_pos, ref_ori), T.pose_inv(origin))
                goal_ori = np.dot(T.quat2mat(T.axisangle2quat(delta[3:6])), ee[:3, :3])
            desired_pos = origin_pos + np.dot(origin_ori, goal_pos)
            ori_error = orientation_error(np.dot(origin_ori, goal_ori), ref_ori)
            mujoco.mj_jacSite(model, data, base_p, None, c["base"])
            mujoco.mj_jacSite(model, data, None, base_r, c["base"])
            vel_pos_error = -(ref_pos_vel - np.dot(base_p, data.qvel))
            vel_ori_error = -(ref_ori_vel - np.dot(base_r, data.qvel))
            force = np.multiply(desired_pos - ref_pos, c["kp"][0:3]) + np.multiply(
                vel_pos_error, c["kd"][0:3]
            )
            torque = np.multiply(ori_error, c["kp"][3:6]) + np.multiply(vel_ori_error, c["kd"][3:6])
            _, lambda_pos, lambda_ori, nullspace = opspace_matrices(M, J_full, J_pos, J_ori)
            wrench = np.concatenate([np.dot(lambda_pos, force), np.dot(lambda_ori, torque)])
            torques = np.dot(J_full.T, wrench) + data.qfrc_bias[qv]
            torques += nullspace_torques(M, nullspace, c["initial_joint"], q, qd)
            data.ctrl[c["arm_act"]] = np.clip(torques, *c["arm_range"])
            data.ctrl[c["grip_act"]] = grip_ctrl
            mujoco.mj_step2(model, data)
        self.cur_time += self.control_timestep
        self.timestep += 1

    def _controllers(self) -> dict:
        """The constants :meth:`fast_step` reads from robosuite's controllers (after a reset,
        which sets the OSC's nullspace posture)."""
        robot = self.robots[0]
        arm = robot.part_controllers["right"]
        grip = robot.part_controllers["right_gripper"]
        assert arm.input_type == "delta" and arm.input_ref_frame == "base" and arm.uncoupling
        assert arm._goal_update_mode == "achieved" and arm.interpolator_pos is None
        assert arm.impedance_mode == "fixed" and grip.use_action_scaling
        index, low, high = self._actuators["right"]
        g_index, g_low, g_high = self._actuators["right_gripper"]
        return {
            "substeps": int(self.control_timestep / self.model_timestep),
            "qpos": np.array(arm.qpos_index),
            "qvel": np.array(arm.qvel_index),
            "eef": self.sim.model.site_name2id(arm.ref_name),
            "base": self.sim.model.site_name2id(f"{arm.naming_prefix}{arm.part_name}_center"),
            "arm_scale": arm.scale_action,
            "grip_scale": grip.scale_action,
            "kp": np.array(arm.kp),
            "kd": np.array(arm.kd),
            "initial_joint": np.array(arm.initial_joint),
            "arm_act": index,
            "arm_range": (low, high),
            "grip_act": g_index,
            "grip_range": (g_low, g_high),
            "grip_bias": 0.5 * (grip.actuator_max + grip.actuator_min),
            "grip_weight": 0.5 * (grip.actuator_max - grip.actuator_min),
        }

    def snapshot(self) -> tuple[np.ndarray, np.ndarray]:
        """Everything the next step depends on: MuJoCo's integration state (positions,
        velocities, actuation, solver warm start, time) and the gripper's accumulated command."""
        model, data = self.sim.model._model, self.sim.data._data
        state = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_INTEGRATION))
        mujoco.mj_getState(model, data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
        return state, np.array(self.robots[0].gripper["right"].current_action)

    def restore(self, snapshot: tuple[np.ndarray, np.ndarray]) -> None:
        state, grip = snapshot
        model, data = self.sim.model._model, self.sim.data._data
        mujoco.mj_setState(model, data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(model, data)
        self.robots[0].gripper["right"].current_action = grip.copy()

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
            self._constants = None
            self._stale = not self.robots[0].part_controllers["right"].new_update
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
            self.sim.model._model,
            self.sim.data._data,
            mujoco.mjtObj.mjOBJ_SITE,
            self.eef_site,
            out,
            0,
        )
        return out[3:]
