"""One evaluated episode: the episode, the oracle's regret on its seed, the correction-free
replay of its final weights. ``qlap run``, a sweep's workers, the study tools and plugin tests
all call :func:`evaluate`, so the sequence is written once."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from qlap_cli import assemble, runner
from qlap_cli.backends import LanguageBackend
from qlap_cli.episode import Moment, Person
from qlap_cli.runner import RunResult, Update
from qlap_cli.scenario import HumanSpec, Scenario
from qlap_cli.updaters import Updater

#: The rule whose episode the in-episode regret is measured against.
ORACLE = "oracle"


def evaluate(
    scenario: Scenario,
    rule: Updater | str,
    backend: LanguageBackend | None = None,
    person: Person | HumanSpec | None = None,
    *,
    domain: Any | None = None,
    utterance: str | None = None,
    seed: int | None = None,
    regret: bool = False,
    replay: bool = True,
    replay_seeds: int = 0,
    oracle: Callable[[int], RunResult] | None = None,
    oracle_return: Callable[[int], float] | None = None,
    progress: Callable[[int], None] | None = None,
    observe: Callable[[Moment], None] | None = None,
    on_update: Callable[[Update], None] | None = None,
) -> RunResult:
    """Run one episode of ``scenario`` learning with ``rule`` (a rule or its registered name).

    ``backend`` may be ``None`` for rules that use no language. ``person`` is who corrects:
    a :class:`~qlap_cli.episode.Person` (live, scripted, your own), a
    :class:`~qlap_cli.scenario.HumanSpec` naming a simulated human model, or ``None`` for the
    scenario's ``human:``. ``domain`` is built from the scenario unless given (reuse one
    across episodes: building a simulation can be slow).

    With ``regret`` the oracle's episode on the same seed is run too (``oracle(seed)`` gives
    it, e.g. from a cache) and :attr:`RunResult.regret` set. With ``replay`` (the default) the
    final weights are replayed without corrections on the episode's seed and on
    ``replay_seeds`` held-out seeds (``oracle_return(seed)`` may give θ*'s cached return);
    see :func:`qlap_cli.runner.with_replay`.
    """
    rule = assemble.updater(rule) if isinstance(rule, str) else rule
    domain = assemble.domain(scenario) if domain is None else domain
    human = person if isinstance(person, HumanSpec) else None
    live = None if isinstance(person, HumanSpec) else person
    result = runner.run(
        scenario,
        domain,
        rule,
        backend,
        utterance=utterance,
        seed=seed,
        person=live,
        human=human,
        progress=progress,
        observe=observe,
        on_update=on_update,
    )
    if regret:
        if oracle is None:
            best = runner.run(
                scenario,
                domain,
                assemble.updater(ORACLE),
                None,
                seed=result.seed,
                human=human,
                progress=progress,
            )
        else:
            best = oracle(result.seed)
        runner.with_regret(result, best)
    if replay:
        runner.with_replay(
            result,
            domain,
            held_out=replay_seeds,
            oracle_return=oracle_return,
            progress=progress,
        )
    return result


def episodes_evaluated(*, regret: bool = False, replay: bool = True, replay_seeds: int = 0) -> int:
    """How many episodes :func:`evaluate` runs at most (for a progress bar's length): the
    episode, the oracle's, and up to three replays per replay seed (θ*, the final weights,
    their direction at θ*'s length)."""
    return 1 + int(regret) + (3 * (1 + replay_seeds) if replay else 0)
