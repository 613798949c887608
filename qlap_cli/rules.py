"""Learning rules for plugin authors: look up qlap's rules and build new ones from them.

    from qlap_cli import rules
    from qlap_cli.updaters import Param

    damped = rules.scaled(
        "quicklap", Param("damping", 0.5, low=0.0, high=1.0), name="damped-quicklap"
    )

:func:`builtin` reads qlap's own rules directly, so it is safe inside a ``register_updaters``
hook; :func:`get` looks a name up among every installed plugin's rules (call it from commands
and tests, not from a hook: it runs the hooks). Composed rules are ordinary
:class:`~qlap_cli.updaters.Updater` values: register them like any other.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial

import numpy as np

from qlap_cli.updaters import LANGUAGE_NEEDS, Param, UpdateInputs, Updater

__all__ = ["Param", "UpdateInputs", "Updater", "blend", "builtin", "get", "names", "scaled"]


def builtin(name: str) -> Updater:
    """One of qlap's own rules (``phri``, ``masked``, ``quicklap``, ...)."""
    from qlap_updaters import UPDATERS

    for rule in UPDATERS:
        if rule.name == name:
            return rule
    choices = ", ".join(r.name for r in UPDATERS)
    raise KeyError(f"no built-in rule '{name}'; choose from {choices}")


def get(name: str) -> Updater:
    """Any installed rule, built-in or a plugin's (a :class:`PluginError` if unknown)."""
    from qlap_cli import plugins

    return plugins.updaters().load(name)


def names() -> list[str]:
    """The names of every installed rule, built-ins first."""
    from qlap_cli import plugins

    return plugins.updaters().names()


def scaled(
    base: Updater | str, factor: float | Param, *, name: str, description: str = ""
) -> Updater:
    """``base``'s Δθ times ``factor``: a number, or a :class:`Param` the new rule declares and
    reads from the scenario's ``learning:`` block."""
    rule = _rule(base)
    params = rule.params + ((factor,) if isinstance(factor, Param) else ())
    return Updater(
        name,
        partial(_scaled_delta, rule.delta, factor),
        language=rule.language,
        context=rule.context,
        description=description or f"{rule.name} times {_factor_text(factor)}",
        uses_dphi=rule.uses_dphi,
        params=params,
    )


def blend(
    parts: Sequence[tuple[Updater | str, float | Param]], *, name: str, description: str = ""
) -> Updater:
    """Σ wᵢ·Δθᵢ over ``(rule, weight)`` pairs; a weight may be a declared :class:`Param`.

    The blend asks the language backend for what its neediest part needs; parts that use
    language must agree on whether the interpreter sees ΔΦ.
    """
    if not parts:
        raise ValueError("blend() needs at least one (rule, weight) pair")
    rules = [(_rule(r), w) for r, w in parts]
    talking = [r for r, _ in rules if r.uses_language]
    if len({r.context for r in talking}) > 1:
        raise ValueError(
            f"blend '{name}': its parts disagree on showing ΔΦ to the interpreter "
            f"({', '.join(r.name for r in talking)})"
        )
    params: list[Param] = []
    for rule, weight in rules:
        for param in (*rule.params, *((weight,) if isinstance(weight, Param) else ())):
            if param not in params:
                params.append(param)
    return Updater(
        name,
        partial(_blended_delta, tuple((r.delta, w) for r, w in rules)),
        language=max((r.language for r, _ in rules), key=LANGUAGE_NEEDS.index),
        context=talking[0].context if talking else True,
        description=description or " + ".join(f"{_factor_text(w)}·{r.name}" for r, w in rules),
        uses_dphi=any(r.uses_dphi for r, _ in rules),
        params=tuple(params),
    )


def _rule(rule: Updater | str) -> Updater:
    return builtin(rule) if isinstance(rule, str) else rule


def _value(factor: float | Param, inputs: UpdateInputs) -> float:
    return float(inputs.params[factor.name]) if isinstance(factor, Param) else float(factor)


def _factor_text(factor: float | Param) -> str:
    return f"learning.{factor.name}" if isinstance(factor, Param) else f"{factor:g}"


# Module-level functions under functools.partial (not closures), so a sweep's fingerprint can
# follow a composed rule to the code of the rules it is made of.
def _scaled_delta(delta, factor: float | Param, inputs: UpdateInputs) -> np.ndarray:
    return _value(factor, inputs) * np.asarray(delta(inputs), dtype=float)


def _blended_delta(parts, inputs: UpdateInputs) -> np.ndarray:
    return sum(_value(w, inputs) * np.asarray(d(inputs), dtype=float) for d, w in parts)
