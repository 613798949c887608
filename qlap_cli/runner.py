"""One closed-loop episode of a scenario with one learning rule: the library behind ``qlap run``.

The runner joins the generic episode loop, the interpreter and an updater. A language backend
that fails, or a reply that fails validation, never stops an episode: that correction falls
back to the physical-only step at the rule's own learning rate,
``learning.rate(method)·ΔΦ`` (``learning.lr.<method>``, else α), and the reason is recorded.
A non-finite ΔΦ, Δθ or θ does stop it, with a :class:`~qlap_cli.errors.ContractError` naming
the plugin at fault (:mod:`qlap_cli.boundary`).

Every result says what produced it (:attr:`RunResult.status`): ``ok`` when every update used
the rule as specified, ``degraded`` when one or more fell back, ``failed`` when its numbers
cannot be used at all (the learned weights or the NMSE are not finite).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from qlap_cli import boundary, humans, metrics
from qlap_cli.backends import LanguageBackend
from qlap_cli.episode import Bystander, Correction, Episode, Moment, Person, run_episode
from qlap_cli.errors import BackendError, ContractError, InterpretationError
from qlap_cli.interpretation import Interpretation, silence
from qlap_cli.interpreter import Interpreter
from qlap_cli.scenario import HumanSpec, Scenario
from qlap_cli.serialize import jsonable
from qlap_cli.updaters import UpdateInputs, Updater

OK, DEGRADED, FAILED = "ok", "degraded", "failed"


@dataclass
class RunResult:
    """Everything one episode produced, JSON-ready through :meth:`as_dict`."""

    scenario: Scenario
    method: str
    backend: dict[str, Any]
    utterance: str | None
    seed: int
    episode: Episode
    interpretations: list[dict[str, Any] | None]
    fallbacks: list[dict[str, Any]]
    wall_s: float
    regret: float | None = None
    replay: dict[str, Any] | None = None
    human: dict[str, Any] = field(default_factory=lambda: {"name": "expert"})

    @property
    def final_weights(self) -> np.ndarray:
        return np.asarray(self.episode.final_weights, dtype=float)

    @property
    def problem(self) -> str | None:
        """Why this result's numbers cannot be used at all, or ``None``."""
        if not np.all(np.isfinite(self.final_weights)):
            return "the learned weights are not finite numbers"
        if not math.isfinite(metrics.nmse(self.final_weights, self.scenario.ground_truth)):
            return "the NMSE is not a finite number"
        return None

    @property
    def status(self) -> str:
        """``ok``, ``degraded`` (one or more updates fell back) or ``failed`` (see
        :attr:`problem`)."""
        if self.problem is not None:
            return FAILED
        return DEGRADED if self.fallbacks else OK

    @property
    def update_sign_flips(self) -> list[dict[str, Any]]:
        """Each weight an update turned to the opposite sign: which update (1-based), which
        feature, its weight before and after. Such an update is allowed (a person may say the
        robot has a preference backwards) but it is the mark of an extreme reply, e.g. μ = 100
        with full confidence turning "avoid cones" into "seek cones", so it is reported."""
        names = self.scenario.feature_names
        before = self.scenario.initial_weights
        out = []
        for n, after in enumerate(self.episode.weights_per_update, 1):
            for i in metrics.update_sign_flips(before, after):
                out.append(
                    {
                        "update": n,
                        "feature": names[i],
                        "before": float(before[i]),
                        "after": float(after[i]),
                    }
                )
            before = after
        return out

    @property
    def warnings(self) -> list[str]:
        """What a reviewer should see even in an ``ok`` result (one line each)."""
        return [
            f"update {f['update']} flipped the sign of {f['feature']} "
            f"({f['before']:.3g} → {f['after']:.3g})"
            for f in self.update_sign_flips
        ]

    @property
    def nmse_per_update(self) -> list[float]:
        truth = self.scenario.ground_truth
        return [metrics.nmse(w, truth) for w in self.episode.weights_per_update]

    def as_dict(self) -> dict[str, Any]:
        scn = self.scenario
        names = scn.feature_names
        truth = scn.ground_truth
        out = {
            "status": self.status,
            "error": self.problem or "",
            "scenario": scn.name,
            "scenario_path": str(scn.path) if scn.path else None,
            "domain": scn.domain,
            "method": self.method,
            "backend": self.backend,
            "utterance": self.utterance,
            "human": dict(self.human),
            "seed": self.seed,
            "features": list(names),
            "weights_initial": scn.weights_dict(scn.initial_weights),
            "ground_truth": scn.weights_dict(truth),
            "weights_per_update": [list(map(float, w)) for w in self.episode.weights_per_update],
            "dphi_per_update": [list(map(float, d)) for d in self.episode.dphi],
            "corrections": [
                {"steps": [c.start, c.end], "words": c.words} for c in self.episode.corrections
            ],
            "final_weights": scn.weights_dict(self.final_weights),
            "nmse": metrics.nmse(self.final_weights, truth),
            "nmse_mean": metrics.nmse_mean(self.final_weights, truth),
            "nmse_per_update": self.nmse_per_update,
            "weight_errors": scn.weights_dict(metrics.weight_errors(self.final_weights, truth)),
            "sign_flips": [names[i] for i in metrics.sign_flips(self.final_weights, truth)],
            "update_sign_flips": self.update_sign_flips,
            "warnings": self.warnings,
            "interpretations": jsonable(self.interpretations),
            "fallbacks": self.fallbacks,
            "wall_s": round(self.wall_s, 4),
        }
        if self.regret is not None:
            out["regret"] = self.regret
        if self.replay is not None:
            out["replay"] = self.replay
        return out

    def trace_rows(self) -> list[dict[str, Any]]:
        """One row per step: step, in-window flag, the domain's ego facts, features, weights."""
        names = self.scenario.feature_names
        rows = []
        ep = self.episode
        for t, record in enumerate(ep.records):
            row = {"step": record.get("step", t + 1), "in_window": record.get("in_window")}
            row.update(record)
            row.update({f"phi_{n}": float(v) for n, v in zip(names, ep.features[t], strict=True)})
            row.update({f"theta_{n}": float(v) for n, v in zip(names, ep.weights[t], strict=True)})
            rows.append(row)
        return rows


def failed_result(
    scn: Scenario,
    method: str,
    backend: LanguageBackend | None,
    seed: int | None,
    error: BaseException,
    *,
    human: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """What ``qlap run --json`` and ``result.json`` hold for an episode that could not run
    (the domain check failed, a plugin broke mid-episode): ``status`` ``failed`` and why."""
    return {
        "status": FAILED,
        "error": " ".join(str(error).split()),
        "scenario": scn.name,
        "scenario_path": str(scn.path) if scn.path else None,
        "domain": scn.domain,
        "method": method,
        "backend": dict(backend.describe()) if backend is not None else {"backend": None},
        "human": dict(human or {"name": scn.human.name}),
        "seed": scn.seed if seed is None else seed,
        "features": list(scn.feature_names),
    }


@dataclass(frozen=True)
class Update:
    """One update as it happened: the weights before and after, what the words were read as
    (``interpretation``, JSON-ready, ``None`` for rules without language) and, when the rule
    could not use them, the ``fallback`` to the physical-only step and its reason."""

    correction: Correction
    before: np.ndarray
    after: np.ndarray
    interpretation: dict[str, Any] | None
    fallback: dict[str, Any] | None


#: Reads a correction's words for a rule: ``interpret(correction, theta, updater)``.
Interpret = Callable[[Correction, np.ndarray, Updater], Interpretation]


def interpreter_reader(interpreter: Interpreter) -> Interpret:
    """The usual way to read words: ask ``interpreter`` with the rule's context and stages."""

    def interpret(correction: Correction, theta: np.ndarray, updater: Updater) -> Interpretation:
        dphi = correction.dphi if updater.context else None
        weights = theta if updater.show_weights else None
        return interpreter.interpret(correction.words, dphi, weights, stages=updater.language)

    return interpret


def apply_rule(
    scn: Scenario,
    updater: Updater,
    correction: Correction,
    theta: np.ndarray,
    interpret: Interpret | None,
) -> Update:
    """``theta`` after ``updater`` learns from ``correction``.

    A correction without words is read as :func:`~qlap_cli.interpretation.silence` (no
    language model is asked; the rule handles it, and it is no fallback). A backend that
    fails and a reply that fails validation fall back to the physical-only step at the rule's
    own rate, ``learning.rate(method)·ΔΦ``, with the reason recorded; a rule's broken Δθ or
    weights are a :class:`~qlap_cli.errors.ContractError` (see :mod:`qlap_cli.boundary`).
    """
    dphi = correction.dphi
    interp = None
    reason = None
    failed_trace: dict[str, Any] = {}
    if updater.uses_language:
        if interpret is None:
            raise ValueError(f"updater '{updater.name}' needs a language backend")
        if not (correction.words or "").strip():
            interp = silence(len(scn.feature_names))
        else:
            try:
                interp = interpret(correction, theta, updater)
            except (InterpretationError, BackendError) as err:
                reason = str(err)
                failed_trace = getattr(err, "trace", {})
    names = scn.feature_names
    if reason is None:
        inputs = UpdateInputs(
            theta=theta,
            dphi=dphi,
            interpretation=interp,
            params=scn.learning,
            ground_truth=scn.ground_truth,
        )
        delta = boundary.rule_delta(updater, inputs, names, correction.index)
    fallback = None
    if reason is not None:
        rate = scn.learning.rate(updater.name)
        delta = rate * dphi
        fallback = {"update": correction.index + 1, "reason": reason, "step": f"{rate:g}·ΔΦ"}
        if failed_trace:
            fallback["trace"] = jsonable(failed_trace)
    record = None
    if interp is not None:
        record = {**interp.as_dict(names), "trace": jsonable(dict(interp.trace))}
    with np.errstate(over="ignore"):  # an overflow is reported by the check, on one line
        after = theta + delta
    boundary.check_weights(updater, after, names, correction.index)
    return Update(correction, theta.copy(), after, record, fallback)


def run(
    scn: Scenario,
    domain: Any,
    updater: Updater,
    backend: LanguageBackend | None,
    *,
    utterance: str | None = None,
    seed: int | None = None,
    person: Person | None = None,
    human: HumanSpec | None = None,
    progress: Callable[[int], None] | None = None,
    observe: Callable[[Moment], None] | None = None,
    on_update: Callable[[Update], None] | None = None,
) -> RunResult:
    """Run one episode of ``scn`` on ``domain`` learning with ``updater``.

    ``backend`` may be ``None`` only for rules that use no language. ``person`` corrects the
    robot and speaks for themselves; by default the simulated human ``human`` (else the
    scenario's ``human:``, else the paper's expert) is built for this seed, saying
    ``utterance`` unless it chooses its own words. ``observe`` sees every step, ``on_update``
    every update.
    """
    if updater.uses_language and backend is None:
        raise ValueError(f"updater '{updater.name}' needs a language backend")
    seed = scn.seed if seed is None else seed
    # An explicit "" is silence, never the scenario's default words.
    words = scn.utterance if utterance is None else utterance
    words = words if updater.uses_language and person is None else None
    if person is None:
        spec = humans.resolve(
            human or scn.human, scn, lambda key, msg: scn.error(f"human.{key}", msg)
        )
        if humans.model(spec.name).own_words:
            words = None
        person = humans.build(spec, scn, domain, seed=seed, utterance=words)
        described = spec.as_dict()
    else:
        described = human.as_dict() if human is not None else {"name": type(person).__name__}
    interpret = (
        interpreter_reader(Interpreter(backend, scn.features, scn.environment, seed=seed))
        if updater.uses_language
        else None
    )
    interpretations: list[dict[str, Any] | None] = []
    fallbacks: list[dict[str, Any]] = []

    def update(correction: Correction, theta: np.ndarray) -> np.ndarray:
        boundary.check_dphi(domain, correction.dphi, scn.feature_names, correction.index)
        done = apply_rule(scn, updater, correction, theta, interpret)
        interpretations.append(done.interpretation)
        if done.fallback is not None:
            fallbacks.append(done.fallback)
        if on_update is not None:
            on_update(done)
        return done.after

    started = time.perf_counter()
    episode = run_episode(
        domain,
        seed=seed,
        initial_weights=scn.initial_weights,
        steps=scn.episode.steps,
        person=person,
        update=update,
        progress=progress,
        observe=observe,
    )
    return RunResult(
        scenario=scn,
        method=updater.name,
        backend=dict(backend.describe()) if backend is not None else {"backend": None},
        utterance=words,
        seed=seed,
        episode=episode,
        interpretations=interpretations,
        fallbacks=fallbacks,
        wall_s=time.perf_counter() - started,
        human=described,
    )


def with_regret(result: RunResult, oracle: RunResult) -> RunResult:
    """``result`` with its regret against the oracle episode of the same seed."""
    result.regret = metrics.regret(
        result.scenario.ground_truth, oracle.episode.features, result.episode.features
    )
    return result


#: Held-out replay seeds come from a generator of their own, apart from the authors' sweep seeds.
HELD_OUT_SEED_BASE = 2718


def held_out_seeds(n: int, seed: int) -> list[int]:
    """``n`` seeds the learner never saw: the same fixed sequence for every episode (so θ*'s
    replays can be shared), skipping the episode's own ``seed``."""
    pool = np.random.RandomState(HELD_OUT_SEED_BASE).randint(0, 10**9, n + 1)
    return [int(s) for s in pool if s != seed][:n]


def replay_return(
    scn: Scenario,
    domain: Any,
    weights: np.ndarray,
    seed: int,
    progress: Callable[[int], None] | None = None,
) -> float:
    """θ*·ΣΦ of a fresh episode on ``seed`` in which nobody corrects the robot and it plans
    with the fixed ``weights`` throughout."""

    def no_update(correction: Correction, theta: np.ndarray) -> np.ndarray:
        raise AssertionError("a bystander never corrects")

    episode = run_episode(
        domain,
        seed=seed,
        initial_weights=weights,
        steps=scn.episode.steps,
        person=Bystander(),
        update=no_update,
        progress=progress,
    )
    return metrics.episode_return(scn.ground_truth, episode.features)


def with_replay(
    result: RunResult,
    domain: Any,
    *,
    held_out: int = 0,
    oracle_return: Callable[[int], float] | None = None,
    progress: Callable[[int], None] | None = None,
) -> RunResult:
    """``result`` with its behaviour metric: the final weights replayed without corrections on
    the episode's seed (and on ``held_out`` other seeds), scored with θ*, against θ* replayed
    the same way. ``oracle_return(seed)`` gives θ*'s replay return (computed here unless given,
    e.g. from a cache); weights equal to θ* reuse it, so the oracle's regret is exactly 0.
    ``regret_direction`` replays the weights' direction at θ*'s length instead
    (:func:`~qlap_cli.metrics.at_truth_scale`): scale-free, so any positive multiple of θ*
    scores exactly 0 there, where the raw ``regret`` depends on how large the weights grew.
    A domain that cannot plan with the weights leaves ``replay`` with only its ``error``."""
    scn = result.scenario
    truth = scn.ground_truth
    final = result.final_weights
    if oracle_return is None:

        def oracle_return(seed: int) -> float:
            return replay_return(scn, domain, truth, seed, progress)

    rescaled = metrics.at_truth_scale(final, truth)

    def replay(seed: int) -> dict[str, float]:
        best = oracle_return(seed)
        got = (
            best
            if np.array_equal(final, truth)
            else replay_return(scn, domain, final, seed, progress)
        )
        if np.array_equal(rescaled, truth):
            aimed = best
        elif np.array_equal(rescaled, final):
            aimed = got
        else:
            aimed = replay_return(scn, domain, rescaled, seed, progress)
        return {
            "return": got,
            "oracle_return": best,
            "regret": best - got,
            "return_direction": aimed,
            "regret_direction": best - aimed,
        }

    try:
        result.replay = {"seed": result.seed, **replay(result.seed)}
        if held_out:
            seeds = held_out_seeds(held_out, result.seed)
            each = [replay(s) for s in seeds]
            result.replay["held_out"] = {
                "seeds": seeds,
                **{k: float(np.mean([e[k] for e in each])) for k in each[0]},
                "per_seed": [{"seed": s, **e} for s, e in zip(seeds, each, strict=True)],
            }
    except ContractError as err:
        # The domain cannot plan with these weights (θ* at the float limit, say): the episode
        # stands; only its behaviour is not measured.
        result.replay = {"seed": result.seed, "error": str(err)}
    return result
