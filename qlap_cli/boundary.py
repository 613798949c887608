"""The boundary between qlap and its plugins: what a domain or a rule hands back is checked
before it reaches the episode loop, the metrics or a results file.

A violation is a :class:`ContractError` on one line that names the plugin, its method and the
fix, so a broken plugin makes its episode ``failed`` instead of producing NaN numbers.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import Any

import numpy as np

from qlap_cli import plugins
from qlap_cli.errors import ContractError, QlapError
from qlap_cli.updaters import UpdateInputs, Updater

#: The methods the episode loop calls on a domain (``render`` is optional).
DOMAIN_METHODS = ("reset", "plan", "step", "ego", "with_ego", "step_ego", "features", "describe")
GUIDE = "docs/domains.md"


class CheckedDomain:
    """A domain whose every answer is checked: ``features()`` has one finite number per
    scenario feature, ``plan()`` a finite control of a constant shape, ``describe()`` a
    mapping. Anything else a domain offers (``render``, its own helpers) passes through."""

    def __init__(self, inner: Any, feature_names: Sequence[str], label: str) -> None:
        missing = [m for m in DOMAIN_METHODS if not callable(getattr(inner, m, None))]
        if missing:
            raise ContractError(
                f"{label}: {type(inner).__name__} has no {', '.join(f'{m}()' for m in missing)}; "
                f"a domain implements {', '.join(DOMAIN_METHODS)} (see {GUIDE})"
            )
        self.inner = inner
        self.label = label
        self.feature_names = tuple(feature_names)
        self._step = 0
        self._control_shape: tuple[int, ...] | None = None

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def reset(self, seed: int) -> Any:
        self._step = 0
        return self._call("reset", seed)

    def plan(self, world: Any, weights: np.ndarray, *, role: str) -> Any:
        control = self._call("plan", world, weights, role=role)
        method = f"plan(role={role!r})"
        values = self._numbers(control, method, "the control as an array of numbers")
        if self._control_shape is None:
            self._control_shape = values.shape
        elif values.shape != self._control_shape:
            raise self._error(
                f"{method} returned a control of shape {values.shape} at step {self._step}, "
                f"but {self._control_shape} before; return the same control shape every step"
            )
        if not np.isfinite(values).all():
            raise self._error(
                f"{method} returned {values.tolist()} at step {self._step}; return a finite "
                "control (check the planner for divisions by zero)"
            )
        return control

    def step(self, world: Any, control: Any) -> Any:
        self._step += 1
        return self._call("step", world, control)

    def ego(self, world: Any) -> Any:
        return self._call("ego", world)

    def with_ego(self, world: Any, ego: Any) -> Any:
        return self._call("with_ego", world, ego)

    def step_ego(self, ego: Any, control: Any) -> Any:
        return self._call("step_ego", ego, control)

    def features(self, world: Any) -> Any:
        values = self._call("features", world)
        check_vector(
            values,
            self.feature_names,
            who=self.label,
            what=f"features() at step {self._step}",
            fix="return one finite number per name in scenario.feature_names, in that order",
        )
        return values

    def describe(self, world: Any) -> Mapping[str, Any]:
        facts = self._call("describe", world)
        if not isinstance(facts, Mapping):
            raise self._error(
                f"describe() returned {type(facts).__name__}; return a mapping of scalar facts "
                "about the robot (position, speed, ...) for the trace"
            )
        return facts

    def _call(self, method: str, *args: Any, **kwargs: Any) -> Any:
        # Every step calls this: a plain try costs nothing, a context manager microseconds.
        try:
            return getattr(self.inner, method)(*args, **kwargs)
        except QlapError:
            raise
        except Exception as err:  # noqa: BLE001 - a plugin's crash becomes one line naming it
            raise self._error(f"{method}() raised {crash(err)}; fix the domain") from err

    def _numbers(self, value: Any, method: str, expected: str) -> np.ndarray:
        try:
            return np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise self._error(
                f"{method} returned {type(value).__name__}, not numbers; return {expected}"
            ) from None

    def _error(self, message: str) -> ContractError:
        return ContractError(f"{self.label}: {message}")


def check_vector(values: Any, names: Sequence[str], *, who: str, what: str, fix: str) -> np.ndarray:
    """``values`` as a float vector with one finite number per name, or a :class:`ContractError`
    saying ``who`` produced ``what`` wrong, and ``fix``."""
    try:
        vector = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        vector = None
    if vector is None or vector.ndim != 1 or values is None:
        shown = "None" if values is None else type(values).__name__
        raise ContractError(f"{who}: {what} is {shown}, not a list of {len(names)} numbers; {fix}")
    if len(vector) != len(names):
        raise ContractError(
            f"{who}: {what} has {len(vector)} values, but the scenario has {len(names)} "
            f"features ({', '.join(names)}); {fix}"
        )
    finite = np.isfinite(vector)
    if not finite.all():
        i = int(np.argmin(finite))
        raise ContractError(f"{who}: {what} is {vector[i]} for {names[i]}; {fix}")
    return vector


def rule_delta(
    updater: Updater, inputs: UpdateInputs, names: Sequence[str], index: int
) -> np.ndarray:
    """Δθ of ``updater`` at correction ``index`` (0-based), checked: one finite number per
    feature, or a :class:`ContractError` naming the rule and its plugin."""
    label = rule_label(updater)
    with plugin_crash(
        lambda c: f"{label}: delta() raised {c} at correction {index + 1}; fix the rule"
    ):
        delta = updater.delta(inputs)
    return check_vector(
        delta,
        names,
        who=label,
        what=f"delta() at correction {index + 1}",
        fix="return one finite Δθ per feature (guard divisions by zero)",
    )


def rule_terms(
    updater: Updater, inputs: UpdateInputs, names: Sequence[str]
) -> dict[str, np.ndarray]:
    """What ``updater.explain`` says about its Δθ (empty for a rule without one), checked: a
    mapping of names to one finite number per feature."""
    if updater.explain is None:
        return {}
    label = rule_label(updater)
    with plugin_crash(lambda c: f"{label}: explain() raised {c}; fix the rule"):
        terms = updater.explain(inputs)
    if not isinstance(terms, Mapping) or not all(isinstance(k, str) for k in terms):
        raise ContractError(
            f"{label}: explain() returned {type(terms).__name__}; return a mapping of term "
            "names to one number per feature"
        )
    return {
        key: check_vector(
            value,
            names,
            who=label,
            what=f"explain()[{key!r}]",
            fix="return one finite number per feature for each term",
        )
        for key, value in terms.items()
    }


def check_dphi(domain: Any, dphi: np.ndarray, names: Sequence[str], index: int) -> None:
    """ΔΦ of correction ``index`` is finite (finite features can still overflow their sum)."""
    check_vector(
        dphi,
        names,
        who=domain.label if isinstance(domain, CheckedDomain) else type(domain).__name__,
        what=f"ΔΦ of correction {index + 1} (features() summed over its steps)",
        fix="keep features() bounded, e.g. within [-1, 1]",
    )


def check_weights(updater: Updater, theta: np.ndarray, names: Sequence[str], index: int) -> None:
    """The weights after correction ``index`` are finite (finite Δθ can still overflow θ)."""
    check_vector(
        theta,
        names,
        who=rule_label(updater),
        what=f"the weights after correction {index + 1}",
        fix="its Δθ grew without bound; bound the rule's step",
    )


def rule_label(updater: Updater) -> str:
    """``updater 'x' of plugin 'p' (dist 1.0)``, or ``rule 'x'`` for one no plugin registered."""
    return plugins.label("register_updaters", updater.name, fallback=f"rule '{updater.name}'")


@contextmanager
def plugin_crash(
    message: Callable[[str], str], error: type[QlapError] = ContractError
) -> Iterator[None]:
    """A plugin's exception inside the block becomes one ``error`` line, ``message`` of its
    :func:`crash` text; qlap's own errors pass through as they are."""
    try:
        yield
    except QlapError:
        raise
    except Exception as err:  # noqa: BLE001 - a plugin's crash becomes one line naming it
        raise error(message(crash(err))) from err


def crash(err: BaseException) -> str:
    """``TypeError: message (at file.py:12)``, the place being the innermost frame."""
    frames = traceback.extract_tb(err.__traceback__)
    where = f" (at {frames[-1].filename}:{frames[-1].lineno})" if frames else ""
    message = " ".join(str(err).split())
    return f"{type(err).__name__}: {message}{where}" if message else f"{type(err).__name__}{where}"
