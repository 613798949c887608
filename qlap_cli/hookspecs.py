"""The hooks a qlap plugin can implement. Argument names are API: never rename them.

Each ``register_*`` hook is handed a ``register`` callback; ``docs/plugins.md`` describes
them, ``docs/domains.md`` the contract a domain keeps.
"""

from __future__ import annotations

from pluggy import HookimplMarker, HookspecMarker

hookspec = HookspecMarker("qlap")
hookimpl = HookimplMarker("qlap")


@hookspec
def register_domains(register):
    """Register simulated domains.

    ``register(name, factory, *, features=(), extra=None, cost=None, description="")``:
    ``factory`` is a class with ``from_scenario(scenario)`` or a callable
    ``factory(scenario) -> Domain``, or a ``"module:attr"`` string imported on first use;
    ``features`` lists the feature names the domain computes (checked when a scenario loads,
    without importing the simulator); ``extra`` names the pip extra it needs; ``cost`` maps
    the scenario fields whose product is one step's planning work to their defaults (e.g.
    ``{"simulation.planner.horizon": 5}``), for qlap's estimate of an episode's cost.
    """


@hookspec
def register_llm_backends(register):
    """Register language backends.

    ``register(name, factory, *, extra=None, description="")``: ``factory(**settings)`` returns
    a :class:`qlap_cli.backends.LanguageBackend`; settings are ``model``, ``api_base`` and the
    backend's own options.
    """


@hookspec
def register_updaters(register):
    """Register learning rules.

    ``register(name, updater, *, description="")``: ``updater`` is a
    :class:`qlap_cli.updaters.Updater` whose ``name`` is ``name``.
    """


@hookspec
def register_scenarios(register):
    """Register scenario files under short names.

    ``register(name, path, *, description="")``: ``name`` like ``"point/slow-zone"`` (what
    ``qlap scenarios`` lists and every command accepts), ``path`` the YAML file (a path or an
    ``importlib.resources`` file shipped as package data).
    """


@hookspec
def register_humans(register):
    """Register simulated human models.

    ``register(name, model, *, description="")``: ``model`` is a
    :class:`qlap_cli.humans.HumanModel` or a ``"module:attr"`` string naming one.
    """


@hookspec
def register_commands(app):
    """Add commands to the ``qlap`` typer app (``@app.command()`` or ``app.add_typer``)."""
