"""A minimal third-party qlap plugin: one learning rule and one language backend."""

import numpy as np

from qlap_cli import hookimpl
from qlap_cli.backends import LanguageBackend, StageResult
from qlap_cli.updaters import Updater


def _signed_step(inputs):
    """Move every weight one unit in the direction of its feature change."""
    return np.sign(inputs.dphi)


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


@hookimpl
def register_llm_backends(register):
    register("everything", EverythingMatters, description="attends every feature")
