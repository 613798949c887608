"""The built-in simulated people: the paper's expert, and people who are not ideal.

Every model keeps the expert's intent (its weights, its windows, its planner) and changes one
thing: how the hands execute it (``noisy``, ``late``, ``brief``, ``inconsistent``) or what the
words say (``misleading``, ``contradicting``, ``indirect``, ``silent``). The word models correct
with exactly the expert's hands, so a rule that reads no words (pHRI) cannot tell them apart.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from qlap_cli.api import HumanContext, QlapError, Scenario, SimulatedExpert
from qlap_humans import phrases


class NoisyHands:
    """The expert's control plus seeded, temporally correlated noise.

    Noise at step t of a correction is ``sigma · scale · n_t`` with ``n_t`` a unit-variance
    AR(1) process, ``n_t = ρ·n_{t−1} + √(1−ρ²)·ε_t`` (ρ = ``smoothness``), restarted at each
    correction. ``scale`` is the domain's ``control_scale`` (one number per control), or the
    size of the expert's own control where the domain declares none (signal-dependent noise).
    """

    def __init__(
        self,
        expert: SimulatedExpert,
        rng: np.random.Generator,
        sigma: float,
        smoothness: float,
        scale: np.ndarray | None,
    ) -> None:
        self.expert = expert
        self.rng = rng
        self.sigma = sigma
        self.smoothness = smoothness
        self.scale = None if scale is None else np.asarray(scale, dtype=float)
        self._noise: np.ndarray | None = None

    def act(self, step: int, world: Any) -> np.ndarray | None:
        control = self.expert.act(step, world)
        if control is None:
            self._noise = None
            return None
        control = np.asarray(control, dtype=float)
        draw = self.rng.standard_normal(control.shape)
        if self._noise is None:
            self._noise = draw
        else:
            rho = self.smoothness
            self._noise = rho * self._noise + math.sqrt(1.0 - rho * rho) * draw
        scale = np.abs(control) if self.scale is None else self.scale
        return control + self.sigma * scale * self._noise

    def says(self, index: int, dphi: np.ndarray) -> str | None:
        return self.expert.says(index, dphi)


class DriftingIntent:
    """The expert, planning each correction with its own weights (one draw per window)."""

    def __init__(self, expert: SimulatedExpert, weights: Sequence[np.ndarray]) -> None:
        self.expert = expert
        self.weights = [np.asarray(w, dtype=float) for w in weights]

    def act(self, step: int, world: Any) -> np.ndarray | None:
        index = self.expert.window(step)
        if index is None:
            return None
        return self.expert.domain.plan(world, self.weights[index], role="expert")

    def says(self, index: int, dphi: np.ndarray) -> str | None:
        return self.expert.says(index, dphi)


class OwnWords:
    """The expert's hands; the words come from ``words(index, dphi)``."""

    def __init__(
        self, expert: SimulatedExpert, words: Callable[[int, np.ndarray], str | None]
    ) -> None:
        self.expert = expert
        self.words = words

    def act(self, step: int, world: Any) -> np.ndarray | None:
        return self.expert.act(step, world)

    def says(self, index: int, dphi: np.ndarray) -> str | None:
        return self.words(index, dphi)


def _unit(v: np.ndarray) -> np.ndarray:
    norm = float(np.linalg.norm(v))
    return v / norm if norm > 0 else v


def intended_feature(scn: Scenario) -> int:
    """The feature the person's corrections are about: the one whose normalised weight differs
    most between what the person wants (the ground truth) and what the robot starts with."""
    return int(np.argmax(np.abs(_unit(scn.ground_truth) - _unit(scn.initial_weights))))


def hands_direction(scn: Scenario, feature: int, dphi: np.ndarray) -> str:
    """Which way the correction moved ``feature`` (ΔΦ's sign; where ΔΦ is 0, the way the person
    wants its weight to go)."""
    change = float(dphi[feature])
    if change == 0:
        change = float(_unit(scn.ground_truth)[feature] - _unit(scn.initial_weights)[feature])
    return phrases.LESS if change < 0 else phrases.MORE


def expert(ctx: HumanContext) -> SimulatedExpert:
    return ctx.expert()


def noisy(ctx: HumanContext) -> NoisyHands:
    scale = getattr(ctx.domain, "control_scale", None)
    return NoisyHands(ctx.expert(), ctx.rng, ctx.params["sigma"], ctx.params["smoothness"], scale)


def late(ctx: HumanContext) -> SimulatedExpert:
    def later(a: int, b: int) -> tuple[int, int]:
        return min(a + math.floor(ctx.params["delay"] * (b - a + 1)), b), b

    return ctx.expert([later(a, b) for a, b in ctx.scenario.episode.windows])


def brief(ctx: HumanContext) -> SimulatedExpert:
    def shorter(a: int, b: int) -> tuple[int, int]:
        return a, a + max(1, math.ceil(ctx.params["keep"] * (b - a + 1))) - 1

    return ctx.expert([shorter(a, b) for a, b in ctx.scenario.episode.windows])


def inconsistent(ctx: HumanContext) -> DriftingIntent:
    base = ctx.scenario.demonstrator
    spread = ctx.params["spread"]
    draws = [
        base * np.exp(spread * ctx.rng.standard_normal(base.shape))
        for _ in ctx.scenario.episode.windows
    ]
    return DriftingIntent(ctx.expert(), draws)


def misleading(ctx: HumanContext) -> OwnWords:
    scn, rng = ctx.scenario, ctx.rng
    meant = intended_feature(scn)
    others = [f for i, f in enumerate(scn.features) if i != meant]
    if not others:
        raise QlapError(
            f"the misleading human names another feature than {scn.features[meant].name}, "
            "but the scenario has no other feature"
        )

    def words(index: int, dphi: np.ndarray) -> str:
        named = others[int(rng.integers(len(others)))]
        return phrases.request("misleading", hands_direction(scn, meant, dphi), named, rng)

    return OwnWords(ctx.expert(), words)


def contradicting(ctx: HumanContext) -> OwnWords:
    scn, rng = ctx.scenario, ctx.rng
    meant = intended_feature(scn)
    opposite = {phrases.MORE: phrases.LESS, phrases.LESS: phrases.MORE}

    def words(index: int, dphi: np.ndarray) -> str:
        direction = opposite[hands_direction(scn, meant, dphi)]
        return phrases.request("contradicting", direction, scn.features[meant], rng)

    return OwnWords(ctx.expert(), words)


def indirect(ctx: HumanContext) -> OwnWords:
    return OwnWords(ctx.expert(), lambda index, dphi: phrases.phrase("indirect", ctx.rng))


def silent(ctx: HumanContext) -> OwnWords:
    return OwnWords(ctx.expert(), lambda index, dphi: None)
