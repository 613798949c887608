"""Learning rules for plugin authors: look up qlap's rules and build new ones from them.

    from qlap_cli import rules
    from qlap_cli.updaters import Param

    damped = rules.scaled(
        "quicklap", Param("damping", 0.5, low=0.0, high=1.0), name="damped-quicklap"
    )

:func:`get` looks a name up among every installed plugin's rules; inside a
``register_updaters`` hook (or at a plugin's import) it sees the rules registered so far, and
qlap's own rules always register first. :func:`builtin` looks only at qlap's own rules.
Composed rules are ordinary :class:`~qlap_cli.updaters.Updater` values: register them like
any other.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial

import numpy as np

from qlap_cli import plugins
from qlap_cli.errors import PluginError
from qlap_cli.updaters import LANGUAGE_NEEDS, Param, UpdateInputs, Updater

__all__ = ["Param", "UpdateInputs", "Updater", "blend", "builtin", "get", "names", "scaled"]


def builtin(name: str) -> Updater:
    """One of qlap's own rules (``phri``, ``masked``, ``quicklap``, ...); a ``KeyError``
    listing them if ``name`` is none of them."""
    try:
        return plugins.rule(name, builtin_only=True)
    except PluginError as err:
        raise KeyError(str(err)) from None


def get(name: str) -> Updater:
    """Any installed rule, built-in or a plugin's (a :class:`PluginError` if unknown)."""
    return plugins.rule(name)


def names() -> list[str]:
    """The names of every installed rule, built-ins first."""
    return list(plugins.rule_entries())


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
        show_weights=rule.show_weights,
    )


def blend(
    parts: Sequence[tuple[Updater | str, float | Param]], *, name: str, description: str = ""
) -> Updater:
    """Σ wᵢ·Δθᵢ over ``(rule, weight)`` pairs; a weight may be a declared :class:`Param`.

    The blend asks the language backend for what its neediest part needs; parts that use
    language must agree on whether the interpreter sees ΔΦ and the current weights.
    """
    if not parts:
        raise ValueError("blend() needs at least one (rule, weight) pair")
    rules = [(_rule(r), w) for r, w in parts]
    talking = [r for r, _ in rules if r.uses_language]
    if len({(r.context, r.show_weights) for r in talking}) > 1:
        raise ValueError(
            f"blend '{name}': its parts disagree on showing ΔΦ or the weights to the interpreter "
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
        show_weights=talking[0].show_weights if talking else True,
    )


def _rule(rule: Updater | str) -> Updater:
    return get(rule) if isinstance(rule, str) else rule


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
