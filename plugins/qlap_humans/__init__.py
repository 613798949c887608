"""Built-in simulated humans: the paper's expert and people who are not ideal (docs/humans.md)."""

from __future__ import annotations

from qlap_cli.api import Deferred, HumanModel, Param, hookimpl


def _model(name: str) -> Deferred:
    """The factory ``name`` of :mod:`qlap_humans.models`: numpy loads when an episode first
    builds the person, so registering the people costs ``qlap --help`` nothing."""
    return Deferred(f"qlap_humans.models:{name}")


def _fraction(name: str, default: float, description: str) -> Param:
    return Param(name, default, low=0.0, high=1.0, description=description)


HUMANS = (
    HumanModel(
        "expert",
        _model("expert"),
        description="the paper's simulated human: corrects with its weights, says the utterance",
    ),
    HumanModel(
        "noisy",
        _model("noisy"),
        (
            Param("sigma", 0.2, low=0.0, description="noise, a fraction of the control scale"),
            _fraction("smoothness", 0.8, "step-to-step correlation of the noise (0: white)"),
        ),
        description="the expert's intent, executed with seeded, correlated control noise",
    ),
    HumanModel(
        "late",
        _model("late"),
        (_fraction("delay", 0.5, "part of each window that passes before it starts"),),
        description="starts each correction late: skips the first part of every window",
    ),
    HumanModel(
        "brief",
        _model("brief"),
        (_fraction("keep", 0.5, "part of each window the correction lasts"),),
        description="ends each correction early: keeps only the first part of every window",
    ),
    HumanModel(
        "inconsistent",
        _model("inconsistent"),
        (Param("spread", 0.3, low=0.0, description="σ of each weight's log-normal factor"),),
        description="weights drift between corrections: each one drawn around θ*",
    ),
    HumanModel(
        "misleading",
        _model("misleading"),
        description="the expert's hands; the words name another feature (seeded)",
        own_words=True,
    ),
    HumanModel(
        "contradicting",
        _model("contradicting"),
        description="the expert's hands; the words ask for the opposite of what they do",
        own_words=True,
    ),
    HumanModel(
        "indirect",
        _model("indirect"),
        description="the expert's hands; high-level words that name no feature",
        own_words=True,
    ),
    HumanModel(
        "silent",
        _model("silent"),
        description="the expert's hands and no words at all",
        own_words=True,
    ),
)


@hookimpl
def register_humans(register):
    for human in HUMANS:
        register(human.name, human, description=human.description)
