"""``qlap plugins`` and ``qlap scenarios``: what is installed and what ships."""

from __future__ import annotations

from typing import Annotated

import typer

from qlap_cli import assemble, plugins
from qlap_cli.cli.common import echo_json, make_console, user_errors


@user_errors
def plugins_command(
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of a table.")] = False,
) -> None:
    """List installed plugins and the domains, backends, updaters and humans each registered."""
    summaries = plugins.plugin_summaries()
    if as_json:
        echo_json(summaries)
        return
    from rich.table import Table

    table = Table(title="qlap plugins")
    for column in ("plugin", "version", "domains", "backends", "updaters", "humans"):
        table.add_column(column)
    for s in summaries:
        name = s["name"] + (" (built-in)" if s["builtin"] else "")
        table.add_row(
            name,
            s["version"] or "",
            *(", ".join(s[k]) for k in ("domains", "backends", "updaters", "humans")),
        )
    make_console().print(table)


@user_errors
def scenarios_command(
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of a table.")] = False,
) -> None:
    """List the built-in scenarios: their short names, domains, features and utterances."""
    rows = []
    for name in assemble.builtin_scenarios():
        scn = assemble.scenario(name)
        rows.append(
            {
                "name": name,
                "title": scn.title,
                "domain": scn.domain,
                "features": list(scn.feature_names),
                "utterances": list(scn.utterances),
                "path": str(scn.path),
            }
        )
    if as_json:
        echo_json(rows)
        return
    from rich.table import Table

    table = Table(title="built-in scenarios (use the name wherever a scenario path goes)")
    for column in ("name", "title", "domain", "features"):
        table.add_column(column)
    for row in rows:
        table.add_row(row["name"], row["title"], row["domain"], ", ".join(row["features"]))
    make_console().print(table)
