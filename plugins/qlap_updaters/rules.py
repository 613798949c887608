"""The update rules as pure numpy functions (paper Appendix A; authors' code for the reference).

All arguments are per-feature arrays of the same length; every function returns Δθ.
"""

from __future__ import annotations

import numpy as np


def phri(dphi: np.ndarray, lr: float) -> np.ndarray:
    """Physical-only pHRI step: Δθ = lr · ΔΦ."""
    return lr * np.asarray(dphi, dtype=float)


def masked(dphi: np.ndarray, gate: np.ndarray, lr: float, eps_prior: float) -> np.ndarray:
    """Attention-masked pHRI: Δθ_i = lr (r_i + ε_prior) ΔΦ_i (the prior variance times ΔΦ)."""
    return lr * (np.asarray(gate, dtype=float) + eps_prior) * np.asarray(dphi, dtype=float)


def prior_precision(gate: np.ndarray, alpha: float, eps_prior: float) -> np.ndarray:
    """Λ_i = 1 / (α (r_i + ε_prior)): attended features get a loose prior."""
    return 1.0 / (alpha * (np.asarray(gate, dtype=float) + eps_prior))


def language_variance(confidence: np.ndarray, k: float, eps_var: float, p: float) -> np.ndarray:
    """σ²_i = k² ((1 − m_i) / (ε_var + m_i))^p: confident language has small variance."""
    m = np.asarray(confidence, dtype=float)
    return k**2 * ((1.0 - m) / (eps_var + m)) ** p


def cap_mu(mu: np.ndarray, dphi: np.ndarray, cap: float) -> np.ndarray:
    """μ_i ← sign(μ_i) · min(|μ_i|, cap · |ΔΦ_i|): language may not outrun the correction."""
    mu = np.asarray(mu, dtype=float)
    return np.sign(mu) * np.minimum(np.abs(mu), cap * np.abs(np.asarray(dphi, dtype=float)))


def fusion_weights(
    gate: np.ndarray,
    confidence: np.ndarray,
    *,
    alpha: float,
    k: float,
    eps_prior: float,
    eps_var: float,
    p: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(w_φ, w_μ) of the MAP update: w_φ = σ²/(Λσ² + 1), w_μ = 1/(Λσ² + 1)."""
    lam = prior_precision(gate, alpha, eps_prior)
    var = language_variance(confidence, k, eps_var, p)
    w_mu = 1.0 / (lam * var + 1.0)
    return var * w_mu, w_mu


def quicklap(
    dphi: np.ndarray,
    gate: np.ndarray,
    confidence: np.ndarray,
    mu: np.ndarray,
    *,
    alpha: float,
    k: float,
    eps_prior: float,
    eps_var: float,
    p: float,
    cap: float,
) -> np.ndarray:
    """QuickLAP MAP update: Δθ_i = (σ²_i ΔΦ_i + μ̃_i) / (Λ_i σ²_i + 1), μ̃ the capped shift."""
    w_phi, w_mu = fusion_weights(
        gate, confidence, alpha=alpha, k=k, eps_prior=eps_prior, eps_var=eps_var, p=p
    )
    return w_phi * np.asarray(dphi, dtype=float) + w_mu * cap_mu(mu, dphi, cap)


def language_only(
    gate: np.ndarray,
    confidence: np.ndarray,
    mu: np.ndarray,
    *,
    alpha: float,
    k: float,
    eps_prior: float,
    eps_var: float,
    p: float,
    dphi: np.ndarray,
    cap: float,
) -> np.ndarray:
    """The MAP update without its physical term: Δθ_i = μ̃_i / (Λ_i σ²_i + 1), μ̃ capped at
    cap·|ΔΦ_i| exactly as in :func:`quicklap` (the paper caps every LLM-generated shift)."""
    _, w_mu = fusion_weights(
        gate, confidence, alpha=alpha, k=k, eps_prior=eps_prior, eps_var=eps_var, p=p
    )
    return w_mu * cap_mu(mu, dphi, cap)


def reference_weights(
    confidence: np.ndarray, *, alpha: float, k: float, eps: float, p: float
) -> tuple[np.ndarray, np.ndarray]:
    """The authors' code: β = k²((1−m)/(m+ε))^p, w_φ = αβ/(α+β), w_μ = α/(α+β)."""
    m = np.asarray(confidence, dtype=float)
    beta = k**2 * ((1.0 - m) / (m + eps)) ** p
    return alpha * beta / (alpha + beta), alpha / (alpha + beta)


def quicklap_reference(
    dphi: np.ndarray,
    gate: np.ndarray,
    confidence: np.ndarray,
    mu: np.ndarray,
    *,
    alpha: float,
    k: float,
    eps: float,
    p: float,
) -> np.ndarray:
    """The authors' code: Δθ = r ⊙ (w_φ ΔΦ + w_μ μ), the gate multiplicative, μ uncapped."""
    w_phi, w_mu = reference_weights(confidence, alpha=alpha, k=k, eps=eps, p=p)
    return np.asarray(gate, dtype=float) * (
        w_phi * np.asarray(dphi, dtype=float) + w_mu * np.asarray(mu, dtype=float)
    )


def language_only_reference(
    gate: np.ndarray,
    confidence: np.ndarray,
    mu: np.ndarray,
    *,
    alpha: float,
    k: float,
    eps: float,
    p: float,
) -> np.ndarray:
    """The authors' language-only code: Δθ = r ⊙ w_μ μ, the gate multiplicative, μ uncapped."""
    _, w_mu = reference_weights(confidence, alpha=alpha, k=k, eps=eps, p=p)
    return np.asarray(gate, dtype=float) * w_mu * np.asarray(mu, dtype=float)
