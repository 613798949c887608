"""The seven features of the paper's robosuite table, batched over states, with gradients.

Each is normalised to [0, 1], 1 the desirable end. Clearances rise from 0 to 1 with
``smoothstep(distance / radius)`` (C¹, so the MPC's gradient never jumps). ``B`` are carried-block
centres, ``V`` end-effector velocities and ``Q`` arm joint angles, one row per state.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from qlap_robosuite.config import FEATURES, TABLE_TOP, Disc, FeatureScales, TaskConfig

GREEN, VELOCITY, COLLISION, JOINT, TARGET, ZONE_C, HEIGHT = range(7)
EPS = 1e-4  # smooths |x| at 0 so gradients exist everywhere


@dataclass(frozen=True)
class Layout:
    """The fixed geometry of one episode, after the seed's jitter."""

    red_start: np.ndarray  # (3,) red block centre at rest in Zone A
    block_half: np.ndarray  # (3,) red block half-sizes
    green: np.ndarray  # (3,) green block centre
    green_half: np.ndarray  # (3,)
    zone_a: np.ndarray  # (3,) x, y, radius
    zone_b: np.ndarray
    zone_c: np.ndarray
    carry_z: float  # nominal carried-block centre height (world z)

    @classmethod
    def from_config(cls, cfg: TaskConfig, seed: int) -> Layout:
        """Blocks jittered uniformly by ``cfg.jitter`` from ``numpy.random.default_rng(seed)``."""
        rng = np.random.default_rng(seed)
        red, green = cfg.red_block, cfg.green_block
        dr = rng.uniform(-1, 1, 2) * cfg.jitter.red_block
        dg = rng.uniform(-1, 1, 2) * cfg.jitter.green_block
        return cls(
            red_start=np.array([red.x + dr[0], red.y + dr[1], TABLE_TOP + red.half_z]),
            block_half=np.array([red.half_x, red.half_y, red.half_z]),
            green=np.array([green.x + dg[0], green.y + dg[1], TABLE_TOP + green.half_z]),
            green_half=np.array([green.half_x, green.half_y, green.half_z]),
            zone_a=_disc(cfg.zone_a),
            zone_b=_disc(cfg.zone_b),
            zone_c=_disc(cfg.zone_c),
            carry_z=TABLE_TOP + cfg.transport.height,
        )


def _disc(zone: Disc) -> np.ndarray:
    return np.array([zone.x, zone.y, zone.radius])


def smoothstep(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """3x² − 2x³ on [0, 1] (0 below, 1 above) and its derivative."""
    c = np.clip(x, 0.0, 1.0)
    return c * c * (3 - 2 * c), 6 * c * (1 - c)


class FeatureModel:
    """Features of one layout, in the order a scenario lists them."""

    def __init__(
        self,
        names: Sequence[str],
        layout: Layout,
        scales: FeatureScales,
        *,
        joint_limits: np.ndarray,
    ) -> None:
        self.names = tuple(names)
        self.order = np.array([FEATURES.index(n) for n in self.names])
        self.layout = layout
        self.scales = scales
        self.speed_limit = scales.velocity_cap
        self.lo = np.asarray(joint_limits, dtype=float)[:, 0]
        self.hi = np.asarray(joint_limits, dtype=float)[:, 1]

    def full_weights(self, weights: np.ndarray) -> np.ndarray:
        """Scenario-ordered weights as a 7-vector in canonical order (absent features 0)."""
        w = np.zeros(len(FEATURES))
        w[self.order] = weights
        return w

    def values(self, B: np.ndarray, V: np.ndarray, Q: np.ndarray) -> np.ndarray:
        """Feature rows (states × scenario features)."""
        return self._all(np.atleast_2d(B), np.atleast_2d(V), np.atleast_2d(Q))[0][:, self.order]

    def objective(
        self, B: np.ndarray, V: np.ndarray, Q: np.ndarray, w: np.ndarray
    ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """Σ_states w·φ for canonical weights ``w`` and its gradients by B, V and Q."""
        phi, grads = self._all(B, V, Q)
        gB = sum(w[i] * g for i, g in grads.items() if i not in (VELOCITY, JOINT))
        return float((phi @ w).sum()), gB, w[VELOCITY] * grads[VELOCITY], w[JOINT] * grads[JOINT]

    def _all(self, B: np.ndarray, V: np.ndarray, Q: np.ndarray):
        lay, sc = self.layout, self.scales
        n = len(B)
        phi = np.empty((n, len(FEATURES)))
        grads: dict[int, np.ndarray] = {}

        # Clearance from the green block and Zone C: centre distance in the table plane.
        for i, centre, radius in (
            (GREEN, lay.green[:2], sc.green_radius),
            (ZONE_C, lay.zone_c[:2], sc.zone_c_radius),
        ):
            rel = B[:, :2] - centre
            dist = np.sqrt((rel * rel).sum(1) + EPS * EPS)
            phi[:, i], slope = smoothstep(dist / radius)
            g = np.zeros((n, 3))
            g[:, :2] = (slope / (radius * dist))[:, None] * rel
            grads[i] = g

        # Collision safety: 3-D gap between the carried block's box and the nearest of the
        # table top and the green block's box.
        reach = lay.block_half + lay.green_half
        rel = B - lay.green
        over = np.maximum(np.abs(rel) - reach, 0.0)
        gap_green = np.sqrt((over * over).sum(1) + EPS * EPS) - EPS
        dgreen = np.sign(rel) * over / (gap_green + EPS)[:, None]
        gap_table = B[:, 2] - lay.block_half[2] - TABLE_TOP
        table_nearer = gap_table < gap_green
        gap = np.where(table_nearer, gap_table, gap_green)
        phi[:, COLLISION], slope = smoothstep(gap / sc.collision_margin)
        dgap = np.where(table_nearer[:, None], np.array([0.0, 0.0, 1.0]), dgreen)
        grads[COLLISION] = (slope / sc.collision_margin)[:, None] * dgap

        # Speed of the end effector across the table (climbing is height and collision
        # safety's business), linear up to the velocity cap, above what the command bound
        # allows, so the feature never saturates.
        planar = V * [1.0, 1.0, 0.0]
        speed = np.sqrt((planar * planar).sum(1) + EPS * EPS) - EPS
        phi[:, VELOCITY] = np.minimum(speed / self.speed_limit, 1.0)
        below = (speed < self.speed_limit) / (self.speed_limit * (speed + EPS))
        grads[VELOCITY] = below[:, None] * planar

        # Joint safety: the smallest joint's distance to its nearest limit.
        to_lo, to_hi = Q - self.lo, self.hi - Q
        margin = np.minimum(to_lo, to_hi)
        worst = margin.argmin(1)
        rows = np.arange(n)
        phi[:, JOINT], slope = smoothstep(margin[rows, worst] / sc.joint_margin)
        gq = np.zeros_like(Q)
        sign = np.where(to_lo[rows, worst] <= to_hi[rows, worst], 1.0, -1.0)
        gq[rows, worst] = sign * slope / sc.joint_margin
        grads[JOINT] = gq

        # Progress: the block's table-plane distance to Zone B's centre.
        rel = B[:, :2] - lay.zone_b[:2]
        dist = np.sqrt((rel * rel).sum(1) + EPS * EPS)
        phi[:, TARGET] = np.maximum(1.0 - dist / sc.target_range, 0.0)
        g = np.zeros((n, 3))
        g[:, :2] = -((dist < sc.target_range) / (sc.target_range * dist))[:, None] * rel
        grads[TARGET] = g

        # Height: quadratic fall-off from the nominal transport height.
        dz = (B[:, 2] - lay.carry_z) / sc.height_tolerance
        phi[:, HEIGHT] = np.maximum(1.0 - dz * dz, 0.0)
        g = np.zeros((n, 3))
        g[:, 2] = np.where(np.abs(dz) < 1, -2 * dz / sc.height_tolerance, 0.0)
        grads[HEIGHT] = g
        return phi, grads
