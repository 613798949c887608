"""Built-in simulated humans: the paper's expert and people who are not ideal (docs/humans.md)."""

from __future__ import annotations

from qlap_cli.hookspecs import hookimpl
from qlap_cli.humans import FEATURE, FRACTION, HumanModel, Parameter
from qlap_humans import models

_INTENT = Parameter(
    None,
    "the feature the corrections are about (default: the one whose normalised weight differs "
    "most between the ground truth and the initial weights)",
    kind=FEATURE,
)

HUMANS = (
    HumanModel(
        "expert",
        models.expert,
        description="the paper's simulated human: corrects with its weights, says the utterance",
    ),
    HumanModel(
        "noisy",
        models.noisy,
        {
            "sigma": Parameter(
                0.2, "noise size, as a fraction of the domain's control scale", minimum=0.0
            ),
            "smoothness": Parameter(
                0.8, "step-to-step correlation of the noise (0: white)", kind=FRACTION
            ),
        },
        description="the expert's intent, executed with seeded, correlated control noise",
    ),
    HumanModel(
        "late",
        models.late,
        {"delay": Parameter(0.5, "part of each window that passes before it", kind=FRACTION)},
        description="starts each correction late: skips the first part of every window",
    ),
    HumanModel(
        "brief",
        models.brief,
        {"keep": Parameter(0.5, "part of each window the correction lasts", kind=FRACTION)},
        description="ends each correction early: keeps only the first part of every window",
    ),
    HumanModel(
        "inconsistent",
        models.inconsistent,
        {
            "spread": Parameter(
                0.3, "σ of the log-normal factor on each weight, drawn per correction", minimum=0.0
            )
        },
        description="weights drift between corrections: each one sampled around θ*",
    ),
    HumanModel(
        "misleading",
        models.misleading,
        {"intent": _INTENT},
        description="the expert's hands; the words name another feature (seeded)",
        own_words=True,
    ),
    HumanModel(
        "contradicting",
        models.contradicting,
        {"intent": _INTENT},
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
