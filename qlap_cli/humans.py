"""The interface of a simulated human model, and building the :class:`~qlap_cli.episode.Person`
a run or a sweep uses from a :class:`~qlap_cli.scenario.HumanSpec`.

A model is registered through the ``register_humans`` hook (the built-ins live in the
``qlap_humans`` plugin). Its factory gets a :class:`HumanContext` (the scenario, the domain, the
run's seed and utterance, the checked parameters and a ``numpy.random.Generator``) and returns
a Person. All of a person's randomness comes from that generator, which is seeded from the
episode's seed and the model's name: an episode is reproducible from its seed, and every method
in a sweep meets the same person.
"""

from __future__ import annotations

import dataclasses
import zlib

import numpy as np

from qlap_cli.domain import Domain
from qlap_cli.episode import Person
from qlap_cli.errors import PluginError, QlapError
from qlap_cli.fields import ErrorFactory, FieldReader
from qlap_cli.human_model import HumanContext, HumanModel
from qlap_cli.plugins import humans as registered_humans
from qlap_cli.scenario import HumanSpec, Scenario


def model(name: str) -> HumanModel:
    """The registered model called ``name`` (a :class:`PluginError` lists the choices)."""
    return registered_humans().get(name).load()


def resolve(spec: HumanSpec, scn: Scenario, error: ErrorFactory) -> HumanSpec:
    """``spec`` with every parameter of its model filled in (defaults for those not given),
    each checked; a bad one raises ``error(parameter, message)``."""
    try:
        found = model(spec.name)
    except PluginError as err:
        raise error("name", str(err)) from None
    declared = {p.name: p for p in found.params}
    reader = FieldReader(error)
    for key in spec.params:
        if key not in declared:
            choices = ", ".join(declared) or "none"
            raise error(key, f"is not a parameter of the {spec.name} human; it has: {choices}")
    full = {
        name: reader.declared(spec.params[name], name, p) if name in spec.params else p.default
        for name, p in declared.items()
    }
    return dataclasses.replace(spec, params=full)


def scenario_human(scn: Scenario) -> Scenario:
    """``scn`` with its ``human:`` block checked against the registered model."""
    human = resolve(scn.human, scn, lambda key, msg: scn.error(f"human.{key}", msg))
    return dataclasses.replace(scn, human=human)


def option(name: str, scn: Scenario, flag: str = "--human") -> HumanSpec:
    """The person ``--human NAME`` picks for ``scn``: that model at its defaults, in place of
    the scenario's ``human:`` block (where parameters are set)."""
    return resolve(HumanSpec(name=name.strip()), scn, lambda _, msg: QlapError(f"{flag}: {msg}"))


def rng_for(seed: int, name: str) -> np.random.Generator:
    """The person's generator: from the episode's seed and the model's name, so two models
    draw independently and each draws the same in every method's episode."""
    return np.random.default_rng([seed, zlib.crc32(name.encode("utf-8"))])


def build(
    spec: HumanSpec, scn: Scenario, domain: Domain, *, seed: int, utterance: str | None
) -> Person:
    """The person ``spec`` describes (already :func:`resolve`-d) for one episode."""
    found = model(spec.name)
    context = HumanContext(
        scenario=scn,
        domain=domain,
        seed=seed,
        utterance=utterance,
        params=dict(spec.params),
        rng=rng_for(seed, spec.name),
    )
    return found.build(context)
