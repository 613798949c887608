"""The update rules against hand-computed cases, the paper's limits and the MAP condition."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qlap_updaters import rules

PAPER = dict(alpha=1.0, k=1.2, eps_prior=1e-6, eps_var=1e-3, p=2.0)
# k = 1, no epsilons: σ² = ((1 − m)/m)², Λ = 1/(α r), so the numbers come out by hand.
CLEAN = dict(alpha=1.0, k=1.0, eps_prior=0.0, eps_var=0.0, p=2.0)


def test_phri_is_lr_times_dphi():
    np.testing.assert_allclose(rules.phri(np.array([2.0, -1.0]), 0.5), [1.0, -0.5])


def test_masked_gates_the_physical_step():
    out = rules.masked(np.array([2.0, 2.0]), np.array([1.0, 0.0]), lr=1.0, eps_prior=1e-6)
    np.testing.assert_allclose(out, [2.0 * (1 + 1e-6), 2.0e-6])


def test_quicklap_half_confidence_averages_physical_and_language():
    # m = 0.5 → σ² = 1, r = 1 → Λ = 1: Δθ = (1·ΔΦ + μ)/(1 + 1).
    out = rules.quicklap(
        np.array([2.0]), np.array([1.0]), np.array([0.5]), np.array([4.0]), cap=10.0, **CLEAN
    )
    assert out[0] == pytest.approx(3.0)


def test_quicklap_caps_mu_at_cap_times_dphi():
    out = rules.quicklap(
        np.array([2.0]), np.array([1.0]), np.array([0.5]), np.array([9.0]), cap=1.0, **CLEAN
    )
    assert out[0] == pytest.approx((2.0 + 2.0) / 2)
    np.testing.assert_allclose(
        rules.cap_mu(np.array([-9.0, 1.0, 3.0]), np.array([1.0, 4.0, 0.0]), 5.0), [-5.0, 1.0, 0.0]
    )


def test_quicklap_with_paper_parameters_by_hand():
    dphi, r, m, mu = 2.1, 1.0, 0.8, 5.0
    var = 1.2**2 * ((1 - m) / (1e-3 + m)) ** 2
    lam = 1 / (1.0 * (r + 1e-6))
    expected = (var * dphi + min(mu, 5 * dphi)) / (lam * var + 1)
    out = rules.quicklap(
        np.array([dphi]), np.array([r]), np.array([m]), np.array([mu]), cap=5.0, **PAPER
    )
    assert out[0] == pytest.approx(expected, rel=1e-12)
    assert out[0] == pytest.approx(4.76110, abs=1e-5)


def test_full_confidence_gives_the_language_shift():
    out = rules.quicklap(
        np.array([2.0]), np.array([1.0]), np.array([1.0]), np.array([3.0]), cap=5.0, **PAPER
    )
    assert out[0] == pytest.approx(3.0, rel=1e-12)


def test_zero_confidence_gives_the_physical_step():
    out = rules.quicklap(
        np.array([2.0]), np.array([1.0]), np.array([0.0]), np.array([3.0]), cap=5.0, **PAPER
    )
    # σ² = 1.44e6: the shift's weight is ~7e-7, the physical step α(r + ε_prior)ΔΦ ≈ 2.
    assert out[0] == pytest.approx(2.0, rel=1e-5)


def test_zero_attention_and_no_shift_freezes_the_feature():
    out = rules.quicklap(
        np.array([5.0]), np.array([0.0]), np.array([0.3]), np.array([0.0]), cap=5.0, **PAPER
    )
    assert abs(out[0]) <= 1e-6 * 5.0


def test_language_only_has_no_physical_term():
    out = rules.language_only(
        np.array([1.0]), np.array([0.5]), np.array([4.0]), dphi=np.array([2.0]), cap=5.0, **CLEAN
    )
    assert out[0] == pytest.approx(2.0)


def test_language_only_caps_mu_exactly_as_quicklap_does():
    # driving/c, "Steer clear of the cone." with ΔΦ_cone = 0: the mock's μ = 6 at m = 0.9.
    gate, conf, mu = np.array([0.0, 1.0]), np.array([0.2, 0.9]), np.array([0.0, 6.0])
    for dphi, expected_shift in ((np.array([0.0, 0.0]), 0.0), (np.array([0.0, 0.5]), 2.5)):
        lang = rules.language_only(gate, conf, mu, dphi=dphi, cap=5.0, **PAPER)
        full = rules.quicklap(dphi, gate, conf, mu, cap=5.0, **PAPER)
        _, w_mu = rules.fusion_weights(gate, conf, **PAPER)
        np.testing.assert_allclose(lang, w_mu * [0.0, expected_shift], rtol=1e-12)
        # QuickLAP is language-only plus the physical term w_φΔΦ.
        w_phi, _ = rules.fusion_weights(gate, conf, **PAPER)
        np.testing.assert_allclose(full, lang + w_phi * dphi, rtol=1e-12)


def test_language_only_reference_is_the_gated_uncapped_shift():
    # driving_spec §7.4: θ ← θ + g ⊙ w_μ μ; c = 0.8 gives w_μ = 0.9175; μ = 5 uncapped.
    out = rules.language_only_reference(
        np.array([0.0, 1.0]),
        np.array([0.8, 0.8]),
        np.array([5.0, 5.0]),
        alpha=1.0,
        k=1.2,
        eps=1e-4,
        p=2.0,
    )
    assert out[0] == 0.0
    assert out[1] == pytest.approx(5.0 * 0.9175, abs=1e-3)


def test_reference_rule_matches_authors_stub_run():
    # driving_spec §14.2: c = 0.8 on the cone, μ = 5, ΔΦ_cone = 2.5181 → cone weight 1 → 5.7951.
    gate = np.array([0.0, 0.0, 0.0, 1.0])
    conf = np.array([0.5, 0.5, 0.5, 0.8])
    mu = np.array([0.0, 0.0, 0.0, 5.0])
    dphi = np.array([-0.0099, -1.1234, -0.0122, 2.5181])
    out = rules.quicklap_reference(dphi, gate, conf, mu, alpha=1.0, k=1.2, eps=1e-4, p=2.0)
    np.testing.assert_allclose(out[:3], 0.0)
    assert 1.0 + out[3] == pytest.approx(5.7951, abs=1e-4)
    w_phi, w_mu = rules.reference_weights(
        np.array([0.5, 0.7, 0.9]), alpha=1.0, k=1.2, eps=1e-4, p=2.0
    )
    np.testing.assert_allclose(w_phi, [0.590, 0.209, 0.0175], atol=1e-3)
    np.testing.assert_allclose(w_mu, [0.410, 0.791, 0.9825], atol=1e-3)


def test_reference_and_paper_agree_at_full_attention_without_cap():
    conf = np.array([0.2, 0.6, 0.95])
    dphi = np.array([1.0, -2.0, 0.5])
    mu = np.array([0.3, 1.0, -0.2])
    ones = np.ones(3)
    ref = rules.quicklap_reference(dphi, ones, conf, mu, alpha=1.0, k=1.2, eps=1e-3, p=2.0)
    paper = rules.quicklap(
        dphi, ones, conf, mu, alpha=1.0, k=1.2, eps_prior=0.0, eps_var=1e-3, p=2.0, cap=np.inf
    )
    np.testing.assert_allclose(ref, paper, rtol=1e-12)


vectors = st.lists(st.floats(-10, 10), min_size=1, max_size=6)


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_quicklap_is_the_posterior_mode(data):
    d = data.draw(st.integers(1, 6))
    dphi = np.array(data.draw(st.lists(st.floats(-10, 10), min_size=d, max_size=d)))
    gate = np.array(data.draw(st.lists(st.floats(0.01, 1), min_size=d, max_size=d)))
    conf = np.array(data.draw(st.lists(st.floats(0.01, 0.99), min_size=d, max_size=d)))
    mu = np.array(data.draw(st.lists(st.floats(-6, 6), min_size=d, max_size=d)))
    delta = rules.quicklap(dphi, gate, conf, mu, cap=5.0, **PAPER)
    # ∇ log P = ΔΦ − Λ Δθ − (Δθ − μ̃)/σ² vanishes at the MAP step (paper Appendix A, step 2).
    lam = rules.prior_precision(gate, 1.0, 1e-6)
    var = rules.language_variance(conf, 1.2, 1e-3, 2.0)
    grad = dphi - lam * delta - (delta - rules.cap_mu(mu, dphi, 5.0)) / var
    scale = np.abs(dphi) + lam * np.abs(delta) + np.abs(delta - mu) / var + 1.0
    assert np.all(np.abs(grad) <= 1e-9 * scale)
    # The step never exceeds the physical step plus the capped shift.
    bound = 1.0 * (gate + 1e-6) * np.abs(dphi) + np.abs(rules.cap_mu(mu, dphi, 5.0))
    assert np.all(np.abs(delta) <= bound + 1e-12)
