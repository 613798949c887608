"""Scenario files: YAML in, a validated, immutable :class:`Scenario` out.

The core validates everything every domain shares (features, weights, learning parameters,
episode windows, language settings). The domain-specific ``simulation:`` block is kept as a
plain mapping and validated by the domain plugin when a simulation is built, so reading a
scenario never imports a simulator.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from qlap_cli.errors import ScenarioError
from qlap_cli.fields import FieldReader, describe, load_yaml, short

SCHEMA_VERSION = 1

TOP_LEVEL_KEYS = {
    "schema_version": "the scenario format version (1)",
    "name": "short name, e.g. C",
    "title": "human-readable title",
    "domain": "domain plugin name, e.g. driving",
    "environment": "one-paragraph environment description given to the language model",
    "seed": "default seed",
    "utterance": "default utterance of the simulated human",
    "utterances": "list of utterances for sweeps",
    "features": "list of features (name, description, words, hazard)",
    "weights": "initial, ground_truth and optional demonstrator weights",
    "learning": "update-rule parameters",
    "episode": "steps and intervention windows",
    "llm": "language backend settings",
    "simulation": "domain-specific simulation settings",
    "human": "the simulated person who corrects the robot: a model name, or name and parameters",
    "example_correction": "a representative correction (dphi) that qlap parse uses by default",
    "notes": "free text",
}
FEATURE_KEYS = ("name", "description", "words", "hazard")
#: The one ``learning:`` key the core reads itself: per-rule learning rates.
RATES = "lr"
#: What a learning rule's ``lr`` falls back to when the scenario gives it none: the parameter
#: of this name if a rule declares it (QuickLAP's α), else 1.
FALLBACK_RATE = ("alpha", 1.0)
WEIGHT_KEYS = ("initial", "ground_truth", "demonstrator")
LLM_KEYS = ("backend", "model", "api_base")

#: The longest utterance qlap interprets, in characters. A spoken or typed correction is a
#: sentence or two; text far beyond that is a pasted file, and sending it costs the model's
#: whole context. Longer words are refused before anything runs (docs/reliability.md).
UTTERANCE_LIMIT = 2_000


def utterance_problem(text: str) -> str | None:
    """Why ``text`` cannot be an utterance (it is too long), or ``None`` when it can."""
    if len(text) > UTTERANCE_LIMIT:
        return (
            f"is {len(text):,} characters long; an utterance may have at most "
            f"{UTTERANCE_LIMIT:,} (shorten it)"
        )
    return None


@dataclass(frozen=True)
class FeatureSpec:
    """What a feature means, in words a person and a language model can use.

    ``hazard`` marks features that measure distance to something to keep away from: a larger
    weight makes the robot keep further away.
    """

    name: str
    description: str
    words: tuple[str, ...] = ()
    hazard: bool = False


@dataclass(frozen=True)
class LearningParams:
    """The scenario's ``learning:`` block.

    ``lr`` holds per-rule learning rates (``learning.lr.phri``); a rule without one uses α
    (``alpha``, as the paper's equations do), or 1 when no rule declares α. ``extra`` holds
    the parameters the installed rules declare (:class:`qlap_cli.updaters.Param`; QuickLAP's
    ``alpha``, ``k``, ``eps_prior``, ``eps_var``, ``p``, ``cap``, ``reference_eps`` among
    them), each the scenario's value or the declared default, read as ``params["alpha"]`` or
    ``params.alpha``.
    """

    lr: Mapping[str, float] = field(default_factory=dict)
    extra: Mapping[str, Any] = field(default_factory=dict)

    def rate(self, method: str) -> float:
        """The learning rate of ``method``, falling back to ``alpha`` (else 1)."""
        name, default = FALLBACK_RATE
        return float(self.lr.get(method, self.extra.get(name, default)))

    def __getitem__(self, name: str) -> Any:
        """A rule's declared parameter (its default when the scenario does not set it)."""
        try:
            return self.extra[name]
        except KeyError:
            raise KeyError(
                f"learning parameter '{name}' is not declared by any installed rule; declare it "
                "with Updater(params=(Param(...),)) and load the scenario with "
                "qlap_cli.api.load_scenario"
            ) from None

    def __getattr__(self, name: str) -> Any:
        # Only reached for names that are not fields: a declared parameter, as an attribute.
        if name.startswith("_") or name in CONTAINERS:
            raise AttributeError(name)
        try:
            return self[name]
        except KeyError as err:
            raise AttributeError(err.args[0]) from None

    def as_dict(self) -> dict[str, Any]:
        return {**self.extra, RATES: dict(self.lr)}


#: LearningParams fields that are not parameters themselves.
CONTAINERS = (RATES, "extra")


@dataclass(frozen=True)
class RuleCatalog:
    """What the installed rules tell the scenario loader: their names (the keys ``learning.lr``
    may use) and the parameters they declare, each with the rule that declares it."""

    names: tuple[str, ...]
    params: Mapping[str, Any] = field(default_factory=dict)
    owners: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class EpisodeSpec:
    """Length of an episode and its intervention windows (1-based, inclusive steps)."""

    steps: int = 440
    windows: tuple[tuple[int, int], ...] = ((45, 55), (85, 95), (125, 135), (165, 175))


@dataclass(frozen=True)
class LLMSpec:
    backend: str = "mock"
    model: str | None = None
    api_base: str | None = None


@dataclass(frozen=True)
class HumanSpec:
    """Which simulated person corrects the robot (a model registered through
    ``register_humans``) and its parameters, as the ``human:`` block or ``--human`` gives them."""

    name: str = "expert"
    params: Mapping[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, **self.params}


@dataclass(frozen=True)
class Scenario:
    path: Path | None
    name: str
    title: str
    domain: str
    environment: str
    seed: int
    utterance: str
    utterances: tuple[str, ...]
    features: tuple[FeatureSpec, ...]
    initial_weights: np.ndarray
    ground_truth: np.ndarray
    demonstrator: np.ndarray
    learning: LearningParams
    episode: EpisodeSpec
    llm: LLMSpec
    simulation: Mapping[str, Any]
    #: ΔΦ of a representative correction (``qlap parse`` uses it when given no ``--dphi``).
    example_correction: np.ndarray | None = None
    human: HumanSpec = field(default_factory=HumanSpec)

    @property
    def feature_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.features)

    def error(self, field_name: str, message: str) -> ScenarioError:
        """A :class:`ScenarioError` that names this scenario's file and ``field_name``."""
        return ScenarioError(self.path, field_name, message)

    def weights_dict(self, weights: np.ndarray) -> dict[str, float]:
        return {n: float(w) for n, w in zip(self.feature_names, weights, strict=True)}


FeatureLookup = Callable[[str], Sequence[str] | None]
#: Dotted scenario keys and the values they take instead of the file's (``--set``).
Overrides = Sequence[tuple[str, Any]]


def load_scenario(
    path: str | Path,
    *,
    domain_features: FeatureLookup | None = None,
    rules: RuleCatalog | None = None,
    overrides: Overrides = (),
) -> Scenario:
    """Read and validate a scenario file, with ``overrides`` applied to the parsed YAML first
    (so an overridden value is checked exactly like one written in the file).

    ``domain_features(domain)`` gives the feature names a domain computes (or ``None`` if it does
    not say); a listed feature the domain does not have is then an error at load time. It may
    raise ``ValueError`` for an unknown domain. ``rules`` lets ``learning:`` hold the rules'
    declared parameters and checks ``learning.lr`` keys against the rules' names.
    """
    path = Path(path)
    if not path.exists():
        raise ScenarioError(
            path,
            None,
            "no such file; pass the path of a scenario .yaml or a name qlap scenarios lists",
        )
    try:
        raw = load_yaml(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else None
        raise ScenarioError(
            path, where, f"not valid YAML ({getattr(err, 'problem', None) or err})"
        ) from None
    except RecursionError:
        raise ScenarioError(path, None, "not valid YAML (nested too deeply)") from None
    except UnicodeDecodeError as err:
        raise ScenarioError(
            path,
            None,
            f"is not UTF-8 text (byte 0x{err.object[err.start]:02x} at offset "
            f"{err.start}); save it as UTF-8",
        ) from None
    except OSError as err:
        raise ScenarioError(path, None, f"cannot read the file ({err.strerror})") from None
    if overrides:
        raw = apply_overrides(raw, overrides, path=path)
    return parse_scenario(raw, path=path, domain_features=domain_features, rules=rules)


def apply_overrides(raw: Any, overrides: Overrides, *, path: Path | None = None) -> Any:
    """A copy of the parsed YAML ``raw`` with each dotted key (``learning.lr.phri``) set to its
    value; missing mappings on the way are created, and validation is left to the loader."""
    if not isinstance(raw, Mapping):
        return raw
    out = copy.deepcopy(raw)
    for key, value in overrides:
        parts = key.split(".")
        if not all(p.strip() for p in parts):
            raise ScenarioError(path, key, "is not a dotted scenario key like learning.lr.phri")
        node = out
        for depth, part in enumerate(parts[:-1]):
            if node.get(part) is None:
                node[part] = {}
            node = node[part]
            if not isinstance(node, dict):
                where = ".".join(parts[: depth + 1])
                raise ScenarioError(path, where, f"is not a mapping, so it has no key {key!r}")
        node[parts[-1]] = copy.deepcopy(value)
    return out


def parse_scenario(
    raw: Any,
    *,
    path: Path | None = None,
    domain_features: FeatureLookup | None = None,
    rules: RuleCatalog | None = None,
) -> Scenario:
    """Validate an already-parsed YAML mapping (see :func:`load_scenario`)."""
    v = _Validator(path)
    top = v.mapping(raw, None, tuple(TOP_LEVEL_KEYS))
    version = top.get("schema_version", SCHEMA_VERSION)
    if version != SCHEMA_VERSION:
        raise v.error(
            "schema_version", f"is {short(version)}; this qlap reads version {SCHEMA_VERSION}"
        )

    domain = v.string(v.required(top, "domain"), "domain")
    known = None
    if domain_features is not None:
        try:
            known = domain_features(domain)
        except ValueError as err:
            raise v.error("domain", str(err)) from None
    features = v.features(v.required(top, "features"), known)
    names = tuple(f.name for f in features)
    weights = v.mapping(v.required(top, "weights"), "weights", WEIGHT_KEYS)
    initial = v.weight_vector(v.required(weights, "initial", "weights"), names, "weights.initial")
    truth_raw = v.required(weights, "ground_truth", "weights")
    truth = v.weight_vector(truth_raw, names, "weights.ground_truth")
    if not np.any(truth):
        raise v.error(
            "weights.ground_truth",
            "is all zeros, which has no direction to measure the NMSE against; give at least "
            "one non-zero weight",
        )
    demo = truth
    if weights.get("demonstrator") is not None:
        demo = v.weight_vector(weights["demonstrator"], names, "weights.demonstrator")

    episode = v.episode(top.get("episode", {}))
    utterances = tuple(v.string_list(top.get("utterances", []), "utterances"))
    utterance = v.string(top.get("utterance", utterances[0] if utterances else ""), "utterance")
    if not utterance.strip():
        raise v.error("utterance", "is missing or empty; give the simulated human's words")
    for where, text in [
        ("utterance", utterance),
        *((f"utterances[{i}]", u) for i, u in enumerate(utterances)),
    ]:
        if (problem := utterance_problem(text)) is not None:
            raise v.error(where, problem)
    simulation = top.get("simulation", {})
    v.mapping(simulation, "simulation")
    example = None
    if top.get("example_correction") is not None:
        block = v.mapping(top["example_correction"], "example_correction", ("dphi",))
        example = v.weight_vector(
            v.required(block, "dphi", "example_correction"),
            names,
            "example_correction.dphi",
            complete=False,
        )
    return Scenario(
        path=path,
        name=v.string(top.get("name", path.stem if path else "scenario"), "name"),
        title=v.string(top.get("title", top.get("name", "")), "title"),
        domain=domain,
        environment=v.string(top.get("environment", ""), "environment"),
        seed=v.integer(top.get("seed", 0), "seed", minimum=0),
        utterance=utterance,
        utterances=utterances or (utterance,),
        features=features,
        initial_weights=initial,
        ground_truth=truth,
        demonstrator=demo,
        learning=v.learning(top.get("learning", {}), rules),
        episode=episode,
        llm=v.llm(top.get("llm", {})),
        simulation=simulation,
        example_correction=example,
        human=v.human(top.get("human", "expert")),
    )


class _Validator(FieldReader):
    """The core's part of a scenario: features, weights, learning, episode, language."""

    def __init__(self, path: Path | None) -> None:
        super().__init__(lambda name, message: ScenarioError(path, name, message))

    def string_list(self, value: Any, name: str) -> list[str]:
        if not isinstance(value, list):
            raise self.error(name, f"must be a list of text, not {describe(value)}")
        return [self.string(item, f"{name}[{i}]") for i, item in enumerate(value)]

    def features(self, value: Any, known: Sequence[str] | None) -> tuple[FeatureSpec, ...]:
        if not isinstance(value, list) or not value:
            raise self.error("features", "must be a non-empty list of features")
        specs: list[FeatureSpec] = []
        for i, item in enumerate(value):
            where = f"features[{i}]"
            item = self.mapping(item, where, FEATURE_KEYS)
            name = self.string(self.required(item, "name", where), f"{where}.name")
            if known is not None and name not in known:
                raise self.error(
                    f"{where}.name",
                    f"feature '{name}' is not one this domain has; choose from {', '.join(known)}",
                )
            if any(s.name == name for s in specs):
                raise self.error(f"{where}.name", f"feature '{name}' is listed twice")
            hazard = self.boolean(item.get("hazard", False), f"{where}.hazard")
            specs.append(
                FeatureSpec(
                    name=name,
                    description=self.string(item.get("description", ""), f"{where}.description"),
                    words=tuple(self.string_list(item.get("words", []), f"{where}.words")),
                    hazard=hazard,
                )
            )
        return tuple(specs)

    def weight_vector(
        self, value: Any, names: tuple[str, ...], name: str, *, complete: bool = True
    ) -> np.ndarray:
        """One number per feature; with ``complete=False`` a feature left out is 0."""
        if isinstance(value, Mapping):
            for key in value:
                if key not in names:
                    raise self.error(
                        f"{name}.{key}", f"is not a feature of this scenario ({', '.join(names)})"
                    )
            missing = [n for n in names if n not in value]
            if missing and complete:
                raise self.error(name, f"has no weight for {', '.join(missing)}")
            items = [self.number(value.get(n, 0.0), f"{name}.{n}") for n in names]
        elif isinstance(value, list):
            if len(value) != len(names):
                raise self.error(
                    name, f"has {len(value)} weights but the scenario has {len(names)} features"
                )
            items = [self.number(x, f"{name}[{i}]") for i, x in enumerate(value)]
        else:
            raise self.error(name, f"must map each feature to a number, not {describe(value)}")
        return np.array(items, dtype=float)

    def learning(self, value: Any, rules: RuleCatalog | None) -> LearningParams:
        """``lr`` and the installed rules' declared parameters, each checked against its
        declaration; without ``rules`` (a scenario read apart from the plugins), any number."""
        if rules is None:
            value = self.mapping(value, "learning")
        else:
            value = self.mapping(value, "learning", [RATES, *rules.params])
        lr: dict[str, float] = {}
        declared = dict(rules.params) if rules is not None else {}
        extra = {name: param.default for name, param in declared.items()}
        for key, item in value.items():
            if key == RATES:
                lr = self.rates(item, rules)
            elif key in declared:
                extra[key] = self.rule_param(item, declared[key], rules.owners.get(key, "?"))
            elif isinstance(item, bool):
                extra[key] = item
            else:
                extra[key] = self.number(item, f"learning.{key}")
        return LearningParams(lr=lr, extra=extra)

    def rates(self, value: Any, rules: RuleCatalog | None) -> dict[str, float]:
        lr = self.mapping(value, "learning.lr")
        for method in lr:
            if rules is not None and method not in rules.names:
                raise self.error(
                    f"learning.lr.{method}",
                    f"no installed rule is called '{method}'; choose from "
                    f"{', '.join(sorted(rules.names))}",
                )
        return {str(m): self.number(x, f"learning.lr.{m}", minimum=0.0) for m, x in lr.items()}

    def rule_param(self, value: Any, param: Any, owner: str) -> Any:
        where = f"learning.{param.name}"
        try:
            return self.declared(value, where, param)
        except ScenarioError as err:
            raise self.error(where, f"{err.message} (a parameter of rule '{owner}')") from None

    def episode(self, value: Any) -> EpisodeSpec:
        value = self.mapping(value, "episode", ("steps", "windows"))
        default = EpisodeSpec()
        steps = self.integer(value.get("steps", default.steps), "episode.steps", minimum=1)
        raw_windows = value.get("windows", [list(w) for w in default.windows])
        if not isinstance(raw_windows, list) or not raw_windows:
            raise self.error("episode.windows", "must be a non-empty list of [start, end] steps")
        windows: list[tuple[int, int]] = []
        for i, w in enumerate(raw_windows):
            where = f"episode.windows[{i}]"
            if not isinstance(w, list) or len(w) != 2:
                raise self.error(where, "must be a pair [start, end] of 1-based steps")
            start = self.integer(w[0], f"{where}[0]", minimum=1)
            end = self.integer(w[1], f"{where}[1]", minimum=start)
            if end + 1 > steps:
                raise self.error(
                    where,
                    f"ends at step {end}, but the update after it needs step {end + 1} "
                    f"and the episode has {steps} steps",
                )
            if windows and start <= windows[-1][1] + 1:
                raise self.error(where, "must start after the previous window's update step")
            windows.append((start, end))
        return EpisodeSpec(steps=steps, windows=tuple(windows))

    def human(self, value: Any) -> HumanSpec:
        """``expert`` or ``{name: noisy, sigma: 0.5}``; the model's own parameters are checked
        against the registered model when the scenario is assembled (qlap_cli.humans)."""
        if isinstance(value, str):
            return HumanSpec(name=value)
        if not isinstance(value, Mapping):
            raise self.error(
                "human",
                f"must be a human model's name (e.g. noisy) or a mapping with its name and "
                f"parameters, not {describe(value)}",
            )
        name = self.string(self.required(value, "name", "human"), "human.name")
        params = {}
        for key, item in value.items():
            if key == "name":
                continue
            if isinstance(item, Mapping | list):
                raise self.error(f"human.{key}", f"must be a number or text, not {describe(item)}")
            params[str(key)] = item
        return HumanSpec(name=name, params=params)

    def llm(self, value: Any) -> LLMSpec:
        value = self.mapping(value, "llm", LLM_KEYS)
        out = {}
        for key in LLM_KEYS:
            if value.get(key) is not None:
                out[key] = self.string(value[key], f"llm.{key}")
        return LLMSpec(**out)
