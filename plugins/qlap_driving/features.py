"""The six driving features (driving spec §4) as the tables the compiled kernel reads.

speed ``f·(2L − f)/L²`` of the speed or its northward part f; lane alignment, quartic within
half a lane of a median (or the paper's quadratic of the nearest one); off road, from the car
box's rotated corners (or its centre), quadratic up to one lane width beyond the edges, then
linear. Cones, puddles and other cars share one "repeller" term,
``1 - (1 - dist/R) * sigmoid(-k * hs)``, minimised over the repellers of each kind: one column
of parameters per repeller (:func:`_row`). The loops themselves are in ``kernel.py``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from qlap_driving import kernel
from qlap_driving.dynamics import CarState
from qlap_driving.world import Obstacle, WorldConfig

OBSTACLE_REPULSION = 0.4
OBSTACLE_SENSITIVITY = 3.0
OBSTACLE_MARGIN = 0.01
CAR_REPULSION = 0.5
CAR_SENSITIVITY = 4.2

KINDS = ("cone_distance", "puddle_distance", "car_distance")


class FeatureModel:
    """Features of one world layout, in the order a scenario lists them.

    ``shape`` holds the non-repeller features' settings (entries named in ``kernel.py``),
    ``table`` one column per cone or puddle, then one per other car.
    """

    def __init__(
        self, names: Sequence[str], config: WorldConfig, obstacles: Sequence[Obstacle]
    ) -> None:
        self.names = tuple(names)
        self.d = len(self.names)
        index = {n: i for i, n in enumerate(self.names)}
        fid = config.fidelity
        road = config.road
        lim, lw = config.speed_limit, road.lane_width
        half = lw / 2
        corners = fid.off_road_feature == "corners"
        buffer = road.off_road_buffer if corners else 0.0
        shape = np.full(kernel.SHAPE_SIZE, -1.0)
        shape[kernel.SPEED] = index.get("speed_desirability", -1)
        shape[kernel.LANE] = index.get("lane_alignment", -1)
        shape[kernel.OFF] = index.get("off_road", -1)
        shape[kernel.NORTHWARD] = fid.speed_feature == "northward"
        shape[kernel.QUARTIC] = fid.lane_feature == "quartic"
        shape[kernel.CORNERS] = corners
        shape[kernel.TWO_LIMIT] = 2 * lim
        shape[kernel.LIMIT2] = lim * lim
        shape[kernel.TWO_OVER_LIMIT] = 2 / lim
        shape[kernel.TWO_OVER_LIMIT2] = 2 / (lim * lim)
        shape[kernel.INV_HALF2] = 1 / (half * half)
        shape[kernel.LANE_SLOPE] = -4 / (half * half)
        shape[kernel.LANE_WIDTH2] = lw**2
        shape[kernel.HALF_LENGTH] = config.car_size[0] / 2
        shape[kernel.HALF_WIDTH] = config.car_size[1] / 2
        shape[kernel.RIGHT_EDGE] = road.right_limit - buffer
        shape[kernel.LEFT_EDGE] = road.left_limit + buffer
        shape[kernel.LANE_WIDTH] = lw
        shape[kernel.TWO_LANE_WIDTH] = 2 * lw
        shape[kernel.OFF_INV2] = 1 / lw**2
        shape[kernel.OFF_SLOPE] = -2 * (1 / lw**2)
        for i, kind in enumerate(KINDS):
            shape[kernel.KIND_FEATURES + i] = index.get(kind, -1)
        self.shape = shape
        self.lanes = np.array(road.lanes, dtype=float)

        # Identical repellers of a kind never change a minimum; dropping them keeps the
        # gradient of a tie on one of them, as the authors' running minimum does.
        unique = list(dict.fromkeys((o.kind, o.x, o.y, o.width, o.height) for o in obstacles))
        self.static_x = np.array([u[1] for u in unique], dtype=float)
        self.static_y = np.array([u[2] for u in unique], dtype=float)
        gap = fid.obstacle_lateral == "gap"
        behind = fid.obstacle_skip_behind
        rows = [
            _row(
                feature=index.get(f"{kind}_distance", -1),
                x=x,
                y=y,
                width=w,
                offset=h / 2,
                reach=OBSTACLE_REPULSION,
                k=OBSTACLE_SENSITIVITY,
                gap=(w / 2 + OBSTACLE_MARGIN) if gap else None,
                lower=0.0,
                one_sided=behind,
            )
            for kind, x, y, w, h in unique
        ]
        car_len, car_wid = config.car_size
        symmetric = fid.car_feature == "symmetric"
        car = _row(
            feature=index.get("car_distance", -1),
            x=np.nan,  # cars move: their positions come from the world's cars array
            y=np.nan,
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
        columns = np.array(rows + [car] * self.n_cars, dtype=float)
        self.table = np.ascontiguousarray(columns.reshape(-1, kernel.TABLE_ROWS).T)
        self.tables = (self.shape, self.lanes, self.table, self.n_static)  # the kernel's ``model``

    def values(self, ego: CarState, cars: np.ndarray, *, with_cars: bool) -> np.ndarray:
        """The feature vector of ``ego``, the other cars (rows ``[x, y, v, heading]``) as given."""
        out = np.empty(self.d)
        kernel.values(tuple(map(float, ego)), cars, with_cars, self.tables, out)
        return out


def _row(*, feature, x, y, width, offset, reach, k, gap, lower, one_sided) -> tuple[float, ...]:
    """One repeller column (rows named in ``kernel.py``), for the feature at index ``feature``.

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
        feature,
        extent,
        0.0 if one_sided else extent,
        x,
        y,
    )
