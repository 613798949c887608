"""The transport MPC: velocity commands for a damped second-order end-effector model.

State ``x = [p, v]`` (6-D), control ``u`` a desired Cartesian velocity. One control step::

    v' = v + damping * (u - v)
    p' = p + dt * v'

The model is linear, so over a horizon of ``H`` steps the predicted positions and velocities
are ``P = p0 + cp v0 + Mp U`` and ``V = cv v0 + Mv U`` with fixed (H × H) matrices: the
objective Σ_t θ·φ(x_t) and its gradient (``Mpᵀ ∂R/∂P + Mvᵀ ∂R/∂V``) take a few array
operations per evaluation, with no loop over states or obstacles. A spectral projected
gradient ascent maximises it with every command's speed within the bound, warm-started from
the previous plan shifted by one step. (scipy's L-BFGS-B does as well per iteration, but its
BLAS threads made it ten times slower whenever the two cores were shared.)
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from qlap_robosuite.features import FeatureModel


class EEModel:
    """The end-effector model and its horizon matrices."""

    def __init__(self, dt: float, damping: float, horizon: int) -> None:
        self.dt = dt
        self.damping = damping
        a = 1.0 - damping
        t = np.arange(horizon)
        lag = t[:, None] - t[None, :]
        self.Mv = np.where(lag >= 0, damping * a ** np.maximum(lag, 0), 0.0)
        self.cv = a ** (t + 1.0)
        self.Mp = dt * np.cumsum(self.Mv, axis=0)
        self.cp = dt * np.cumsum(self.cv)

    def step(self, p: np.ndarray, v: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        v = v + self.damping * (np.asarray(u, dtype=float) - v)
        return p + self.dt * v, v

    def rollout(
        self, p0: np.ndarray, v0: np.ndarray, U: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Predicted positions and velocities (H × 3) after each of the controls ``U``."""
        P = p0 + self.cp[:, None] * v0 + self.Mp @ U
        V = self.cv[:, None] * v0 + self.Mv @ U
        return P, V


class Planner:
    """Maximises Σ_{t=1..H} θ·φ(x_t) over the controls, for one feature model."""

    def __init__(self, model: EEModel, horizon: int, iterations: int, speed: float) -> None:
        self.model = model
        self.horizon = horizon
        self.iterations = iterations
        self.speed = speed

    def plan(
        self,
        features: FeatureModel,
        weights: np.ndarray,
        p0: np.ndarray,
        v0: np.ndarray,
        q0: np.ndarray,
        dq_dp: np.ndarray,
        offset: np.ndarray,
        start: np.ndarray | None = None,
    ) -> np.ndarray:
        """The plan (H × 3); its first row is the command to apply now.

        Joints follow the end effector through the linearisation ``q = q0 + dq_dp (p − p0)``
        and the carried block sits at ``p + offset``.
        """
        w = features.full_weights(np.asarray(weights, dtype=float))
        m = self.model
        H = self.horizon

        def objective(z: np.ndarray) -> tuple[float, np.ndarray]:
            U = z.reshape(H, 3)
            P, V = m.rollout(p0, v0, U)
            Q = q0 + (P - p0) @ dq_dp.T
            total, gB, gV, gQ = features.objective(P + offset, V, Q, w)
            gP = gB + gQ @ dq_dp
            return total, (m.Mp.T @ gP + m.Mv.T @ gV).ravel()

        x0 = np.zeros(3 * H) if start is None else np.asarray(start, dtype=float).ravel()
        return ascend(objective, x0, self.speed, self.iterations).reshape(H, 3)


def limit_speeds(z: np.ndarray, bound: float) -> np.ndarray:
    """Each 3-D command of the flattened plan ``z`` scaled down to speed ``bound`` at most.

    A bound on the speed, not on each axis: a per-axis box would let diagonal motion run √2
    times faster, and a velocity reward would then bend every path towards the diagonals.
    """
    U = z.reshape(-1, 3)
    speed = np.sqrt((U * U).sum(1))
    scale = np.minimum(1.0, bound / np.maximum(speed, 1e-12))
    return (U * scale[:, None]).ravel()


def ascend(
    objective: Callable[[np.ndarray], tuple[float, np.ndarray]],
    x0: np.ndarray,
    bound: float,
    iterations: int,
) -> np.ndarray:
    """Maximise ``objective`` (value, gradient) over plans whose commands have speed at most
    ``bound``, from ``x0``.

    Spectral projected gradient: Barzilai-Borwein step lengths with an Armijo backtrack along
    the projected direction. Deterministic, at most ``iterations`` gradient steps.
    """
    x = limit_speeds(x0, bound)
    f, g = objective(x)
    step = bound / max(float(np.abs(g).max()), 1e-12)
    for _ in range(iterations):
        while True:
            trial = limit_speeds(x + step * g, bound)
            move = trial - x
            if not move.any():
                return x
            f_new, g_new = objective(trial)
            if f_new >= f + 1e-4 * float(g @ move):
                break
            step *= 0.5
            if step * float(np.abs(g).max()) < 1e-9:
                return x
        # Curvature along the move: a concave objective gives s·y < 0.
        curvature = float(move @ (g_new - g))
        step = float(move @ move) / -curvature if curvature < 0 else 2 * step
        x, f, g = trial, f_new, g_new
        if np.abs(move).max() < 1e-6 * bound:
            break
    return x
