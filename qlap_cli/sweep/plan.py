"""The grid of a sweep: every (scenario, method, setting, utterance, seed) as one :class:`Job`.

A *setting* is one point of the sweep's extra :class:`Axis` values (``--human``, ``--set``,
``--tune``): each axis names a key and the values it takes, for every rule or only some. Rules
that use no language run once per (scenario, setting, seed) and are reported under every
utterance; so does every rule with a simulated person who chooses their own words (reported
under :data:`OWN_WORDS`). Each job carries a fingerprint of what its numbers depend on, so a
resumed sweep re-runs what changed.
"""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from qlap_cli.errors import QlapError
from qlap_cli.fields import load_yaml, short
from qlap_cli.scenario import utterance_problem

# The authors' seed derivation (numpy legacy generator seeded 859): --seed-list paper gives
# their five.
PAPER_SEED_BASE = 859
PAPER_SEED_COUNT = 5


def paper_seeds(n: int) -> list[int]:
    """The first ``n`` seeds of the authors' sweep (n = 5 gives 674346514, 471280259, ...)."""
    return [int(s) for s in np.random.RandomState(PAPER_SEED_BASE).randint(0, 10**9, n)]


#: What ``--utterances`` gives the grid: ``None`` (each scenario's own list), one list for every
#: scenario, or a function from a scenario to its list (a paraphrase bank).
Utterances = list[str] | Callable[[Any], list[str]] | None


def read_utterances(spec: str) -> Utterances:
    """``paper`` (``None``: each scenario's own list), ``paraphrases`` (the shipped bank,
    rendered per scenario), or a file: a paraphrase bank (YAML with ``levels:``), a YAML list
    or a text file of utterances, one a line."""
    from qlap_cli import paraphrases

    if spec == "paper":
        return None
    if spec == "paraphrases":
        bank = paraphrases.shipped()
        return functools.partial(paraphrases.utterances_for, bank)
    path = Path(spec)
    if not path.is_file():
        raise QlapError(
            f"--utterances {spec}: no such file; pass 'paper', 'paraphrases' or a .txt/.yaml file"
        )
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as err:
        raise QlapError(
            f"--utterances {spec}: is not UTF-8 text (byte 0x{err.object[err.start]:02x} at "
            f"offset {err.start}); save it as UTF-8"
        ) from None
    except OSError as err:
        raise QlapError(f"--utterances {spec}: cannot read the file ({err.strerror})") from None
    if path.suffix.lower() in (".yaml", ".yml"):
        try:
            data = load_yaml(text)
        except (yaml.YAMLError, RecursionError) as err:
            detail = getattr(err, "problem", None) or err
            raise QlapError(f"--utterances {spec}: not valid YAML ({detail})") from None
        if isinstance(data, dict) and "levels" in data:
            bank = paraphrases.read_bank(text, f"--utterances {spec}")
            return functools.partial(paraphrases.utterances_for, bank)
        if not isinstance(data, list) or not all(isinstance(u, str) and u.strip() for u in data):
            raise QlapError(
                f"--utterances {spec}: must be a YAML list of non-empty strings, or a "
                "paraphrase bank (a mapping with levels:, as qlap_prompts/paraphrases.yaml)"
            )
        items = [u.strip() for u in data]
    else:
        items = [line.strip() for line in text.splitlines() if line.strip()]
    if not items:
        raise QlapError(f"--utterances {spec}: the file lists no utterances")
    for number, item in enumerate(items, 1):
        if (problem := utterance_problem(item)) is not None:
            raise QlapError(f"--utterances {spec}: utterance {number} {problem}")
    return list(dict.fromkeys(items))


#: One point of a sweep's axes: (key, value) pairs, in the order the axes were given.
Setting = tuple[tuple[str, Any], ...]

#: The scenario key the ``--human`` axis sets; its value is the sweep's ``human`` column, not
#: part of ``overrides``.
HUMAN = "human"
#: The utterance of rows whose simulated person chose their own words (``misleading``, ...).
OWN_WORDS = "(own words)"


@dataclass(frozen=True)
class Axis:
    """One more dimension of the grid: ``key`` takes each of ``values`` in turn.

    ``methods`` limits the axis to those rules (``--tune``); ``None`` applies it to every rule
    (``--set``). A dotted scenario key (``learning.lr.phri``) overrides the scenario's YAML
    before validation; the worker is where any other kind of key would be given its meaning.
    """

    key: str
    values: tuple[Any, ...]
    methods: frozenset[str] | None = None

    def applies_to(self, method: str) -> bool:
        return self.methods is None or method in self.methods


def parse_axis(text: str, flag: str = "--set", methods: frozenset[str] | None = None) -> Axis:
    """``KEY=V1,V2,...`` as an :class:`Axis`; the values are read as a YAML flow list, so
    ``episode.windows=[[8,17],[20,29]],[[8,13]]`` gives two window lists."""
    key, sep, values_text = text.partition("=")
    key = key.strip()
    example = f"{flag} learning.lr.phri=0.5,1,2"
    if not sep or not key or not values_text.strip():
        raise QlapError(f"{flag} {text!r}: expected KEY=V1,V2,..., e.g. {example}")
    try:
        values = load_yaml(f"[{values_text}]")
    except yaml.YAMLError as err:
        problem = getattr(err, "problem", None)
        if problem is not None and "digits" in problem:  # an integer Python will not read
            raise QlapError(f"{flag} {short(text)}: {problem}") from None
        raise QlapError(
            f"{flag} {short(text)}: the values are not a comma-separated list; quote text that "
            "contains commas"
        ) from None
    unique = {label_value(v): v for v in values}
    return Axis(key, tuple(unique.values()), methods)


def parse_tune(text: str, method_names: Sequence[str]) -> Axis:
    """``METHOD:KEY=V1,V2,...`` (``--tune``): an axis for that one rule."""
    method, sep, rest = text.partition(":")
    method = method.strip()
    if not sep or not method:
        raise QlapError(
            f"--tune {text!r}: expected METHOD:KEY=V1,V2,..., "
            "e.g. --tune phri:learning.lr.phri=0.25,0.5,1,2"
        )
    if method not in method_names:
        raise QlapError(
            f"--tune {text!r}: '{method}' is not one of --methods ({', '.join(method_names)})"
        )
    return parse_axis(rest, "--tune", frozenset({method}))


def human_axis(text: str) -> Axis:
    """``--human expert,noisy``: each model replaces the scenario's ``human:`` block at its
    defaults (a later ``--set human.sigma=...`` then sets its parameters)."""
    names = list(dict.fromkeys(n.strip() for n in text.split(",") if n.strip()))
    if not names:
        raise QlapError("--human is empty; give a comma-separated list such as expert,noisy")
    return Axis(HUMAN, tuple({"name": n} for n in names))


def settings_for(axes: Sequence[Axis], method: str) -> list[Setting]:
    """Every setting ``method`` runs at: the product of the axes that apply to it."""
    mine = [a for a in axes if a.applies_to(method)]
    keys = [a.key for a in mine]
    return [
        tuple(zip(keys, combo, strict=True))
        for combo in itertools.product(*(a.values for a in mine))
    ]


def label_value(value: Any) -> str:
    """A value as it appears in the ``overrides`` column (compact JSON; text as it is)."""
    if isinstance(value, str):
        return value
    return json.dumps(value, separators=(",", ":"))


def label(setting: Setting) -> str:
    """The ``overrides`` column of a setting: ``learning.lr.phri=2; learning.k=1.5`` (the
    ``--human`` axis is the ``human`` column instead)."""
    return "; ".join(f"{key}={label_value(value)}" for key, value in setting if key != HUMAN)


def describe(setting: Setting) -> str:
    """A setting as messages name it: ``human=noisy; human.sigma=0.4``."""
    return "; ".join(
        f"{key}={value['name'] if key == HUMAN and isinstance(value, dict) else label_value(value)}"
        for key, value in setting
    )


@dataclass(frozen=True)
class Job:
    """One episode to run; ``utterance`` is ``None`` for rules that use no language."""

    scenario: str
    scenario_path: str
    method: str
    utterance: str | None
    seed: int
    reported_under: tuple[str, ...]
    fingerprint: str = ""
    setting: Setting = ()
    human: str = "expert"

    @property
    def overrides(self) -> str:
        return label(self.setting)


@dataclass(frozen=True)
class SweepSettings:
    backend: str | None
    backend_settings: dict[str, Any]
    regret: bool
    replay_seeds: int = 0


#: Bumped when rows gain or change measures, so a resumed sweep re-runs rows made before.
ROW_FORMAT = 3


def plan(
    scenarios: Sequence[Any],
    methods: Sequence[Any],
    utterances: Utterances,
    seeds: Sequence[int] | int,
    settings: SweepSettings | None = None,
    *,
    axes: Sequence[Axis] = (),
) -> list[Job]:
    """All episodes of a sweep, language-free rules once per (scenario, setting, seed).

    ``seeds`` is a list for every scenario, or a count N: each scenario's own seed and the
    N − 1 after it. Each job carries a fingerprint of what its numbers depend on (the
    scenario file's bytes, the setting, what the rows measure (regret, replays), the code of
    qlap, the domain, the rule and the backend, the plugins' versions, and for language rules
    the backend, model and server), so a rerun after a change re-runs the episodes it changed
    instead of keeping stale rows.
    """
    from qlap_cli.provenance import code_fingerprint

    settings = settings or SweepSettings(backend=None, backend_settings={}, regret=False)
    model = settings.backend_settings.get("model")
    api_base = settings.backend_settings.get("api_base")
    measures = f"{ROW_FORMAT}:{settings.regret}:{settings.replay_seeds}"
    jobs = []
    for scn in scenarios:
        codes: dict[tuple[str, str | None, str], str] = {}
        if callable(utterances):
            words = utterances(scn)
        else:
            words = utterances if utterances is not None else list(scn.utterances)
        content = Path(scn.path).read_bytes() if scn.path else b""
        chosen = settings.backend or scn.llm.backend
        server = api_base or scn.llm.api_base or ""
        lm = f"{chosen}:{model or scn.llm.model or ''}@{server}"
        own = [scn.seed + i for i in range(seeds)] if isinstance(seeds, int) else list(seeds)
        for upd in methods:
            for setting in settings_for(axes, upd.name):
                person, own_words = _person(scn, setting)
                key = (upd.name, chosen if upd.uses_language else None, person.name)
                if key not in codes:
                    codes[key] = code_fingerprint(scn.domain, upd, key[1], person.name)
                code = codes[key]
                mark = _fingerprint(
                    content,
                    upd.name,
                    lm if upd.uses_language else "",
                    code,
                    label(setting),
                    measures,
                    json.dumps(person.as_dict(), sort_keys=True, default=str),
                )
                said = [OWN_WORDS] if own_words else words
                for seed in own:
                    at = (scn.name, str(scn.path), upd.name)
                    if upd.uses_language and not own_words:
                        jobs += [Job(*at, u, seed, (u,), mark, setting, person.name) for u in said]
                    else:
                        jobs.append(Job(*at, None, seed, tuple(said), mark, setting, person.name))
    return jobs


def _person(scn: Any, setting: Setting) -> tuple[Any, bool]:
    """The simulated person of ``scn`` at ``setting`` (its ``human:`` block, or what the
    setting makes of it) and whether they choose their own words."""
    from qlap_cli import assemble, humans

    touched = any(key == HUMAN or key.startswith(f"{HUMAN}.") for key, _ in setting)
    person = assemble.scenario(scn.path, setting).human if touched else scn.human
    return person, humans.model(person.name).own_words


def _fingerprint(content: bytes, *parts: str) -> str:
    digest = hashlib.sha256(content)
    for part in parts:
        digest.update(f"\0{part}".encode("utf-8", "surrogatepass"))
    return digest.hexdigest()[:12]
