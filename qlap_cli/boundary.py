"""The boundary between qlap and its plugins: what a domain or a rule hands back is checked
before it reaches the episode loop, the metrics or a results file.

A violation is a :class:`ContractError` on one line that names the plugin, its method and the
fix, so a broken plugin makes its episode ``failed`` instead of producing NaN numbers.
"""

from __future__ import annotations

import math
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
        self._feature_shape = (len(self.feature_names),)
        self._step = 0
        self._control_shape: tuple[int, ...] | None = None
        self._warned_scale = False
        # Bound once: every step calls these, and a lookup per call is a measurable share of
        # a fast domain's step (benchmarks/bench_driving.py).
        self._methods = {m: getattr(inner, m) for m in DOMAIN_METHODS}
        self._plan, self._step_world = self._methods["plan"], self._methods["step"]
        self._features = self._methods["features"]

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    @property
    def control_scale(self) -> np.ndarray | None:
        """The domain's ``control_scale`` if it is one positive number per control; a
        malformed one is ignored (``None``) with one warning naming the plugin."""
        problem = control_scale_problem(self.inner, self._control_shape)
        if problem is None:
            scale = getattr(self.inner, "control_scale", None)
            return None if scale is None else np.asarray(scale, dtype=float)
        if not self._warned_scale:
            self._warned_scale = True
            plugins.warn(f"{self.label}: {problem}; it is ignored")
        return None

    def reset(self, seed: int) -> Any:
        self._step = 0
        return self._call("reset", seed)

    def plan(self, world: Any, weights: np.ndarray, *, role: str) -> Any:
        try:
            control = self._plan(world, weights, role=role)
        except QlapError:
            raise
        except Exception as err:  # noqa: BLE001 - a plugin's crash becomes one line naming it
            raise self._crashed("plan", err) from err
        if self._control_shape is not None and _finite_floats(control, self._control_shape):
            return control  # the usual answer, checked without numpy's per-call cost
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
        try:
            return self._step_world(world, control)
        except QlapError:
            raise
        except Exception as err:  # noqa: BLE001 - a plugin's crash becomes one line naming it
            raise self._crashed("step", err) from err

    def ego(self, world: Any) -> Any:
        return self._call("ego", world)

    def with_ego(self, world: Any, ego: Any) -> Any:
        return self._call("with_ego", world, ego)

    def step_ego(self, ego: Any, control: Any) -> Any:
        return self._call("step_ego", ego, control)

    def features(self, world: Any) -> Any:
        try:
            values = self._features(world)
        except QlapError:
            raise
        except Exception as err:  # noqa: BLE001 - a plugin's crash becomes one line naming it
            raise self._crashed("features", err) from err
        if _finite_floats(values, self._feature_shape):
            return values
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
        if type(facts) is not dict and not isinstance(facts, Mapping):
            raise self._error(
                f"describe() returned {type(facts).__name__}; return a mapping of scalar facts "
                "about the robot (position, speed, ...) for the trace"
            )
        return facts

    def _call(self, method: str, *args: Any, **kwargs: Any) -> Any:
        # Every step calls this: a plain try costs nothing, a context manager microseconds.
        try:
            return self._methods[method](*args, **kwargs)
        except QlapError:
            raise
        except Exception as err:  # noqa: BLE001 - a plugin's crash becomes one line naming it
            raise self._crashed(method, err) from err

    def _crashed(self, method: str, err: Exception) -> ContractError:
        """A crash of the domain's ``method`` as one line naming the plugin (a domain's own
        QlapError passes as it is: it is already one line)."""
        return self._error(f"{method}() raised {crash(err)}; fix the domain")

    def _numbers(self, value: Any, method: str, expected: str) -> np.ndarray:
        try:
            return np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise self._error(
                f"{method} returned {type(value).__name__}, not numbers; return {expected}"
            ) from None

    def _error(self, message: str) -> ContractError:
        return ContractError(f"{self.label}: {message}")


def _finite_floats(values: Any, shape: tuple[int, ...]) -> bool:
    """Whether ``values`` is a float array of ``shape`` with only finite numbers: the check
    every step makes, in pure Python (for a handful of numbers it is several times cheaper
    than numpy's); anything else goes on to the full check and its message."""
    return (
        type(values) is np.ndarray
        and values.shape == shape
        and values.dtype == np.float64
        and all(map(math.isfinite, values.ravel().tolist()))
    )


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


#: Steps the domain check takes from each reset: enough for a seed-ignoring reset or a
#: step that mutates its input to show, cheap next to an episode.
TRIAL_STEPS = 3
#: Features larger than this are almost surely mis-scaled (the planner's θ·Φ then drowns out
#: every other feature, and ΔΦ overflows after a few corrections).
FEATURE_LIMIT = 1e6


def try_domain(domain: CheckedDomain, scn: Any) -> None:
    """Build nothing, run nothing long: step ``domain`` a few times from ``scn``'s seed before
    any episode, as ``run``, ``compare`` and ``qlap plugins --check`` do, and raise a
    :class:`ContractError` naming the plugin if the numbers would be silently wrong: the
    same seed giving different features (a ``reset`` that ignores its seed, randomness not
    drawn from it), ``step`` or ``step_ego`` changing the world or control it was given,
    features beyond ±1e6. A malformed ``control_scale`` only degrades (the ``noisy`` human
    then sizes its noise by the expert's control): one warning, and it is ignored."""
    label = domain.label
    seed = scn.seed
    weights = np.array(scn.initial_weights, dtype=float)
    first = _trial(domain, seed, weights)
    # The same controls again (a planner may warm-start from its last answer): only reset and
    # step decide what happens.
    again = _trial(domain, seed, weights, first.controls)
    if not np.array_equal(first.features, again.features):
        step = int(np.argmax(np.any(first.features != again.features, axis=1)))
        raise ContractError(
            f"{label}: reset({seed}) twice gave different features (from step {step}); draw "
            "every random number from the seed reset() is given (np.random.default_rng(seed)), "
            f"so an episode can be reproduced (see {GUIDE})"
        )
    if first.mutated:
        raise ContractError(f"{label}: {first.mutated}; return a new world (see {GUIDE})")
    big = np.abs(first.features) > FEATURE_LIMIT
    if big.any():
        step, i = (int(x) for x in np.argwhere(big)[0])
        raise ContractError(
            f"{label}: features() is {first.features[step, i]:.3g} for "
            f"{domain.feature_names[i]} at step {step}; scale features to about [-1, 1] "
            f"(beyond ±{FEATURE_LIMIT:g} the learned weights are meaningless)"
        )
    domain.control_scale  # noqa: B018 - a malformed one is reported now, once, and ignored


class _Trial:
    def __init__(self) -> None:
        self.features: np.ndarray = np.zeros((0, 0))
        self.mutated = ""
        self.control_shape: tuple[int, ...] = ()
        self.controls: list[Any] = []


def _trial(
    domain: CheckedDomain, seed: int, weights: np.ndarray, controls: list[Any] | None = None
) -> _Trial:
    out = _Trial()
    world = domain.reset(seed)
    feats = [domain.features(world)]
    for step in range(1, TRIAL_STEPS + 1):
        before = np.array(feats[-1], dtype=float)
        if controls is None:
            control = domain.plan(world, weights, role="robot")
        else:
            control = np.array(controls[step - 1], dtype=float)
        out.controls.append(np.array(control, dtype=float))
        given = np.array(control, dtype=float)
        out.control_shape = given.shape
        ego = domain.ego(world)
        domain.step_ego(ego, control)
        if not out.mutated and not np.array_equal(domain.features(world), before):
            out.mutated = f"step_ego() at step {step} changed the world it was given"
        after = domain.step(world, control)
        if not out.mutated and not np.array_equal(domain.features(world), before):
            out.mutated = f"step() at step {step} changed the world it was given"
        if not out.mutated and not np.array_equal(np.asarray(control, dtype=float), given):
            out.mutated = f"step() at step {step} changed the control it was given"
        world = after
        feats.append(domain.features(world))
    out.features = np.array(feats, dtype=float)
    return out


def control_scale_problem(domain: Any, control_shape: tuple[int, ...] | None) -> str | None:
    """What is wrong with a domain's optional ``control_scale`` (one positive number per
    control), or ``None`` (also when it has none)."""
    try:
        scale = getattr(domain, "control_scale", None)
    except Exception as err:  # noqa: BLE001 - a property that raises is the plugin's
        return f"control_scale raised {crash(err)}"
    if scale is None:
        return None
    if callable(scale) or isinstance(scale, str | bytes):
        return (
            f"control_scale is {type(scale).__name__}, not numbers; make it an array (or a "
            "@property returning one) with one positive number per control"
        )
    try:
        values = np.asarray(scale, dtype=float)
    except (TypeError, ValueError):
        return f"control_scale is {type(scale).__name__}, not numbers"
    if values.ndim != 1 or (control_shape is not None and values.shape != control_shape):
        size = f"{control_shape[0]} " if control_shape else ""
        return f"control_scale has shape {values.shape}; give {size}numbers, one per control"
    if not (np.isfinite(values).all() and (values > 0).all()):
        return f"control_scale is {values.tolist()}; every number must be positive and finite"
    return None
