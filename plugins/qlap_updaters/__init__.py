"""Built-in learning rules: pHRI, masked pHRI, language-only, QuickLAP and baselines."""

from __future__ import annotations

from qlap_cli.api import ATTENTION, FULL, Deferred, Param, Updater, hookimpl

# The ``learning:`` parameters of the rules below (paper Appendix A defaults). Rules that share
# one declare the same Param, so a scenario sets it once for all of them.
ALPHA = Param(
    "alpha", 1.0, low=0.0, positive=True, description="prior precision scale α; lr fallback"
)
K = Param("k", 1.2, low=0.0, positive=True, description="language variance scale k")
EPS_PRIOR = Param(
    "eps_prior",
    1e-6,
    low=0.0,
    positive=True,
    description="ε_prior: precision of a gated-out feature",
)
EPS_VAR = Param("eps_var", 1e-3, low=0.0, positive=True, description="ε_var of the variance")
P = Param("p", 2.0, low=0.0, description="exponent p of the language variance")
CAP = Param("cap", 5.0, low=0.0, description="μ capped at cap·|ΔΦ|")
REFERENCE_EPS = Param(
    "reference_eps",
    1e-4,
    low=0.0,
    positive=True,
    description="the single ε of the authors' confidence term",
)
QUICKLAP_PARAMS = (ALPHA, K, EPS_PRIOR, EPS_VAR, P, CAP)
REFERENCE_PARAMS = (ALPHA, K, P, REFERENCE_EPS)


def _update(name: str) -> Deferred:
    """The update ``name`` of :mod:`qlap_updaters.updates`: numpy loads when a rule first
    updates, so registering the rules costs ``qlap --help`` nothing."""
    return Deferred(f"qlap_updaters.updates:{name}")


UPDATERS = (
    Updater(
        "phri",
        _update("phri"),
        description="physical only: Δθ = lr·ΔΦ (learning.lr.phri)",
        params=(ALPHA,),
    ),
    Updater(
        "masked",
        _update("masked"),
        language=ATTENTION,
        description="pHRI gated by LM_att: Δθ_i = α(r_i+ε_prior)ΔΦ_i (learning.lr.masked "
        "replaces α)",
        params=(ALPHA, EPS_PRIOR),
    ),
    Updater(
        "language-only",
        _update("language_only"),
        language=FULL,
        description="QuickLAP without the physical term: Δθ_i = capped μ_i/(Λ_iσ²_i+1)",
        params=QUICKLAP_PARAMS,
        explain=_update("quicklap_terms"),
    ),
    Updater(
        "quicklap",
        _update("quicklap"),
        language=FULL,
        description="QuickLAP MAP update: Δθ_i = (σ²_iΔΦ_i + capped μ_i)/(Λ_iσ²_i+1)",
        params=QUICKLAP_PARAMS,
        explain=_update("quicklap_terms"),
    ),
    Updater(
        "no-context",
        _update("language_only"),
        language=FULL,
        context=False,
        show_weights=False,
        description="language-only, the interpreter shown neither ΔΦ nor the current weights "
        "(the paper's No-Context baseline)",
        params=QUICKLAP_PARAMS,
    ),
    Updater(
        "quicklap-reference",
        _update("quicklap_reference"),
        language=FULL,
        description="the authors' code: Δθ = r⊙(w_φΔΦ + w_μμ), 0/1 gate, no cap",
        params=REFERENCE_PARAMS,
    ),
    Updater(
        "language-only-reference",
        _update("language_only_reference"),
        language=FULL,
        description="the authors' language-only code: Δθ = r⊙w_μμ, 0/1 gate, no cap",
        uses_dphi=False,
        params=REFERENCE_PARAMS,
    ),
    Updater(
        "no-context-reference",
        _update("language_only_reference"),
        language=FULL,
        context=False,
        description="the authors' no-context code: language-only-reference, the interpreter "
        "shown no ΔΦ but the current weights",
        uses_dphi=False,
        params=REFERENCE_PARAMS,
    ),
    Updater(
        "oracle",
        _update("oracle"),
        description="sets θ to the scenario's ground truth at the first update",
        uses_dphi=False,
    ),
)


@hookimpl
def register_updaters(register):
    for updater in UPDATERS:
        register(updater.name, updater, description=updater.description)
