"""Built-in simulated humans: the paper's expert and people who are not ideal (docs/humans.md)."""

from __future__ import annotations

from qlap_cli.api import HumanModel, Param, hookimpl
from qlap_humans import models


def _fraction(name: str, default: float, description: str) -> Param:
    return Param(name, default, low=0.0, high=1.0, description=description)


HUMANS = (
    HumanModel(
        "expert",
        models.expert,
        description="the paper's simulated human: corrects with its weights, says the utterance",
    ),
    HumanModel(
        "noisy",
        models.noisy,
        (
            Param("sigma", 0.2, low=0.0, description="noise, a fraction of the control scale"),
            _fraction("smoothness", 0.8, "step-to-step correlation of the noise (0: white)"),
        ),
        description="the expert's intent, executed with seeded, correlated control noise",
    ),
    HumanModel(
        "late",
        models.late,
        (_fraction("delay", 0.5, "part of each window that passes before it starts"),),
        description="starts each correction late: skips the first part of every window",
    ),
    HumanModel(
        "brief",
        models.brief,
        (_fraction("keep", 0.5, "part of each window the correction lasts"),),
        description="ends each correction early: keeps only the first part of every window",
    ),
    HumanModel(
        "inconsistent",
        models.inconsistent,
        (Param("spread", 0.3, low=0.0, description="σ of each weight's log-normal factor"),),
        description="weights drift between corrections: each one drawn around θ*",
    ),
    HumanModel(
        "misleading",
        models.misleading,
        description="the expert's hands; the words name another feature (seeded)",
        own_words=True,
    ),
    HumanModel(
        "contradicting",
        models.contradicting,
        description="the expert's hands; the words ask for the opposite of what they do",
        own_words=True,
    ),
    HumanModel(
        "indirect",
        models.indirect,
        description="the expert's hands; high-level words that name no feature",
        own_words=True,
    ),
    HumanModel(
        "silent",
        models.silent,
        description="the expert's hands and no words at all",
        own_words=True,
    ),
)


@hookimpl
def register_humans(register):
    for human in HUMANS:
        register(human.name, human, description=human.description)
