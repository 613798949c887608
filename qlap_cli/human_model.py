"""The interface of a simulated human model: what a ``register_humans`` plugin registers
(:class:`HumanModel`) and what its factory is given (:class:`HumanContext`).
:mod:`qlap_cli.humans` builds the person of an episode from them."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from qlap_cli.updaters import Param

if TYPE_CHECKING:  # registering a model imports no numpy; an episode brings these
    import numpy as np

    from qlap_cli.domain import Domain
    from qlap_cli.episode import Person, SimulatedExpert
    from qlap_cli.scenario import Scenario


@dataclass(frozen=True)
class HumanContext:
    """What a model's factory is given to build the person of one episode."""

    scenario: Scenario
    domain: Domain
    seed: int
    utterance: str | None
    params: Mapping[str, Any]
    rng: np.random.Generator

    def expert(self, windows: Sequence[tuple[int, int]] | None = None) -> SimulatedExpert:
        """The paper's simulated expert of this episode: the scenario's demonstrator weights,
        its correction windows (or ``windows``), saying the run's utterance."""
        from qlap_cli.episode import SimulatedExpert  # numpy: imported when an episode runs

        episode = self.scenario.episode
        return SimulatedExpert(
            self.domain,
            self.scenario.demonstrator,
            episode.windows if windows is None else windows,
            episode.steps,
            self.utterance,
        )


@dataclass(frozen=True)
class HumanModel:
    """A named kind of simulated person.

    ``build(context)`` returns the :class:`~qlap_cli.episode.Person`; ``params`` declares the
    model's parameters (:class:`qlap_cli.updaters.Param`, as rules declare theirs), set in the
    scenario's ``human:`` block. ``own_words`` is True for a model that chooses its own words
    instead of saying the run's utterance (a sweep then runs it once per seed rather than once
    per utterance).
    """

    name: str
    build: Callable[[HumanContext], Person]
    params: tuple[Param, ...] = ()
    description: str = ""
    own_words: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "params", tuple(self.params))
