"""The six driving features (driving spec §4) and their analytic gradients, batched over states.

Cones, puddles and other cars share one "repeller" term,
``1 - (1 - dist/R) * sigmoid(-k * hs)``, minimised over the repellers of each kind. They are
evaluated together as the columns of one (states x repellers) array. :meth:`FeatureModel.scene`
keeps only the repellers that can affect the states at hand; this changes no value or
gradient, since a dropped repeller gives exactly 1 with zero gradient.

The hot path runs thousands of times per episode on arrays of a few dozen numbers, so it
avoids ``np.where``, fancy indexing and reductions in favour of plain ufuncs and ``dot``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from qlap_driving.world import Obstacle, WorldConfig

OBSTACLE_REPULSION = 0.4
OBSTACLE_SENSITIVITY = 3.0
OBSTACLE_MARGIN = 0.01
CAR_REPULSION = 0.5
CAR_SENSITIVITY = 4.2

KINDS = ("cone_distance", "puddle_distance", "car_distance")

# Rows of the per-repeller parameter table: the sigmoid's argument is
# k·hs / 2 = |dx|·_HALFK - _SHIFT, with hs = (|dx| - hoff) / width; see _row.
_HALFK, _SHIFT, _KINVW, _INVR, _YOFF, _LO, _HI, _ABSY, _SKIP, _KIND, _AHEAD, _BEHIND = range(12)


@dataclass(frozen=True)
class Scene:
    """The repellers near the ego for one evaluation.

    Positions are (states x columns), or just (columns,) when nothing moves; parameters are
    per column. ``gcol`` maps columns to kinds (None: a single kind); ``fidx`` maps kinds
    to feature indices; ``wcol`` is each column's kind weight (gradient scenes only).
    """

    ox: np.ndarray
    oy: np.ndarray
    halfk: np.ndarray
    shift: np.ndarray
    kinvw: np.ndarray
    invr: np.ndarray
    yoff: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    absy: np.ndarray | None
    keep_behind: np.ndarray | None
    starts: np.ndarray
    gcol: np.ndarray | None
    fidx: np.ndarray
    wcol: np.ndarray | float | None

    @property
    def empty(self) -> bool:
        return self.ox.shape[-1] == 0


class FeatureModel:
    """Features of one world layout, in the order a scenario lists them."""

    def __init__(
        self, names: Sequence[str], config: WorldConfig, obstacles: Sequence[Obstacle]
    ) -> None:
        self.names = tuple(names)
        self.d = len(self.names)
        index = {n: i for i, n in enumerate(self.names)}
        self._speed = index.get("speed_desirability")
        self._lane = index.get("lane_alignment")
        self._off = index.get("off_road")
        fid = config.fidelity
        self.speed_limit = config.speed_limit
        self.northward = fid.speed_feature == "northward"
        self.quartic = fid.lane_feature == "quartic"
        self.corners = fid.off_road_feature == "corners"
        road = config.road
        self.medians = np.array(road.lanes, dtype=float)
        self.ones_lanes = np.ones(len(road.lanes))
        self.lane_width = road.lane_width
        self.half_length = config.car_size[0] / 2
        self.half_width = config.car_size[1] / 2
        if self.corners:
            self.right_edge = road.right_limit - road.off_road_buffer
            self.left_edge = road.left_limit + road.off_road_buffer
        else:
            self.right_edge, self.left_edge = road.right_limit, road.left_limit

        # Identical repellers of a kind never change a minimum; dropping them keeps the
        # gradient of a tie on one of them, as the authors' running minimum does.
        unique = list(dict.fromkeys((o.kind, o.x, o.y, o.width, o.height) for o in obstacles))
        self.static_x = np.array([u[1] for u in unique], dtype=float)
        self.static_y = np.array([u[2] for u in unique], dtype=float)
        gap = fid.obstacle_lateral == "gap"
        behind = fid.obstacle_skip_behind
        rows = [
            _row(
                kind=KINDS.index(f"{kind}_distance"),
                width=w,
                offset=h / 2,
                reach=OBSTACLE_REPULSION,
                k=OBSTACLE_SENSITIVITY,
                gap=(w / 2 + OBSTACLE_MARGIN) if gap else None,
                lower=0.0,
                one_sided=behind,
            )
            for kind, _, _, w, h in unique
        ]
        car_len, car_wid = config.car_size
        symmetric = fid.car_feature == "symmetric"
        car = _row(
            kind=2,
            width=car_wid,
            offset=car_len,
            reach=CAR_REPULSION,
            k=CAR_SENSITIVITY,
            gap=car_wid if gap else None,
            lower=-np.inf if symmetric else 0.0,
            one_sided=not symmetric,
        )
        self.n_static = len(rows)
        self.n_cars = len(config.cars)
        table = np.array(rows + [car] * self.n_cars, dtype=float).reshape(-1, 12).T
        self.params = {True: table, False: table[:, : self.n_static]}
        self.kind_feature = np.array([index.get(k, -1) for k in KINDS])
        self.repel_features = self.kind_feature[self.kind_feature >= 0]
        self.col_feature = self.kind_feature[table[_KIND].astype(int)]
        self.col_present = self.col_feature >= 0
        self.col_feature_safe = np.maximum(self.col_feature, 0)
        self.zeros_static = np.zeros(self.n_static)

    def scene(
        self,
        ego_y: float,
        cars: np.ndarray,
        times: np.ndarray,
        reach: float,
        *,
        with_cars: bool,
        weights: np.ndarray | None = None,
    ) -> Scene:
        """The repellers that can matter for ego positions within ``reach`` of ``ego_y``.

        ``times`` (seconds from now, one per evaluated state) moves the other cars at constant
        velocity. With ``weights``, kinds of zero weight are dropped (for gradients only).
        """
        with_cars = with_cars and self.n_cars > 0
        params = self.params[with_cars]
        n = params.shape[1]
        feature = self.col_feature[:n]
        keep = self.col_present[:n]
        if weights is not None:
            keep = keep & (weights.take(self.col_feature_safe[:n]) != 0)
        if with_cars:
            ys = np.concatenate((self.static_y, cars[:, 1]))
            vy = np.concatenate((self.zeros_static, cars[:, 2] * np.sin(cars[:, 3])))
            spread = reach + 1e-9 + np.abs(vy) * float(np.max(np.abs(times)))
        else:
            ys = self.static_y
            spread = reach + 1e-9
        rel = ys - ego_y
        keep = keep & (rel <= params[_AHEAD] + spread) & (rel >= -params[_BEHIND] - spread)
        idx = np.flatnonzero(keep)
        p = params.take(idx, 1)
        if with_cars:
            xs = np.concatenate((self.static_x, cars[:, 0]))
            vx = np.concatenate((self.zeros_static, cars[:, 2] * np.cos(cars[:, 3])))
            t = times[:, None]
            ox = xs.take(idx) + vx.take(idx) * t
            oy = ys.take(idx) + vy.take(idx) * t
        else:
            ox, oy = self.static_x.take(idx), ys.take(idx)
        kinds = p[_KIND]
        if len(idx) == 0 or kinds[0] == kinds[-1]:
            starts = np.zeros(1, dtype=np.intp)
            gcol = None
        else:
            change = kinds[1:] != kinds[:-1]
            starts = np.flatnonzero(np.concatenate(([True], change)))
            gcol = np.concatenate(([0], np.cumsum(change)))
        fidx = feature.take(idx.take(starts)) if len(idx) else starts
        wcol = None
        if weights is not None and len(idx):
            wk = weights.take(fidx)
            wcol = float(wk[0]) if gcol is None else wk.take(gcol)
        absy, skip = p[_ABSY] > 0, p[_SKIP] > 0
        return Scene(
            ox=ox,
            oy=oy,
            halfk=p[_HALFK],
            shift=p[_SHIFT],
            kinvw=p[_KINVW],
            invr=p[_INVR],
            yoff=p[_YOFF],
            lo=p[_LO],
            hi=p[_HI],
            absy=p[_ABSY] if absy.any() else None,
            keep_behind=~skip if skip.any() else None,
            starts=starts,
            gcol=gcol,
            fidx=fidx,
            wcol=wcol,
        )

    def values(
        self, x: np.ndarray, y: np.ndarray, v: np.ndarray, h: np.ndarray, scene: Scene
    ) -> np.ndarray:
        """Feature vectors (states x features) of the states ``(x, y, v, h)``."""
        phi = np.ones((len(x), self.d))
        c, s = np.cos(h), np.sin(h)
        if self._speed is not None:
            phi[:, self._speed] = self._speed_terms(v, c, s)[0]
        if self._lane is not None:
            phi[:, self._lane] = self._lane_terms(x)[0]
        if self._off is not None:
            off = self._off_road_terms(x, c, s)
            if off is not None:
                phi[:, self._off] = off[0]
        if not scene.empty:
            phi[:, scene.fidx] = np.minimum(_repel(x, y, scene, None), 1.0)
        return phi

    def reward_gradient(
        self,
        x: np.ndarray,
        y: np.ndarray,
        v: np.ndarray,
        h: np.ndarray,
        scene: Scene,
        weights: np.ndarray,
        *,
        value: bool = False,
    ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Σ_t weights·φ(S_t) (computed only with ``value``) and its gradient per component.

        Features of zero weight are skipped, and so must be absent from ``scene``.
        """
        total = 0.0
        zero = np.zeros(len(x))
        gx = gy = gv = gh = zero
        c, s = np.cos(h), np.sin(h)
        if self._speed is not None and weights[self._speed] != 0:
            w = weights[self._speed]
            phi, dv, dh = self._speed_terms(v, c, s)
            gv = w * dv
            gh = w * dh
            if value:
                total += w * phi.sum()
        if self._lane is not None and weights[self._lane] != 0:
            w = weights[self._lane]
            phi, dx = self._lane_terms(x)
            gx = w * dx
            if value:
                total += w * phi.sum()
        if self._off is not None and weights[self._off] != 0:
            w = weights[self._off]
            off = self._off_road_terms(x, c, s)
            if off is not None:
                gx = gx + w * off[1]
                gh = gh + w * off[2]
            if value:
                total += w * (len(x) if off is None else off[0].sum())
        if value:
            total += len(x) * float(weights.take(self.repel_features).sum())
        if not scene.empty:
            grads = np.empty((2, len(x)))
            gmin = _repel(x, y, scene, grads)
            gx = gx + grads[0]
            gy = grads[1]
            if value:
                # Repellers outside the scene give exactly 1, counted just above.
                total += float((np.minimum(gmin, 1.0) - 1).sum(axis=0) @ weights.take(scene.fidx))
        return total, gx, gy, gv, gh

    def _speed_terms(self, v, c, s):
        lim = self.speed_limit
        f = v * s if self.northward else v
        phi = f * (2 * lim - f) / (lim * lim)
        slope = (2 / lim) - (2 / (lim * lim)) * f
        if self.northward:
            return phi, slope * s, slope * v * c
        return phi, slope, np.zeros_like(v)

    def _lane_terms(self, x):
        diff = x[:, None] - self.medians
        if self.quartic:
            # Lanes never overlap (checked in world.py), so at most one is within half a width.
            half = self.lane_width / 2
            q = diff * diff * (1 / (half * half))
            inside = (q < 1) * 1.0
            phi = ((1 - q * q) * inside).dot(self.ones_lanes)
            return phi, (diff * q * inside).dot(self.ones_lanes) * (-4 / (half * half))
        nearest = np.abs(diff).argmin(axis=1)
        d = diff[np.arange(len(x)), nearest]
        w2 = self.lane_width**2
        return 1 - d * d / w2, -2 * d / w2

    def _off_road_terms(self, x, c, s):
        """(φ, dφ/dx, dφ/dh), or None while the car is inside the road (φ = 1)."""
        if self.corners:
            # Rotated car box: its extreme corners lie |cos|·L/2 + |sin|·W/2 from the centre.
            ext = np.abs(c) * self.half_length + np.abs(s) * self.half_width
            over_right = x + ext - self.right_edge
            over_left = self.left_edge - x + ext
        else:
            over_right = x - self.right_edge
            over_left = self.left_edge - x
        amt = np.maximum(np.maximum(over_right, over_left), 0.0)
        if not amt.any():
            return None
        inv2 = 1 / self.lane_width**2
        side = (over_right > 0) * 1.0 - (over_left > 0)
        if self.corners:
            # Quadratic up to one lane width, then the tangent line: 2 - 2·amt/lw.
            m = np.minimum(amt, self.lane_width)
            phi = 1 - (m * m + (2 * self.lane_width) * (amt - m)) * inv2
            slope = m * (-2 * inv2)
            dext = np.sign(s) * c * self.half_width - np.sign(c) * s * self.half_length
            return phi, slope * side, slope * dext * (amt > 0)
        phi = 1 - amt * amt * inv2
        slope = amt * (-2 * inv2)
        return phi, slope * side, np.zeros_like(x)


def _row(*, kind, width, offset, reach, k, gap, lower, one_sided) -> tuple[float, ...]:
    """Parameters of one repeller column (rows named at the top of the module).

    ``gap`` is the lateral offset of the authors' hs = (|dx| - gap) / width; None gives the
    paper's hs = |dx|. ``offset`` is subtracted from the longitudinal distance, and
    ``one_sided`` repellers count only ahead of the ego, others by |dy|.
    """
    hoff, invw = (gap, 1 / width) if gap is not None else (0.0, 1.0)
    extent = reach + offset
    return (
        k / 2 * invw,
        k / 2 * invw * hoff,
        k * invw,
        1 / reach,
        offset,
        lower,
        reach,
        0.0 if one_sided else 1.0,
        1.0 if one_sided else 0.0,
        kind,
        extent,
        0.0 if one_sided else extent,
    )


def _repel(x: np.ndarray, y: np.ndarray, sc: Scene, grads: np.ndarray | None) -> np.ndarray:
    """Per-kind minimum of the repeller terms (states x kinds).

    With ``grads`` (2 x states), also writes the x and y gradient of
    Σ_kinds weight·min(1, min term) into it (``sc.wcol`` must be set). As in the authors'
    running minimum, only the minimising repeller of a kind carries gradient.
    """
    rx = sc.ox - x[:, None]
    ry = sc.oy - y[:, None]
    if sc.absy is not None:
        ysign = 1 + sc.absy * (np.sign(ry) - 1)  # -1 for repellers behind, on |dy| columns
        raw = ry * ysign - sc.yoff
    else:
        ysign = None
        raw = ry - sc.yoff
    dist = np.minimum(np.maximum(raw, sc.lo), sc.hi)
    sig = 0.5 - 0.5 * np.tanh(np.abs(rx) * sc.halfk - sc.shift)  # sigmoid(-k·hs)
    amp = 1 - dist * sc.invr
    if sc.keep_behind is not None:
        amp = amp * ((ry >= 0) | sc.keep_behind)  # one-sided repellers skip once passed
    term = 1 - amp * sig
    gmin = np.minimum.reduceat(term, sc.starts, axis=1)
    if grads is None:
        return gmin
    hit = term == (gmin if sc.gcol is None else gmin.take(sc.gcol, 1))
    gate = hit * sc.wcol if sc.gcol is not None else hit * 1.0
    slope = sig * (1 - sig)
    wx = (amp * slope * sc.kinvw * np.sign(rx)) * gate
    wy = (sig * sc.invr) * ((raw >= sc.lo) * (amp > 0)) * gate
    if ysign is not None:
        wy = wy * ysign
    ones = np.ones(rx.shape[1])
    scale = -sc.wcol if sc.gcol is None else -1.0
    grads[0] = wx.dot(ones) * scale
    grads[1] = wy.dot(ones) * scale
    return gmin
