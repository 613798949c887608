"""Receding-horizon MPC on the linear reward (driving spec §5).

The plan is ``H`` controls ``[a_0, w_0, ..., a_{H-1}, w_{H-1}]``; the objective is
``R = Σ_{t=1..H} weights·φ(S_t)`` over the predicted states (other cars at constant velocity).
The authors' optimiser is ``sgd``: from zeros, ``iterations`` steps ``u ← clip(u + lr·∇R)``.
``lbfgs`` runs scipy's bounded L-BFGS-B instead. The 4-state rollout and its adjoint are
plain-float loops over the horizon; the features are batched over states and repellers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from qlap_driving.dynamics import CarState
from qlap_driving.features import FeatureModel, Scene
from qlap_driving.world import PlannerConfig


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

    def scene(self, ego: CarState, cars: np.ndarray, weights: np.ndarray) -> Scene:
        return self.model.scene(
            ego.y, cars, self.times, self.reach(ego.v), with_cars=True, weights=weights
        )

    def objective(
        self, u: Sequence[float], ego: CarState, scene: Scene, weights: np.ndarray
    ) -> tuple[float, list[float]]:
        """R(u) and dR/du for the flat control vector ``u``."""
        return self._evaluate(list(u), ego, scene, weights, value=True)

    def plan(
        self,
        ego: CarState,
        cars: np.ndarray,
        weights: np.ndarray,
        start: Sequence[float] | None = None,
    ) -> np.ndarray:
        """The optimised plan as an (H, 2) array; its first row is the control to apply."""
        cfg = self.config
        scene = self.scene(ego, cars, weights)
        n = 2 * self.horizon
        u = [0.0] * n if start is None else [float(a) for a in start]
        bound = cfg.control_bound
        if cfg.optimizer == "sgd":
            lr = cfg.learning_rate
            for _ in range(cfg.iterations):
                _, g = self._evaluate(u, ego, scene, weights, value=False)
                u = [min(max(a + lr * b, -bound), bound) for a, b in zip(u, g, strict=True)]
            return np.array(u).reshape(self.horizon, 2)

        # Imported here: scipy.optimize costs ~0.6 s to import and the default SGD never needs it.
        from scipy.optimize import minimize

        def negative(z: np.ndarray) -> tuple[float, np.ndarray]:
            r, g = self._evaluate(z.tolist(), ego, scene, weights, value=True)
            return -r, -np.array(g)

        res = minimize(
            negative,
            np.array(u),
            jac=True,
            method="L-BFGS-B",
            bounds=[(-bound, bound)] * n,
            options={"maxiter": cfg.iterations},
        )
        return res.x.reshape(self.horizon, 2)

    def _evaluate(
        self, u: list[float], ego: CarState, scene: Scene, weights: np.ndarray, *, value: bool
    ) -> tuple[float, list[float]]:
        dt, f = self.dt, self.friction
        half_dt2 = 0.5 * dt * dt
        x, y, v, h = ego
        xs, ys, vs, hs = [], [], [], []
        pre = []
        for t in range(self.horizon):
            acc, rate = u[2 * t], u[2 * t + 1]
            c, s = math.cos(h), math.sin(h)
            a_tot = acc - f * v * abs(v)
            d = v * dt + a_tot * half_dt2
            pre.append((c, s, d, v))
            x += c * d
            y += s * d
            v += a_tot * dt
            h += rate * dt
            xs.append(x)
            ys.append(y)
            vs.append(v)
            hs.append(h)
        states = np.array((xs, ys, vs, hs))
        total, gx, gy, gv, gh = self.model.reward_gradient(
            states[0], states[1], states[2], states[3], scene, weights, value=value
        )
        gx, gy, gv, gh = gx.tolist(), gy.tolist(), gv.tolist(), gh.tolist()
        # Adjoint pass: (lx, ly, lv, lh) is dR/dS_{t+1} including everything after it.
        grad = [0.0] * (2 * self.horizon)
        lx = ly = lv = lh = 0.0
        for t in range(self.horizon - 1, -1, -1):
            lx += gx[t]
            ly += gy[t]
            lv += gv[t]
            lh += gh[t]
            c, s, d, v0 = pre[t]
            dd = lx * c + ly * s
            da = dd * half_dt2 + lv * dt
            grad[2 * t] = da
            grad[2 * t + 1] = lh * dt
            lh += d * (ly * c - lx * s)
            lv += dd * dt - da * 2 * f * abs(v0)
        return total, grad
