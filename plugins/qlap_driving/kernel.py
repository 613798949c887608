"""The driving domain's hot path as compiled scalar loops: features, the MPC objective, SGD.

An episode evaluates the planner's objective some 5 000 times, each on 5 states and a handful
of repellers: as numpy calls that is almost all call overhead, so these loops are compiled by
numba (``cache=True``: once per machine, then loaded from ``__pycache__``). Without numba they
run as plain Python with the same numbers, only slower.

The formulas are documented where the tables are built (``features.py``: the features and the
repeller columns; ``planner.py``: the rollout and the optimisers). Operations keep the order of
the numpy code they replaced, so results agree to the last bits but for ``tanh`` (libm here,
SIMD in numpy).
"""

from __future__ import annotations

import math

import numpy as np

try:
    from numba import njit
except ImportError:  # pragma: no cover - exercised only where numba is not installed

    def njit(*args, **kwargs):
        return args[0] if args and callable(args[0]) else (lambda f: f)


# Entries of a FeatureModel's ``shape`` vector (feature indices are -1 when absent).
(
    SPEED,
    LANE,
    OFF,
    NORTHWARD,
    QUARTIC,
    CORNERS,
    TWO_LIMIT,
    LIMIT2,
    TWO_OVER_LIMIT,
    TWO_OVER_LIMIT2,
    INV_HALF2,
    LANE_SLOPE,
    LANE_WIDTH2,
    HALF_LENGTH,
    HALF_WIDTH,
    RIGHT_EDGE,
    LEFT_EDGE,
    LANE_WIDTH,
    TWO_LANE_WIDTH,
    OFF_INV2,
    OFF_SLOPE,
    KIND_FEATURES,  # then one entry per kind: cone, puddle, car
) = range(22)
KINDS = 3
SHAPE_SIZE = KIND_FEATURES + KINDS

# Rows of the repeller table, one column per cone, puddle (positions in X, Y) and other car
# (positions from the cars array). The sigmoid's argument is k·hs/2 = |dx|·HALFK - SHIFT.
HALFK, SHIFT, KINVW, INVR, YOFF, LO, HI, ABSY, SKIP, FEATURE, AHEAD, BEHIND, X, Y = range(14)
TABLE_ROWS = 14

NO_WEIGHTS = np.zeros(0)  # for scene(): keep features of any weight
NOW = np.zeros(1)


@njit(cache=True, error_model="numpy")
def scene(ego_y, cars, times, reach, weights, with_cars, model):
    """The repeller columns that can matter within ``reach`` of ``ego_y``, and their positions.

    Returns (columns, ox, oy), ox/oy (states x columns) at ``times`` (other cars at constant
    velocity). Columns of absent features, and unless ``weights`` is empty those of zero
    weight, are left out. A repeller outside the y range gives exactly 1 with zero gradient,
    so leaving it out changes nothing but the time.
    """
    table, n_static = model[2], model[3]
    n = n_static + (cars.shape[0] if with_cars else 0)
    tmax = 0.0
    for t in range(times.shape[0]):
        tmax = max(tmax, abs(times[t]))
    cols = np.empty(n, np.int64)
    start = np.empty((4, n))  # x, y, vx, vy of each kept column
    k = 0
    for j in range(n):
        f = int(table[FEATURE, j])
        if f < 0 or (weights.shape[0] > 0 and weights[f] == 0.0):
            continue
        if j < n_static:
            px, py, ux, uy = table[X, j], table[Y, j], 0.0, 0.0
        else:
            car = cars[j - n_static]
            px, py = car[0], car[1]
            ux, uy = car[2] * math.cos(car[3]), car[2] * math.sin(car[3])
        spread = reach + 1e-9 + abs(uy) * tmax
        rel = py - ego_y
        if rel <= table[AHEAD, j] + spread and rel >= -table[BEHIND, j] - spread:
            cols[k] = j
            start[0, k], start[1, k], start[2, k], start[3, k] = px, py, ux, uy
            k += 1
    ox = np.empty((times.shape[0], k))
    oy = np.empty((times.shape[0], k))
    for t in range(times.shape[0]):
        for c in range(k):
            ox[t, c] = start[0, c] + start[2, c] * times[t]
            oy[t, c] = start[1, c] + start[3, c] * times[t]
    return cols[:k], ox, oy


@njit(cache=True, error_model="numpy")
def values(ego, cars, with_cars, model, out):
    """The feature vector of ``ego`` = (x, y, v, heading) into ``out``, the cars where they are."""
    x, y, v, h = ego
    shape, lanes, table = model[0], model[1], model[2]
    cols, ox, oy = scene(y, cars, NOW, 0.0, NO_WEIGHTS, with_cars, model)
    n = cols.shape[0]
    parts = np.empty((5, n))
    out[:] = 1.0
    c, s = math.cos(h), math.sin(h)
    speed, lane, off = int(shape[SPEED]), int(shape[LANE]), int(shape[OFF])
    if speed >= 0:
        out[speed] = _speed(v, c, s, shape)[0]
    if lane >= 0:
        out[lane] = _lane(x, shape, lanes)[0]
    if off >= 0:
        out[off] = _off_road(x, c, s, shape)[0]
    term = parts[0]
    _terms(x, y, 0, table, cols, ox, oy, term, parts[1], parts[2], parts[3], parts[4])
    for j in range(n):
        f = int(table[FEATURE, cols[j]])
        out[f] = min(out[f], term[j])


@njit(cache=True, error_model="numpy")
def nearest(x, y, xs, ys):
    """The distance from (x, y) to the nearest of the points (xs, ys), inf if there is none."""
    best = math.inf
    for j in range(xs.shape[0]):
        best = min(best, math.hypot(xs[j] - x, ys[j] - y))
    return best


@njit(cache=True, error_model="numpy")
def objective(u, ego, dt, friction, weights, model, scene, grad):
    """R(u) = Σ_t weights·φ(S_t) over the states predicted from ``ego``, dR/du into ``grad``.

    ``u`` is ``[a_0, w_0, ..., a_{H-1}, w_{H-1}]``; ``scene`` is what :func:`scene` returned
    for these weights (features of zero weight absent).
    """
    work, runs = _workspace(u.shape[0] // 2, model[2], scene[0])
    return _objective(u, ego, dt, friction, weights, model, scene, work, runs, grad)


@njit(cache=True, error_model="numpy")
def sgd(u, ego, cars, weights, dt, friction, times, reach, iterations, rate, bound, model):
    """``iterations`` steps u ← clip(u + rate·∇R, ±bound) in place, on the scene of the
    repellers within ``reach`` of the ego."""
    near = scene(ego[1], cars, times, reach, weights, True, model)
    work, runs = _workspace(u.shape[0] // 2, model[2], near[0])
    grad = np.empty(u.shape[0])
    for _ in range(iterations):
        _objective(u, ego, dt, friction, weights, model, near, work, runs, grad)
        for i in range(u.shape[0]):
            u[i] = min(max(u[i] + rate * grad[i], -bound), bound)


# Rows of an objective's scratch array: the predicted states, the rollout's (cos, sin, step
# length, speed) per step, the state gradients (length horizon), then per repeller column
# the term and its parts, and per run of one feature's columns its minimum and deficit.
XS, YS, VS, HS, CS, SS, DS, V0S, GX, GY, GV, GH = range(12)
TERM, SIG, AMP, RAW, YSIGN, LEAST, DEFICIT = range(12, 19)


@njit(cache=True, error_model="numpy")
def _workspace(horizon, table, cols):
    """Scratch for :func:`_objective`, and the runs of one feature's columns in ``cols``:
    ``runs[0, j]`` the run of column j (``runs[0, n]`` how many runs), ``runs[1, r]`` the
    first column of run r (``runs[1, count]`` = n)."""
    n = cols.shape[0]
    runs = np.empty((2, n + 1), np.int64)
    count = 0
    for j in range(n):
        if j == 0 or table[FEATURE, cols[j]] != table[FEATURE, cols[j - 1]]:
            runs[1, count] = j
            count += 1
        runs[0, j] = count - 1
    runs[1, count] = n
    runs[0, n] = count
    return np.empty((DEFICIT + 1, max(horizon, n))), runs


@njit(cache=True, error_model="numpy")
def _objective(u, ego, dt, friction, weights, model, scene, work, runs, grad):
    """The rollout, R and its gradient, then the adjoint pass: (lx, ly, lv, lh) is
    dR/dS_{t+1} including everything after it."""
    horizon = u.shape[0] // 2
    half_dt2 = 0.5 * dt * dt
    x, y, v, h = ego
    for t in range(horizon):
        acc, rate = u[2 * t], u[2 * t + 1]
        c, s = math.cos(h), math.sin(h)
        a_tot = acc - friction * v * abs(v)
        d = v * dt + a_tot * half_dt2
        work[CS, t], work[SS, t], work[DS, t], work[V0S, t] = c, s, d, v
        x += c * d
        y += s * d
        v += a_tot * dt
        h += rate * dt
        work[XS, t], work[YS, t], work[VS, t], work[HS, t] = x, y, v, h
    total = _reward_gradient(horizon, weights, model, scene, work, runs)
    lx = ly = lv = lh = 0.0
    for t in range(horizon - 1, -1, -1):
        lx += work[GX, t]
        ly += work[GY, t]
        lv += work[GV, t]
        lh += work[GH, t]
        c, s, d, v0 = work[CS, t], work[SS, t], work[DS, t], work[V0S, t]
        dd = lx * c + ly * s
        da = dd * half_dt2 + lv * dt
        grad[2 * t] = da
        grad[2 * t + 1] = lh * dt
        lh += d * (ly * c - lx * s)
        lv += dd * dt - da * 2 * friction * abs(v0)
    return total


@njit(cache=True, error_model="numpy")
def _reward_gradient(n_states, weights, model, scene, work, runs):
    """Σ_t weights·φ(S_t) of the states in ``work``, and its gradient per state component.

    ``scene`` holds each repeller feature's columns in one run (cones, puddles, cars). As in
    the authors' running minimum, only the minimising repeller of a feature carries gradient
    (each of them on an exact tie).
    """
    shape, lanes, table = model[0], model[1], model[2]
    cols, ox, oy = scene
    x, y, v, h = work[XS], work[YS], work[VS], work[HS]
    gx, gy, gv, gh = work[GX], work[GY], work[GV], work[GH]
    speed, lane, off = int(shape[SPEED]), int(shape[LANE]), int(shape[OFF])
    w_speed = weights[speed] if speed >= 0 else 0.0
    w_lane = weights[lane] if lane >= 0 else 0.0
    w_off = weights[off] if off >= 0 else 0.0
    sum_speed = sum_lane = sum_off = 0.0
    for t in range(n_states):
        gx[t] = gy[t] = gv[t] = gh[t] = 0.0
        c, s = math.cos(h[t]), math.sin(h[t])
        if w_speed != 0.0:
            phi, dv, dh = _speed(v[t], c, s, shape)
            gv[t] = w_speed * dv
            gh[t] = w_speed * dh
            sum_speed += phi
        if w_lane != 0.0:
            phi, dx = _lane(x[t], shape, lanes)
            gx[t] = w_lane * dx
            sum_lane += phi
        if w_off != 0.0:
            phi, dx, dh = _off_road(x[t], c, s, shape)
            gx[t] = gx[t] + w_off * dx
            gh[t] = gh[t] + w_off * dh
            sum_off += phi
    total = 0.0
    if w_speed != 0.0:
        total += w_speed * sum_speed
    if w_lane != 0.0:
        total += w_lane * sum_lane
    if w_off != 0.0:
        total += w_off * sum_off
    # Each repeller feature is 1 per state, less what the repellers in ``cols`` take away.
    repel = 0.0
    for kind in range(KINDS):
        f = int(shape[KIND_FEATURES + kind])
        if f >= 0:
            repel += weights[f]
    total += n_states * repel
    n = cols.shape[0]
    if n == 0:
        return total
    term, sig, amp, raw, ysign = work[TERM], work[SIG], work[AMP], work[RAW], work[YSIGN]
    least, deficit = work[LEAST], work[DEFICIT]
    group, starts, count = runs[0], runs[1], runs[0, n]
    deficit[:count] = 0.0
    for t in range(n_states):
        _terms(x[t], y[t], t, table, cols, ox, oy, term, sig, amp, raw, ysign)
        for r in range(count):
            m = term[starts[r]]
            for j in range(starts[r] + 1, starts[r + 1]):
                m = min(m, term[j])
            least[r] = m
            deficit[r] += min(m, 1.0) - 1
        sx = sy = 0.0
        for j in range(n):
            if term[j] != least[group[j]]:
                continue
            col = cols[j]
            w = weights[int(table[FEATURE, col])]
            slope = sig[j] * (1 - sig[j])
            sx += (amp[j] * slope * table[KINVW, col] * _sign(ox[t, j] - x[t])) * w
            live = 1.0 if (raw[j] >= table[LO, col] and amp[j] > 0) else 0.0
            sy += ((sig[j] * table[INVR, col]) * live * w) * ysign[j]
        gx[t] = gx[t] + sx * -1.0
        gy[t] = sy * -1.0
    taken = 0.0
    for r in range(count):
        taken += deficit[r] * weights[int(table[FEATURE, cols[starts[r]]])]
    return total + taken


@njit(cache=True, error_model="numpy")
def _sign(a):
    return 1.0 if a > 0 else (-1.0 if a < 0 else 0.0)


@njit(cache=True, error_model="numpy")
def _speed(v, c, s, shape):
    """(φ, dφ/dv, dφ/dh) of ``1 − ((f − L)/L)²``, f the speed or its northward part."""
    northward = shape[NORTHWARD] > 0
    f = v * s if northward else v
    phi = f * (shape[TWO_LIMIT] - f) / shape[LIMIT2]
    slope = shape[TWO_OVER_LIMIT] - shape[TWO_OVER_LIMIT2] * f
    if northward:
        return phi, slope * s, slope * v * c
    return phi, slope, 0.0


@njit(cache=True, error_model="numpy")
def _lane(x, shape, lanes):
    """(φ, dφ/dx): quartic within half a lane of a median, or quadratic of the nearest one."""
    if shape[QUARTIC] > 0:
        phi = slope = 0.0
        for m in lanes:
            diff = x - m
            q = diff * diff * shape[INV_HALF2]
            inside = 1.0 if q < 1 else 0.0
            phi += (1 - q * q) * inside
            slope += diff * q * inside
        return phi, slope * shape[LANE_SLOPE]
    d = x - lanes[0]
    for m in lanes[1:]:
        if abs(x - m) < abs(d):
            d = x - m
    return 1 - d * d / shape[LANE_WIDTH2], -2 * d / shape[LANE_WIDTH2]


@njit(cache=True, error_model="numpy")
def _off_road(x, c, s, shape):
    """(φ, dφ/dx, dφ/dh): 1 inside the edges, the car box's corners or its centre tested."""
    corners = shape[CORNERS] > 0
    if corners:
        # Rotated car box: its extreme corners lie |cos|·L/2 + |sin|·W/2 from the centre.
        ext = abs(c) * shape[HALF_LENGTH] + abs(s) * shape[HALF_WIDTH]
        over_right = x + ext - shape[RIGHT_EDGE]
        over_left = shape[LEFT_EDGE] - x + ext
    else:
        over_right = x - shape[RIGHT_EDGE]
        over_left = shape[LEFT_EDGE] - x
    amt = max(max(over_right, over_left), 0.0)
    if amt == 0.0:
        return 1.0, 0.0, 0.0
    side = (1.0 if over_right > 0 else 0.0) - (1.0 if over_left > 0 else 0.0)
    if corners:
        # Quadratic up to one lane width, then the tangent line: 2 - 2·amt/lw.
        m = min(amt, shape[LANE_WIDTH])
        phi = 1 - (m * m + shape[TWO_LANE_WIDTH] * (amt - m)) * shape[OFF_INV2]
        slope = m * shape[OFF_SLOPE]
        dext = _sign(s) * c * shape[HALF_WIDTH] - _sign(c) * s * shape[HALF_LENGTH]
        return phi, slope * side, slope * dext
    return 1 - amt * amt * shape[OFF_INV2], amt * shape[OFF_SLOPE] * side, 0.0


@njit(cache=True, error_model="numpy")
def _terms(x, y, t, table, cols, ox, oy, term, sig, amp, raw, ysign):
    """Per column, for state ``t``: the repeller term ``1 - amp·sigmoid(-k·hs)`` and its parts."""
    for j in range(cols.shape[0]):
        col = cols[j]
        rx = ox[t, j] - x
        ry = oy[t, j] - y
        if table[ABSY, col] > 0:
            ysign[j] = 1 + (_sign(ry) - 1)  # -1 for repellers behind: |dy|
            raw[j] = ry * ysign[j] - table[YOFF, col]
        else:
            ysign[j] = 1.0
            raw[j] = ry - table[YOFF, col]
        dist = min(max(raw[j], table[LO, col]), table[HI, col])
        sig[j] = 0.5 - 0.5 * math.tanh(abs(rx) * table[HALFK, col] - table[SHIFT, col])
        a = 1 - dist * table[INVR, col]
        if table[SKIP, col] > 0 and not ry >= 0:
            a = a * 0.0  # one-sided repellers stop counting once the ego's centre passes
        amp[j] = a
        term[j] = 1 - a * sig[j]
