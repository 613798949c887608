"""How sure a table is: intervals, effective n, paired comparisons and their verdicts.

Pure functions, numbers in and numbers out; the sweep's tables (:mod:`qlap_cli.sweep.summary`)
call them and docs/statistics.md explains them for a reader of those tables.

* A *unit* is one outcome a table averages: an episode's NMSE, say. Two units with the very
  same float are one outcome seen twice (a rule that ignores the words is reported under every
  utterance; in a layout the seed does not change, every seed replays the same episode), so
  every interval and test here runs over the *distinct* units, and says how many there were
  (:func:`effective_n`).
* Intervals are scipy's bias-corrected and accelerated bootstrap of the mean, with a fixed
  generator so a table rebuilt from the same rows is the same to the last digit: over
  independent units (:func:`bootstrap_ci`), or over a crossed utterances × seeds table,
  resampling its rows and columns independently (:func:`crossed_ci`), so seeds that copy
  each other add no width.
* A paired comparison (:func:`paired`) takes the two rules' outcomes on matched units (same
  scenario, utterance, seed, person and setting), and gives the mean difference, its interval,
  the probability of improvement (rliable's definition), the sign test's p-value, and a
  verdict read from the interval. :func:`holm` adjusts the p-values of the pairs a table shows.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: Two-sided coverage of every interval.
CONFIDENCE = 0.95
#: Bootstrap resamples, drawn from a generator seeded with :data:`SEED`: half scipy's default
#: of 9999, since a sweep's summary draws hundreds of intervals (the README's driving grid
#: about 600); across generator seeds the BCa endpoints then move by 1–2 % of the interval's
#: width, about as much as at 9999.
RESAMPLES = 4999
SEED = 20260101
#: Resamples held in memory at once: bounds memory at BATCH × units floats for big grids.
BATCH = 500

#: The fewest distinct units an interval is drawn from. Below six, even a clean sweep of wins
#: cannot reach p < 0.05 on the two-sided sign test (2 · 2⁻⁵ = 0.0625), and a bootstrap of so
#: few values covers far less than it claims.
MIN_UNITS = 6

BETTER, WORSE, NOISE, UNDETERMINED = "better", "worse", "within noise", "undetermined"


def distinct(values: Sequence[float]) -> np.ndarray:
    """The distinct finite values among ``values``, in the order first seen."""
    arr = np.asarray(values, dtype=float)
    arr = arr[np.isfinite(arr)]
    return np.asarray(list(dict.fromkeys(arr.tolist())), dtype=float)


def effective_n(values: Sequence[float]) -> int:
    """How many distinct outcomes ``values`` holds: copies count once."""
    return int(distinct(values).size)


def bootstrap_ci(values: Sequence[float]) -> tuple[float, float] | None:
    """The 95 % BCa bootstrap interval of the mean of ``values`` (copies counted once), or
    ``None`` with fewer than :data:`MIN_UNITS` distinct values.

    Where BCa is undefined (its acceleration divides by zero on some two-valued samples) the
    percentile interval of the same resamples is used.
    """
    return _bootstrap(distinct(values))


def _bootstrap(units: np.ndarray) -> tuple[float, float] | None:
    """The interval of the mean of ``units`` as they are (each one independent evidence), or
    ``None`` when there are fewer than :data:`MIN_UNITS` or they do not vary."""
    from scipy import stats

    if units.size < MIN_UNITS or np.unique(units).size < 2:
        return None
    for method in ("BCa", "percentile"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = stats.bootstrap(
                (units,),
                np.mean,
                confidence_level=CONFIDENCE,
                n_resamples=RESAMPLES,
                batch=BATCH,
                method=method,
                rng=np.random.default_rng(SEED),
            )
        low, high = (float(x) for x in result.confidence_interval)
        if math.isfinite(low) and math.isfinite(high):
            return low, high
    return None


def table(values: Sequence[float], rows: Sequence[object], cols: Sequence[object]) -> np.ndarray:
    """``values`` laid out as a rows × columns table (utterances × seeds, say) by their
    ``rows`` and ``cols`` labels; a cell no value fills is NaN, a label given twice keeps the
    last value."""
    row_index = {r: i for i, r in enumerate(dict.fromkeys(rows))}
    col_index = {c: j for j, c in enumerate(dict.fromkeys(cols))}
    out = np.full((len(row_index), len(col_index)), np.nan)
    for v, r, c in zip(values, rows, cols, strict=True):
        out[row_index[r], col_index[c]] = v
    return out


def independent_units(grid: np.ndarray) -> int:
    """How many independent units a rows × columns table of outcomes holds: its distinct
    rows or its distinct columns, whichever are more (seeds that repeat each other add
    nothing to six utterances; utterances a rule ignores add nothing to its seeds)."""
    rows = {tuple(r) for r in grid.tolist()}
    cols = {tuple(c) for c in grid.T.tolist()}
    return max(len(rows), len(cols))


def crossed_ci(grid: np.ndarray) -> tuple[float, float] | None:
    """The 95 % BCa interval of the mean of a rows × columns table of outcomes (utterances ×
    seeds), resampling rows and columns independently: the two-way ("pigeonhole") bootstrap
    for a crossed design, through :func:`scipy.stats.bootstrap` on the row and column
    indices. Seeds that are copies of each other add no width, and neither do utterances a
    rule ignores; each factor contributes the spread it has.

    Rows or columns with a missing cell are left out; ``None`` with fewer than
    :data:`MIN_UNITS` independent units (:func:`independent_units`) or no spread.
    """
    from scipy import stats

    m = np.asarray(grid, dtype=float)
    m = m[:, np.all(np.isfinite(m), axis=0)] if m.size else m
    m = m[np.all(np.isfinite(m), axis=1)] if m.size else m
    if m.size == 0 or independent_units(m) < MIN_UNITS or np.unique(m).size < 2:
        return None
    if 1 in m.shape:  # one utterance or one seed: the other factor's distinct outcomes
        return _bootstrap(distinct(m.ravel()))

    def mean_of(r: np.ndarray, c: np.ndarray, axis: int = -1) -> np.ndarray:
        return m[r[..., :, None], c[..., None, :]].mean(axis=(-2, -1))

    indices = (np.arange(m.shape[0]), np.arange(m.shape[1]))
    for method in ("BCa", "percentile"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = stats.bootstrap(
                indices,
                mean_of,
                vectorized=True,
                confidence_level=CONFIDENCE,
                n_resamples=RESAMPLES,
                batch=max(1, 5_000_000 // m.size),
                method=method,
                rng=np.random.default_rng(SEED),
            )
        low, high = (float(x) for x in result.confidence_interval)
        if math.isfinite(low) and math.isfinite(high):
            return low, high
    return None


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm's step-down adjustment of ``pvalues`` (family-wise error across all of them): the
    i-th smallest p is multiplied by (m − i + 1), made non-decreasing, capped at 1. NaN stays
    NaN and does not count towards m."""
    p = np.asarray(pvalues, dtype=float)
    out = np.full(p.shape, np.nan)
    finite = np.flatnonzero(np.isfinite(p))
    m = finite.size
    if m == 0:
        return out.tolist()
    order = finite[np.argsort(p[finite], kind="stable")]
    scaled = p[order] * (m - np.arange(m))
    out[order] = np.minimum(np.maximum.accumulate(scaled), 1.0)
    return out.tolist()


def sign_test(differences: Sequence[float]) -> float:
    """Two-sided exact sign test that positive and negative ``differences`` are equally likely
    (zeros dropped; 1.0 when every difference is zero)."""
    from scipy import stats

    d = np.asarray(differences, dtype=float)
    positive, negative = int(np.sum(d > 0)), int(np.sum(d < 0))
    if positive + negative == 0:
        return 1.0
    return float(stats.binomtest(positive, positive + negative, 0.5).pvalue)


def probability_of_improvement(rule: Sequence[float], reference: Sequence[float]) -> float:
    """P(rule better than reference) + ½·P(tie) over matched pairs, lower being better
    (rliable's probability of improvement, on paired units)."""
    x = np.asarray(rule, dtype=float)
    y = np.asarray(reference, dtype=float)
    if x.size == 0:
        return math.nan
    return float(np.mean((x < y) + 0.5 * (x == y)))


def verdict(ci: tuple[float, float] | None) -> str:
    """``better`` when the whole interval of (rule − reference) is below 0 (lower is better),
    ``worse`` when it is above, ``within noise`` when it holds 0, ``undetermined`` without one
    (fewer than :data:`MIN_UNITS` distinct units, or every one gave the same difference)."""
    if ci is None:
        return UNDETERMINED
    low, high = ci
    if high < 0:
        return BETTER
    if low > 0:
        return WORSE
    return NOISE


@dataclass(frozen=True)
class Paired:
    """A rule against a reference on matched units (lower is better; ``diff`` = rule −
    reference). ``n`` counts matched units, ``n_effective`` the distinct (rule, reference)
    pairs among them, over which every other number is computed."""

    diff: float
    ci: tuple[float, float] | None
    n: int
    n_effective: int
    p_improve: float
    p_value: float
    verdict: str

    def as_dict(self) -> dict[str, object]:
        return {
            "diff": self.diff,
            "ci": None if self.ci is None else list(self.ci),
            "n": self.n,
            "n_effective": self.n_effective,
            "p_improve": self.p_improve,
            "p_value": self.p_value,
            "verdict": self.verdict,
        }


def paired(
    rule: Sequence[float],
    reference: Sequence[float],
    *,
    lower_is_better: bool = True,
    rows: Sequence[object] | None = None,
    cols: Sequence[object] | None = None,
) -> Paired:
    """Compare ``rule`` with ``reference``, matched unit by unit (the two sequences are
    aligned; pairs with a non-finite side are dropped).

    Without ``rows`` and ``cols`` every distinct pair is an independent unit (a pair that
    repeats another exactly is one outcome seen twice). With them, the units are a crossed
    table, ``rows`` (utterances) × ``cols`` (seeds): the interval is the two-way bootstrap
    (:func:`crossed_ci`) and the sign test runs over the row means (each utterance averaged
    over its seeds), or over the column means when the rows do not differ (a pair of rules
    that ignore the words). With ``lower_is_better`` false the metric is negated first, so
    ``better`` still means better (``diff`` keeps the metric's own sign).
    """
    x = np.asarray(rule, dtype=float)
    y = np.asarray(reference, dtype=float)
    if x.shape != y.shape:
        raise ValueError(f"paired: {x.size} rule values against {y.size} reference values")
    keep = np.isfinite(x) & np.isfinite(y)
    x, y = x[keep], y[keep]
    pairs = list(dict.fromkeys(zip(x.tolist(), y.tolist(), strict=True)))
    ux = np.array([p[0] for p in pairs], dtype=float)
    uy = np.array([p[1] for p in pairs], dtype=float)
    sign = 1.0 if lower_is_better else -1.0
    if not pairs:
        return Paired(math.nan, None, 0, 0, math.nan, math.nan, UNDETERMINED)
    if rows is None or cols is None:
        d = ux - uy
        diff, ci, p_value = float(np.mean(d)), _bootstrap(d), sign_test(d)
    else:
        r = [v for v, k in zip(rows, keep, strict=True) if k]
        c = [v for v, k in zip(cols, keep, strict=True) if k]
        grid = table(x - y, r, c)
        diff, ci = float(np.nanmean(grid)), crossed_ci(grid)
        row_means, col_means = np.nanmean(grid, axis=1), np.nanmean(grid, axis=0)
        distinct_rows = len({tuple(v) for v in grid.tolist()})
        p_value = sign_test(row_means if distinct_rows > 1 else col_means)
    oriented = None if ci is None else tuple(sorted((sign * ci[0], sign * ci[1])))
    return Paired(
        diff=diff,
        ci=ci,
        n=int(x.size),
        n_effective=len(pairs),
        p_improve=probability_of_improvement(sign * ux, sign * uy),
        p_value=p_value,
        verdict=verdict(oriented),
    )


def within_spread(groups: Sequence[Sequence[float]]) -> float:
    """The pooled standard deviation within ``groups`` (one group per utterance holding its
    seeds' outcomes: how much the seeds move the outcome), √(Σ within-group squares /
    (values − groups)); NaN when no group has two values."""
    arrays = [np.asarray(g, dtype=float) for g in groups]
    arrays = [a[np.isfinite(a)] for a in arrays]
    arrays = [a for a in arrays if a.size]
    dof = sum(a.size for a in arrays) - len(arrays)
    if dof < 1:
        return math.nan
    return math.sqrt(sum(float(np.sum((a - a.mean()) ** 2)) for a in arrays) / dof)


#: A gap narrower than this share of the largest magnitude is no second mode (seeds that move
#: only the sixth decimal make clumps of rounding, not of behaviour).
MATERIAL_GAP = 0.1


def bimodal(values: Sequence[float]) -> bool:
    """Whether ``values`` fall into two separate clumps (the gap rule): sorted, their distinct
    values split at the widest gap into two groups of at least two each, and that gap is wider
    than both groups' ranges together and than :data:`MATERIAL_GAP` of the largest |value|."""
    v = np.sort(distinct(values))
    if v.size < 4:
        return False
    gaps = np.diff(v)
    cut = int(np.argmax(gaps)) + 1
    low, high = v[:cut], v[cut:]
    if low.size < 2 or high.size < 2:
        return False
    gap = gaps[cut - 1]
    return bool(
        gap > (low[-1] - low[0]) + (high[-1] - high[0]) and gap > MATERIAL_GAP * np.max(np.abs(v))
    )
