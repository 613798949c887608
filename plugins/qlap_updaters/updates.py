"""Each built-in rule's update: what one correction hands a rule (``UpdateInputs``), passed to
the maths of :mod:`qlap_updaters.rules`. Imported when a rule first updates, not when it
registers."""

from __future__ import annotations

import numpy as np

from qlap_cli.api import UpdateInputs
from qlap_updaters import rules


def _map_params(x: UpdateInputs) -> dict[str, float]:
    p = x.params
    return {"alpha": p.alpha, "k": p.k, "eps_prior": p.eps_prior, "eps_var": p.eps_var, "p": p.p}


def phri(x: UpdateInputs) -> np.ndarray:
    return rules.phri(x.dphi, x.params.rate("phri"))


def masked(x: UpdateInputs) -> np.ndarray:
    return rules.masked(x.dphi, x.interpretation.gate, x.params.rate("masked"), x.params.eps_prior)


def language_only(x: UpdateInputs) -> np.ndarray:
    i = x.interpretation
    return rules.language_only(
        i.gate, i.confidence, i.mu, dphi=x.dphi, cap=x.params.cap, **_map_params(x)
    )


def quicklap(x: UpdateInputs) -> np.ndarray:
    i = x.interpretation
    return rules.quicklap(x.dphi, i.gate, i.confidence, i.mu, cap=x.params.cap, **_map_params(x))


def quicklap_terms(x: UpdateInputs) -> dict[str, np.ndarray]:
    """What ``qlap parse`` shows of QuickLAP's step: μ capped, and the weights of ΔΦ and μ."""
    i = x.interpretation
    w_phi, w_mu = rules.fusion_weights(i.gate, i.confidence, **_map_params(x))
    return {"mu_capped": rules.cap_mu(i.mu, x.dphi, x.params.cap), "w_phi": w_phi, "w_mu": w_mu}


def _reference_params(x: UpdateInputs) -> dict[str, float]:
    p = x.params
    return {"alpha": p.alpha, "k": p.k, "eps": p.reference_eps, "p": p.p}


def quicklap_reference(x: UpdateInputs) -> np.ndarray:
    i = x.interpretation
    return rules.quicklap_reference(x.dphi, i.gate, i.confidence, i.mu, **_reference_params(x))


def language_only_reference(x: UpdateInputs) -> np.ndarray:
    i = x.interpretation
    return rules.language_only_reference(i.gate, i.confidence, i.mu, **_reference_params(x))


def oracle(x: UpdateInputs) -> np.ndarray:
    return x.ground_truth - x.theta
