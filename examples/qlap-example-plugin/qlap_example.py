"""A minimal third-party qlap plugin: two learning rules and one language backend."""

import numpy as np

from qlap_cli.api import LanguageBackend, Param, StageResult, Updater, hookimpl, scaled


def _signed_step(inputs):
    """Move every weight one unit in the direction of its feature change."""
    return np.sign(inputs.dphi)


#: QuickLAP's update times ``learning.damping`` (0.5 unless the scenario sets it, at most 1).
DAMPED = scaled(
    "quicklap",
    Param("damping", 0.5, low=0.0, high=1.0, description="fraction of QuickLAP's step"),
    name="damped-quicklap",
    description="QuickLAP's Δθ times learning.damping",
)


class EverythingMatters(LanguageBackend):
    """Attends every feature, half sure, no shift: a baseline for comparing backends."""

    name = "everything"

    def __init__(self, **settings):
        self.settings = settings

    def attend(self, request):
        return StageResult({"gate": [1.0] * len(request.features)}, {"reason": "attends all"})

    def prefer(self, request):
        n = len(request.features)
        return StageResult({"confidence": [0.5] * n, "mu": [0.0] * n})


@hookimpl
def register_updaters(register):
    register("signed-step", Updater("signed-step", _signed_step), description="Δθ = sign(ΔΦ)")
    register(DAMPED.name, DAMPED, description=DAMPED.description)


@hookimpl
def register_llm_backends(register):
    register("everything", EverythingMatters, description="attends every feature")
