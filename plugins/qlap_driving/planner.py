"""Receding-horizon MPC on the linear reward (driving spec §5).

The plan is ``H`` controls ``[a_0, w_0, ..., a_{H-1}, w_{H-1}]``; the objective is
``R = Σ_{t=1..H} weights·φ(S_t)`` over the predicted states (other cars at constant velocity).
The authors' optimiser is ``sgd``: from zeros, ``iterations`` steps ``u ← clip(u + lr·∇R)``.
``lbfgs`` runs scipy's bounded L-BFGS-B instead. The rollout, its adjoint and the SGD loop are
compiled (``kernel.py``); each plan first selects the repellers its states can reach.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from qlap_driving import kernel
from qlap_driving.dynamics import CarState
from qlap_driving.features import FeatureModel
from qlap_driving.world import PlannerConfig

#: SGD steps per call of the compiled loop (the default plan takes 10).
SGD_CHUNK = 10_000


@dataclass(frozen=True)
class Scene:
    """The repeller columns one plan can reach, and their positions (states x columns)."""

    columns: np.ndarray
    ox: np.ndarray
    oy: np.ndarray


class Planner:
    def __init__(
        self, model: FeatureModel, config: PlannerConfig, *, dt: float, friction: float
    ) -> None:
        self.model = model
        self.config = config
        self.dt = dt
        self.friction = friction
        self.horizon = config.horizon
        self.times = dt * np.arange(1, config.horizon + 1)

    def reach(self, speed: float) -> float:
        """An upper bound on how far the ego can move within the horizon (controls bounded)."""
        bound, dt, f = self.config.control_bound, self.dt, self.friction
        v, total = abs(speed), 0.0
        for _ in range(self.horizon):
            if f * v * dt >= 1:
                return math.inf
            total += v * dt + 0.5 * (bound + f * v * v) * dt * dt
            v += bound * dt
        return total

    def scene(
        self, ego: CarState, cars: np.ndarray, weights: np.ndarray, reach: float | None = None
    ) -> Scene:
        """The repellers of nonzero weight within ``reach`` (default: what the plan can reach)."""
        reach = self.reach(ego.v) if reach is None else reach
        cols, ox, oy = kernel.scene(
            float(ego.y), cars, self.times, float(reach), weights, True, self.model.tables
        )
        return Scene(cols, ox, oy)

    def objective(
        self, u: Sequence[float], ego: CarState, scene: Scene, weights: np.ndarray
    ) -> tuple[float, np.ndarray]:
        """R(u) and dR/du for the flat control vector ``u``."""
        grad = np.empty(2 * self.horizon)
        total = kernel.objective(
            np.array(u, dtype=float),
            tuple(map(float, ego)),
            self.dt,
            self.friction,
            weights,
            self.model.tables,
            (scene.columns, scene.ox, scene.oy),
            grad,
        )
        return total, grad

    def plan(
        self,
        ego: CarState,
        cars: np.ndarray,
        weights: np.ndarray,
        start: Sequence[float] | None = None,
    ) -> np.ndarray:
        """The optimised plan as an (H, 2) array; its first row is the control to apply."""
        cfg = self.config
        n = 2 * self.horizon
        u = np.zeros(n) if start is None else np.array(start, dtype=float)
        bound = cfg.control_bound
        if cfg.optimizer == "sgd":
            # In chunks: compiled code never sees Ctrl-C, so a long plan returns to Python
            # (which raises KeyboardInterrupt) every SGD_CHUNK steps; each step only reads u.
            for done in range(0, cfg.iterations, SGD_CHUNK):
                kernel.sgd(
                    u,
                    tuple(map(float, ego)),
                    cars,
                    weights,
                    self.dt,
                    self.friction,
                    self.times,
                    float(self.reach(ego.v)),
                    min(SGD_CHUNK, cfg.iterations - done),
                    cfg.learning_rate,
                    bound,
                    self.model.tables,
                )
            return u.reshape(self.horizon, 2)

        # Imported here: scipy.optimize costs ~0.6 s to import and the default SGD never needs it.
        from scipy.optimize import minimize

        scene = self.scene(ego, cars, weights)

        def negative(z: np.ndarray) -> tuple[float, np.ndarray]:
            r, g = self.objective(z, ego, scene, weights)
            return -r, -g

        res = minimize(
            negative,
            u,
            jac=True,
            method="L-BFGS-B",
            bounds=[(-bound, bound)] * n,
            options={"maxiter": cfg.iterations},
        )
        return res.x.reshape(self.horizon, 2)
