"""The authors' seven features, end-effector model and MPC (robosuite_spec.md §5, §7, §8).

Pure numpy, rebuilt from the facts of the authors' ``arm_feature_utils``, ``mpc_arm_planner``
and ``arm_planner`` (TensorFlow there; the same functions here, differentiated by hand).
Feature order: green_clearance, velocity, collision, joints, block_to_zone, zone_c_clearance,
height_maintain. Every feature uses the end effector ``p`` except block_to_zone (the red block).

Two versions of each feature, as in their code: :func:`features` is the NumPy path their
learner sums into ΔΦ; :func:`plan` optimises the TensorFlow path, which differs only in
collision (a sigmoid instead of the piecewise exponential) and freezes the joints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ZONE_A = np.array((-0.3, -0.3, 0.97))
ZONE_B = np.array((0.1, 0.3, 0.97))  # the target
ZONE_C = np.array((-0.25, 0.15, 0.97))
TRANSPORT_HEIGHT = 1.02
TARGET_SPEED = 0.3
COLLISION_THRESHOLD = 0.1
# Their hard-coded "approximate" Panda limits, not the simulator's.
JOINT_LOW = np.array((-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973))
JOINT_HIGH = np.array((2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973))
DT = 0.05
PLANNER_DAMPING = 0.8  # the planner's model
COUNTERFACTUAL_DAMPING = 0.5  # the model function's default, which the counterfactual uses


def joint_safety(q: np.ndarray) -> float:
    """1 − mean_j exp(−5·m_j), m_j the joint's normalised distance to its nearer limit."""
    span = JOINT_HIGH - JOINT_LOW
    margin = np.minimum((q - JOINT_LOW) / span, (JOINT_HIGH - q) / span)
    return float(1.0 - np.mean(np.exp(-5.0 * margin)))


def features(
    p: np.ndarray, v: np.ndarray, q: np.ndarray, red: np.ndarray, green: np.ndarray
) -> np.ndarray:
    """The seven per-step features of one state (the learner's path), as the authors'
    float32 array, returned in float64."""
    d_green = float(np.linalg.norm(p - green))
    collision = 1.0 if d_green >= COLLISION_THRESHOLD else np.exp(-10.0 * (0.1 - d_green))
    phi = (
        1.0 - np.exp(-3.0 * np.linalg.norm(p[:2] - green[:2])),
        np.exp(-2.0 * abs(np.linalg.norm(v) - TARGET_SPEED)),
        collision,
        joint_safety(q),
        np.exp(-3.0 * np.linalg.norm(red[:2] - ZONE_B[:2])),
        1.0 - np.exp(-3.0 * np.linalg.norm(p - ZONE_C)),
        np.exp(-5.0 * abs(p[2] - TRANSPORT_HEIGHT)),
    )
    return np.array(phi, dtype=np.float32).astype(float)


def model_step(
    p: np.ndarray, v: np.ndarray, u: np.ndarray, damping: float
) -> tuple[np.ndarray, np.ndarray]:
    """Their end-effector model: a = damping·(u − v); v' = v + a·dt; p' = p + v'·dt, with the
    OSC action ``u`` (units of ±1) read as a velocity."""
    v_next = v + damping * (u - v) * DT
    return p + v_next * DT, v_next


@dataclass(frozen=True)
class Rollout:
    """The planner's linear model over the horizon: V = cv·v0 + Mv·U, P = p0 + cp·v0 + Mp·U
    (rows t = 1..H, per axis)."""

    cv: np.ndarray  # (H,)
    cp: np.ndarray  # (H,)
    Mv: np.ndarray  # (H, H)
    Mp: np.ndarray  # (H, H)

    @classmethod
    def build(cls, horizon: int, damping: float = PLANNER_DAMPING) -> Rollout:
        a = damping * DT
        t = np.arange(1, horizon + 1)
        cv = (1 - a) ** t
        lag = t[:, None] - t[None, :]
        Mv = np.where(lag >= 0, a * (1 - a) ** np.maximum(lag, 0), 0.0)
        # p_t = p0 + dt·Σ_{j≤t} v_j
        cp = DT * np.cumsum(cv)
        Mp = DT * np.cumsum(Mv, axis=0)
        return cls(cv, cp, Mv, Mp)


def _unit(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row norms and unit rows; a zero row has no gradient (TensorFlow's norm gives NaN)."""
    n = np.sqrt(np.sum(x * x, axis=1))
    with np.errstate(invalid="ignore", divide="ignore"):
        return n, x / n[:, None]


def objective(
    U: np.ndarray,
    model: Rollout,
    theta: np.ndarray,
    p0: np.ndarray,
    v0: np.ndarray,
    red0: np.ndarray,
    green: np.ndarray,
    q: np.ndarray,
) -> tuple[float, np.ndarray]:
    """Σ_t θ·φ(x_t) over the horizon (the TensorFlow path) and its gradient in U (H × 3)."""
    V = model.cv[:, None] * v0 + model.Mv @ U
    P = p0 + model.cp[:, None] * v0 + model.Mp @ U
    offset = red0 - p0  # the block rides at the grasp offset of the planning state
    w = theta
    gP = np.zeros_like(P)
    gV = np.zeros_like(V)
    # green_clearance: 1 − exp(−3·d_xy)
    dg, ug = _unit(P[:, :2] - green[:2])
    e = np.exp(-3.0 * dg)
    total = w[0] * np.sum(1.0 - e)
    gP[:, :2] += (w[0] * 3.0 * e)[:, None] * ug
    # velocity: exp(−2·|‖v‖ − 0.3|)
    s, us = _unit(V)
    e = np.exp(-2.0 * np.abs(s - TARGET_SPEED))
    total += w[1] * np.sum(e)
    gV += (w[1] * e * -2.0 * np.sign(s - TARGET_SPEED))[:, None] * us
    # collision: sigmoid(10·(d − 0.1)), d 3-D to the green block's centre
    dc, uc = _unit(P - green)
    sg = 1.0 / (1.0 + np.exp(-10.0 * (dc - COLLISION_THRESHOLD)))
    total += w[2] * np.sum(sg)
    gP += (w[2] * 10.0 * sg * (1 - sg))[:, None] * uc
    # joints: frozen at the planning state over the horizon
    total += w[3] * len(P) * (1.0 - np.mean(np.exp(-5.0 * _margins(q))))
    # block_to_zone: exp(−3·d_xy(red, B)), red = p + offset
    db, ub = _unit(P[:, :2] + offset[:2] - ZONE_B[:2])
    e = np.exp(-3.0 * db)
    total += w[4] * np.sum(e)
    gP[:, :2] += (w[4] * -3.0 * e)[:, None] * ub
    # zone_c_clearance: 1 − exp(−3·d), 3-D
    dz, uz = _unit(P - ZONE_C)
    e = np.exp(-3.0 * dz)
    total += w[5] * np.sum(1.0 - e)
    gP += (w[5] * 3.0 * e)[:, None] * uz
    # height_maintain: exp(−5·|z − 1.02|)
    e = np.exp(-5.0 * np.abs(P[:, 2] - TRANSPORT_HEIGHT))
    total += w[6] * np.sum(e)
    gP[:, 2] += w[6] * e * -5.0 * np.sign(P[:, 2] - TRANSPORT_HEIGHT)
    grad = model.Mp.T @ gP + model.Mv.T @ gV
    return float(total), grad


def _margins(q: np.ndarray) -> np.ndarray:
    span = JOINT_HIGH - JOINT_LOW
    return np.minimum((q - JOINT_LOW) / span, (JOINT_HIGH - q) / span)


@dataclass(frozen=True)
class PlannerSettings:
    """Their MPC: horizon 8, 15 plain gradient-ascent steps of 0.05 from a uniform(±0.02)
    random start, clipped to the role's per-axis bound after every step."""

    horizon: int = 8
    iterations: int = 15
    learning_rate: float = 0.05
    start_noise: float = 0.02


def plan(
    settings: PlannerSettings,
    model: Rollout,
    theta: np.ndarray,
    start: np.ndarray,
    bound: float,
    p0: np.ndarray,
    v0: np.ndarray,
    red0: np.ndarray,
    green: np.ndarray,
    q: np.ndarray,
) -> np.ndarray:
    """The optimised control sequence (H × 3) from ``start``; stops before a step whose
    gradient is NaN (a state exactly at a feature's centre), as their planner does."""
    U = np.clip(start, -np.inf, np.inf)
    theta = np.asarray(theta, dtype=float)
    for _ in range(settings.iterations):
        with np.errstate(invalid="ignore"):
            _, grad = objective(U, model, theta, p0, v0, red0, green, q)
        if np.isnan(grad).any():
            break
        U = np.clip(U + settings.learning_rate * grad, -bound, bound)
    return U
