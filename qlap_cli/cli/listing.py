"""``qlap plugins`` and ``qlap scenarios``: what is installed and what ships."""

from __future__ import annotations

from typing import Annotated

import typer

from qlap_cli import assemble, plugins
from qlap_cli.cli.common import echo_json, make_console, user_errors
from qlap_cli.errors import QlapError
from qlap_cli.terminal import inert


@user_errors
def plugins_command(
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of a table.")] = False,
    check: Annotated[
        bool,
        typer.Option(
            "--check",
            help="Also build and step every domain from a scenario of its own: same seed twice "
            "gives the same features, step() leaves its inputs alone, features are in scale.",
        ),
    ] = False,
) -> None:
    """List installed plugins (distribution, version, description) and every domain, backend,
    rule, human model and scenario they registered. A plugin that was skipped says why."""
    summaries = plugins.plugin_summaries()
    if check:
        _check_domains(as_json)
        return
    if as_json:
        echo_json(summaries)
        return
    from rich.table import Table
    from rich.text import Text

    console = make_console()
    table = Table(title="qlap plugins (QLAP_LOAD_PLUGINS takes the plugin or distribution name)")
    for column in ("plugin", "distribution", "version", "description"):
        table.add_column(column)
    for s in summaries:
        about: str | Text = s["description"]
        if s["status"] != "ok":
            about = Text(inert(f"skipped: {s['problem']}"), style="red")
        name = s["name"] + (" (built-in)" if s["builtin"] else "")
        table.add_row(name, s["distribution"] or "", s["version"] or "", about)
    console.print(table)
    names = Table(title="what they registered (scenarios: see qlap scenarios)")
    for column in ("kind", "name", "plugin", "description"):
        names.add_column(column)
    for s in summaries:
        for entry in s["registered"]:
            if entry["kind"] != "scenario":
                names.add_row(entry["kind"], entry["name"], s["name"], entry["description"])
    console.print(names)


def _check_domains(as_json: bool) -> None:
    checks = assemble.domain_checks()
    if as_json:
        echo_json(checks)
    else:
        console = make_console()
        for c in checks:
            where = f" ({c['scenario']})" if c["scenario"] else ""
            said = c["status"] + (f": {c['error']}" if c["error"] else "")
            console.print(f"domain {c['domain']}{where}: {said}", style=_STYLES[c["status"]])
    failed = [c["domain"] for c in checks if c["status"] == "failed"]
    if failed:
        raise QlapError(f"qlap plugins --check: the {', '.join(failed)} domain check failed")


_STYLES = {"ok": "green", "failed": "red", "unchecked": "yellow"}


@user_errors
def scenarios_command(
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of a table.")] = False,
) -> None:
    """List the registered scenarios (qlap's and plugins'): their short names, domains,
    features and utterances. Every command accepts the short name."""
    rows = []
    registry = plugins.scenarios()
    for name in assemble.registered_scenarios():
        try:
            scn = assemble.scenario(name)
        except QlapError as err:
            plugins.warn(f"scenario '{name}' of plugin '{registry.get(name).plugin}': {err}")
            continue
        rows.append(
            {
                "name": name,
                "title": scn.title,
                "domain": scn.domain,
                "plugin": registry.get(name).plugin,
                "features": list(scn.feature_names),
                "utterances": list(scn.utterances),
                "path": str(scn.path),
            }
        )
    if as_json:
        echo_json(rows)
        return
    from rich.table import Table

    table = Table(title="scenarios (use the name wherever a scenario path goes)")
    for column in ("name", "title", "domain", "plugin", "features"):
        table.add_column(column)
    for row in rows:
        table.add_row(
            *(row[k] for k in ("name", "title", "domain", "plugin")),
            ", ".join(row["features"]),
        )
    make_console().print(table)
