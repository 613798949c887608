"""The statistics every table reports: exact where the maths gives the number."""

import math

import numpy as np
import pytest
from scipy import stats as scipy_stats

from qlap_cli.sweep import stats


def test_holm_on_known_pvalues():
    # Sorted 0.005, 0.01, 0.03, 0.04 times 4, 3, 2, 1 = 0.02, 0.03, 0.06, 0.04; made
    # non-decreasing: 0.02, 0.03, 0.06, 0.06.
    assert stats.holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert stats.holm([0.5, 0.6]) == [1.0, 1.0]
    adjusted = stats.holm([0.01, math.nan, 0.02])
    assert adjusted[0] == pytest.approx(0.02) and adjusted[2] == pytest.approx(0.02)
    assert math.isnan(adjusted[1])
    assert stats.holm([]) == []


def test_sign_test_is_exact():
    # Six wins of six: 2 · (1/2)^6; five of six: 2 · 7/64; zeros are dropped.
    assert stats.sign_test([-1, -2, -3, -1, -2, -3]) == pytest.approx(0.03125)
    assert stats.sign_test([-1, -1, -1, -1, -1, 1]) == pytest.approx(0.21875)
    assert stats.sign_test([-1, -1, -1, -1, -1, -1, 0, 0]) == pytest.approx(0.03125)
    assert stats.sign_test([0.0, 0.0]) == 1.0


def test_probability_of_improvement_counts_ties_as_half():
    assert stats.probability_of_improvement([1, 2, 3], [2, 2, 2]) == pytest.approx(0.5)
    assert stats.probability_of_improvement([1, 1], [2, 2]) == 1.0
    assert math.isnan(stats.probability_of_improvement([], []))


def test_effective_n_counts_distinct_finite_outcomes():
    assert stats.effective_n([0.3, 0.3, 0.3]) == 1
    assert stats.effective_n([0.3, 0.30000000000000004, math.nan]) == 2


def test_bootstrap_ci_is_scipys_bca_over_distinct_values():
    values = [0.21, 0.25, 0.27, 0.30, 0.33, 0.40]
    expected = scipy_stats.bootstrap(
        (np.array(values),),
        np.mean,
        n_resamples=stats.RESAMPLES,
        rng=np.random.default_rng(stats.SEED),
    ).confidence_interval
    ci = stats.bootstrap_ci(values)
    assert ci == pytest.approx((expected.low, expected.high))
    assert ci[0] < np.mean(values) < ci[1]
    # Copies change nothing: five identical seeds are one outcome.
    assert stats.bootstrap_ci(values * 5) == ci
    assert stats.bootstrap_ci([0.5] * 30) is None
    assert stats.bootstrap_ci(values[:5]) is None  # fewer than six distinct outcomes
    # Rebuilt from the same rows, the same interval to the last digit.
    assert stats.bootstrap_ci(values) == ci


def test_paired_on_a_known_set():
    reference = np.array([0.50, 0.52, 0.47, 0.55, 0.49, 0.51])
    rule = reference - np.array([0.10, 0.12, 0.08, 0.11, 0.09, 0.13])
    result = stats.paired(rule, reference)
    assert result.diff == pytest.approx(-0.105)
    assert (result.n, result.n_effective) == (6, 6)
    assert result.p_improve == 1.0
    assert result.p_value == pytest.approx(0.03125)
    assert result.ci[1] < 0 and result.verdict == "better"
    # Five seeds that are copies of each unit: 30 matched units, the same six outcomes.
    copies = stats.paired(np.repeat(rule, 5), np.repeat(reference, 5))
    assert (copies.n, copies.n_effective) == (30, 6)
    assert copies.ci == result.ci and copies.p_value == result.p_value
    # The reference against the rule is worse by as much.
    back = stats.paired(reference, rule)
    assert back.verdict == "worse" and back.diff == pytest.approx(0.105)
    assert back.p_improve == 0.0


def test_paired_verdicts_within_noise_and_undetermined():
    mixed = stats.paired([1.0, 2.0, 3.0, 4.0, 5.0, 6.0], [2.0, 1.0, 4.0, 3.0, 6.0, 5.0])
    assert mixed.diff == 0.0 and mixed.verdict == "within noise"
    assert mixed.p_value == 1.0 and mixed.p_improve == 0.5
    # Every unit gave the same difference: no spread to judge noise by.
    same = stats.paired([1.0, 2.0, 3.0, 4.0, 5.0, 6.0], [2.0, 3.0, 4.0, 5.0, 6.0, 7.0])
    assert (same.n, same.n_effective, same.ci, same.verdict) == (6, 6, None, "undetermined")
    # Five units, all won: no interval from so few (the sign test's p cannot go below 0.0625).
    few = stats.paired([1.0, 2.0, 3.0, 4.0, 5.0], [2.0, 2.5, 3.5, 5.0, 7.0])
    assert (few.ci, few.verdict, few.p_improve) == (None, "undetermined", 1.0)
    assert few.p_value == pytest.approx(0.0625)
    empty = stats.paired([math.nan], [1.0])
    assert empty.n == 0 and empty.verdict == "undetermined"
    with pytest.raises(ValueError, match="2 rule values against 1"):
        stats.paired([1.0, 2.0], [1.0])


def test_higher_is_better_metrics_flip_the_verdict_not_the_difference():
    reference = [1.0, 1.1, 0.9, 1.2, 1.0, 1.05]
    rule = [2.0, 2.3, 1.8, 2.1, 2.2, 2.15]
    result = stats.paired(rule, reference, lower_is_better=False)
    assert result.diff > 0 and result.verdict == "better" and result.p_improve == 1.0


def test_bimodal_is_the_gap_rule():
    # pHRI in CPC-4 at rate 1: two clumps far apart.
    assert stats.bimodal([-235.0, -220.0, 200.0, 230.0, 239.0])
    assert not stats.bimodal([1.0, 2.0, 3.0, 4.0, 5.0])
    # One outlier is not a second mode; nor are fewer than four distinct outcomes.
    assert not stats.bimodal([1.0, 1.1, 1.2, 1.3, 50.0])
    assert not stats.bimodal([0.0, 0.0, 10.0, 10.0])
    # The gap must beat both clumps' ranges together: the widest, 5 → 8, is not wider than 5 + 2.
    assert not stats.bimodal([0.0, 2.0, 3.0, 5.0, 8.0, 10.0])


def test_a_gap_of_rounding_is_no_second_mode():
    assert not stats.bimodal([0.2866, 0.28660001, 0.2866100, 0.28661001])


def test_within_spread_is_the_pooled_standard_deviation_within_groups():
    # Squares within the groups 0.5 + 0.5, over 4 values − 2 groups.
    assert stats.within_spread([[0.0, 1.0], [4.0, 5.0]]) == pytest.approx(0.5**0.5)
    assert stats.within_spread([[2.0, 2.0], [7.0]]) == 0.0
    assert math.isnan(stats.within_spread([[1.0], [2.0]]))


UTTERANCES = ("a", "b", "c", "d", "e", "f")


def rows_of(method, overrides, values, scenario="C"):
    return [
        {
            "scenario": scenario,
            "method": method,
            "overrides": overrides,
            "human": "expert",
            "utterance": u,
            "seed": seed,
            "status": "ok",
            "nmse": values[i][j],
        }
        for i, u in enumerate(UTTERANCES)
        for j, seed in enumerate((1, 2))
    ]


def test_pairwise_matches_a_shared_setting_and_compares_each_tuned_rate():
    from qlap_cli.sweep import summary

    slow = [[0.5, 0.6]] * 6
    fast = [[0.2, 0.3]] * 6
    ours = [[0.3, 0.35], [0.25, 0.3], [0.4, 0.45], [0.3, 0.32], [0.28, 0.33], [0.36, 0.4]]
    tuned = [
        *rows_of("phri", "learning.lr.phri=0.5", slow),
        *rows_of("phri", "learning.lr.phri=4", fast),
        *rows_of("quicklap", "", ours),
    ]
    table = summary.pairwise(tuned)
    assert table["reference"] == ["phri (learning.lr.phri=0.5)", "phri (learning.lr.phri=4)"]
    nmse = {e["reference"]: e for e in table["entries"] if e["metric"] == "nmse"}
    assert set(nmse) == set(table["reference"])
    assert nmse["phri (learning.lr.phri=0.5)"]["diff"] == pytest.approx(4.04 / 12 - 0.55)
    assert nmse["phri (learning.lr.phri=0.5)"]["verdict"] == "better"
    assert nmse["phri (learning.lr.phri=4)"]["diff"] == pytest.approx(4.04 / 12 - 0.25)
    assert nmse["phri (learning.lr.phri=4)"]["verdict"] == "worse"
    # Sign tests over the six utterances (each averaged over its seeds): 6 of 6 either way.
    # Holm over the two: the smaller p times 2, the larger times 1, made non-decreasing.
    for e in nmse.values():
        assert e["n"] == 12 and e["p_value"] == pytest.approx(0.03125)
        assert e["p_adjusted"] == pytest.approx(0.0625)
    # P(better) over the 11 distinct (rule, reference) pairs: one tie (0.3 against 0.3).
    assert nmse["phri (learning.lr.phri=4)"]["p_improve"] == pytest.approx(0.5 / 11)
    # A --set axis every rule ran: a rule at k=1 is matched with the reference at k=1 only.
    shared = [
        *rows_of("phri", "learning.k=1", slow),
        *rows_of("phri", "learning.k=2", fast),
        *rows_of("quicklap", "learning.k=1", ours),
        *rows_of("quicklap", "learning.k=2", ours),
    ]
    entries = [e for e in summary.pairwise(shared)["entries"] if e["metric"] == "nmse"]
    assert {(e["rule"], e["reference"]) for e in entries} == {
        ("quicklap (learning.k=1)", "phri (learning.k=1)"),
        ("quicklap (learning.k=2)", "phri (learning.k=2)"),
    }
    with pytest.raises(Exception, match="--against masked: not a rule of this sweep"):
        summary.pairwise(shared, "masked")


def width(ci):
    return ci[1] - ci[0]


def test_crossed_ci_counts_each_factor_for_the_spread_it_has():
    utterances = np.array([0.21, 0.25, 0.27, 0.30, 0.33, 0.40])
    # Five seeds that are copies: the interval is the utterances' own.
    copies = np.repeat(utterances[:, None], 5, axis=1)
    alone = stats.bootstrap_ci(utterances)
    crossed = stats.crossed_ci(copies)
    assert crossed == pytest.approx(alone, abs=0.05 * width(alone))
    assert stats.independent_units(copies) == 6
    # Seeds that move the sixth decimal do not make 30 units of evidence either.
    near = copies + np.arange(5)[None, :] * 1e-6
    assert width(stats.crossed_ci(near)) == pytest.approx(width(alone), rel=0.05)
    assert width(stats.bootstrap_ci(near.ravel())) < 0.6 * width(alone)
    # A rule that ignores the words: rows repeat, the seeds are the units.
    seeds = np.array([0.50, 0.52, 0.47, 0.55, 0.49, 0.51, 0.53])
    ignores = np.repeat(seeds[None, :], 6, axis=0)
    assert stats.crossed_ci(ignores) == pytest.approx(
        stats.bootstrap_ci(seeds), abs=0.05 * width(stats.bootstrap_ci(seeds))
    )
    # Five seeds and nothing else: too few units for an interval.
    assert stats.crossed_ci(ignores[:, :5]) is None
    # Noise across seeds on top of the utterances widens the interval.
    noisy = copies + np.random.default_rng(3).normal(0, 0.05, copies.shape)
    assert width(stats.crossed_ci(noisy)) > width(alone)


def test_table_lays_values_out_by_their_labels():
    grid = stats.table([1.0, 2.0, 3.0], ["a", "a", "b"], [1, 2, 1])
    assert grid[0].tolist() == [1.0, 2.0] and grid[1, 0] == 3.0 and math.isnan(grid[1, 1])
    # A missing cell drops its column from the interval rather than biasing it.
    assert stats.crossed_ci(grid) is None


def test_paired_on_a_crossed_table_tests_over_utterances():
    rng = np.random.default_rng(7)
    reference = np.repeat(rng.uniform(0.4, 0.6, 6)[:, None], 5, axis=1)
    rule = reference - 0.1 + rng.normal(0, 1e-6, reference.shape)
    rows = np.repeat(np.arange(6)[:, None], 5, axis=1).ravel()
    cols = np.tile(np.arange(5), 6)
    result = stats.paired(rule.ravel(), reference.ravel(), rows=rows, cols=cols)
    assert (result.n, result.n_effective) == (30, 30)
    # Six utterances of near-copies: the sign test's p is that of six units, not thirty.
    assert result.p_value == pytest.approx(0.03125)
    assert result.diff == pytest.approx(-0.1, abs=1e-5) and result.verdict == "better"
