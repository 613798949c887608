"""``qlap run``: one closed-loop episode with one learning rule."""

from __future__ import annotations

from typing import Annotated, Any

import typer

from qlap_cli import assemble, plugins
from qlap_cli.cli.common import (
    DEFAULT_BACKEND,
    BackendChoice,
    RegretOpt,
    ReplaySeedsOpt,
    backend_options,
    echo_json,
    make_console,
    print_warning,
    user_errors,
    utterance_argument,
)
from qlap_cli.errors import QlapError
from qlap_cli.progress import EpisodeProgress


@user_errors
@backend_options
def run_command(
    scenario: Annotated[
        str | None,
        typer.Argument(
            help="Scenario YAML (a path, or a name from `qlap scenarios`); default driving/c "
            "or QLAP_DEFAULT_SCENARIO.",
            show_default=False,
        ),
    ] = None,
    method: Annotated[
        str, typer.Option("--method", "-m", help="Learning rule (see `qlap plugins`).")
    ] = "quicklap",
    backend: BackendChoice = DEFAULT_BACKEND,
    utterance: Annotated[
        str | None,
        typer.Option(
            "--utterance",
            "-u",
            help="What the human says (default: the scenario's; '' for silent corrections).",
        ),
    ] = None,
    human: Annotated[
        str | None,
        typer.Option(
            "--human",
            help="Simulated person who corrects (default: the scenario's human:, else expert); "
            "see docs/humans.md.",
        ),
    ] = None,
    seed: Annotated[
        int | None, typer.Option("--seed", min=0, help="World seed (default: scenario's).")
    ] = None,
    out: Annotated[
        str | None, typer.Option("--out", help="Directory for result.json and trace.csv.")
    ] = None,
    render: Annotated[
        str | None, typer.Option("--render", help="Draw the episode to a .png (or .gif).")
    ] = None,
    regret: RegretOpt = False,
    replay_seeds: ReplaySeedsOpt = 0,
    allow_fallback: Annotated[
        bool,
        typer.Option(
            "--allow-fallback",
            help="Exit 0 even if some corrections fell back to the physical-only step.",
        ),
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
) -> None:
    """Run one closed-loop episode: the robot drives, the simulated human corrects and speaks,
    the chosen rule learns.

    If the language backend fails on a correction, that update falls back to the physical-only
    step and the result is ``degraded``: the files are written, and the command exits 1 unless
    --allow-fallback is given. A silent correction is no fallback (see docs/humans.md).
    """
    from qlap_cli import humans, outputs, runner
    from qlap_cli.evaluation import episodes_evaluated, evaluate

    if utterance is not None:
        utterance = utterance_argument(utterance, "--utterance")
    if scenario is None:
        scenario = assemble.default_scenario()
        typer.echo(f"no scenario given: running {scenario} (name one to choose another)", err=True)
    scn = assemble.scenario(scenario)
    upd = assemble.updater_option(method, "--method")
    if human is not None and "," in human:
        raise QlapError(
            f"--human {human}: run corrects with one person; compare --human takes a list"
        )
    person = humans.option(human, scn) if human is not None else scn.human
    if utterance is not None and humans.model(person.name).own_words:
        speakers = ", ".join(n for n in plugins.humans().names() if not humans.model(n).own_words)
        raise QlapError(
            f"--utterance: the {person.name} human chooses its own words; drop --utterance or "
            f"pick a human who says it ({speakers})"
        )
    lm = backend.build(scn) if upd.uses_language else None
    out_dir = outputs.output_dir(out) if out else None
    render_path = _render_path(render) if render else None
    episodes = episodes_evaluated(regret=regret, replay_seeds=replay_seeds)
    try:
        dom = assemble.checked_domain(scn)
        with EpisodeProgress(scn.episode.steps * episodes, f"{scn.name} {upd.name}") as advance:
            result = evaluate(
                scn,
                upd,
                lm,
                person,
                domain=dom,
                utterance=utterance,
                seed=seed,
                regret=regret,
                replay_seeds=replay_seeds,
                progress=advance,
            )
    except QlapError as err:
        # The failed result is written like any other, so a script sees why.
        failed = runner.failed_result(scn, upd.name, lm, seed, err, human=person.as_dict())
        if out_dir is not None:
            outputs.write_json(out_dir / "result.json", failed)
        if as_json:
            echo_json(failed)
        raise
    data = result.as_dict()
    if out_dir is not None:
        outputs.write_json(out_dir / "result.json", data)
        outputs.atomic_write_text(out_dir / "trace.csv", outputs.csv_text(result.trace_rows()))
    if render_path is not None:
        assemble.render(dom, result, render_path)
    if as_json:
        echo_json(data)
    else:
        print_run(data, out_dir, render_path)
    for warning in data["warnings"]:  # on stderr, so also beside --json
        print_warning(warning)
    if data["status"] == runner.FAILED:
        raise QlapError(f"{data['scenario']} {data['method']}: {data['error']}; result not usable")
    if data["fallbacks"] and not allow_fallback:
        updates = len(data["weights_per_update"])
        raise QlapError(
            f"{len(data['fallbacks'])} of {updates} updates fell back to the physical-only step "
            f"(status degraded), so this is not a {data['method']} result; rerun once the "
            f"language backend answers, or pass --allow-fallback to accept it"
        )


def _render_path(render: str):
    from pathlib import Path

    path = Path(render)
    if path.suffix.lower() not in (".png", ".gif"):
        raise QlapError(f"--render {render}: the picture must end in .png or .gif")
    if path.parent and not path.parent.exists():
        raise QlapError(f"--render {render}: the folder {path.parent} does not exist")
    from qlap_cli.outputs import writable

    # Asked now, not after the whole episode has run.
    if not writable(path.parent):
        raise QlapError(
            f"--render {render}: cannot write in the folder {path.parent}; choose one you can "
            "write to"
        )
    return path


def print_run(
    data: dict[str, Any],
    out_dir,
    render_path,
    files: tuple[str, str] = ("result.json", "trace.csv"),
) -> None:
    """The weights after each update, NMSE and what was written (``qlap run`` and sessions)."""
    from rich.table import Table

    console = make_console()
    names = data["features"]
    table = Table(title=f"{data['scenario']} · {data['method']} · seed {data['seed']}")
    table.add_column("feature")
    table.add_column("initial", justify="right")
    for i in range(len(data["weights_per_update"])):
        table.add_column(f"after {i + 1}", justify="right")
    table.add_column("truth", justify="right")
    for j, name in enumerate(names):
        table.add_row(
            name,
            f"{data['weights_initial'][name]:.3f}",
            *(f"{w[j]:.3f}" for w in data["weights_per_update"]),
            f"{data['ground_truth'][name]:.3f}",
        )
    table.add_row("NMSE", "", *(f"{x:.4f}" for x in data["nmse_per_update"]), "", style="bold")
    console.print(table)
    line = f"NMSE {data['nmse']:.4f} (mean per feature {data['nmse_mean']:.4f})"
    if "regret" in data:
        line += f" · in-episode regret {data['regret']:.2f}"
    line += f" · {data['status']}"
    if data["fallbacks"]:
        updates = len(data["weights_per_update"])
        line += f" ({len(data['fallbacks'])} of {updates} updates fell back)"
    console.print(line + f" · {data['wall_s']:.2f} s")
    human = data["human"]
    if human["name"] != "expert":
        params = ", ".join(f"{k}={v}" for k, v in human.items() if k != "name")
        console.print(f"human: {human['name']}" + (f" ({params})" if params else ""))
    replay = data.get("replay") or {}  # a live session (qlap play) has none
    if "error" in replay:
        console.print(f"no replay: {replay['error']}", style="yellow")
    elif replay:
        console.print(
            f"replay without corrections, seed {replay['seed']}: regret {replay['regret']:.2f} "
            f"(θ*·ΣΦ {replay['return']:.2f}; θ* itself {replay['oracle_return']:.2f})"
        )
        if "regret_direction" in replay:
            console.print(
                f"replay of the weights' direction at ‖θ*‖: regret "
                f"{replay['regret_direction']:.2f} (θ*·ΣΦ {replay['return_direction']:.2f})"
            )
    held = replay.get("held_out")
    if held:
        console.print(
            f"replay on {len(held['seeds'])} held-out seeds: mean regret {held['regret']:.2f} "
            f"(θ*·ΣΦ {held['return']:.2f}; θ* itself {held['oracle_return']:.2f})"
        )
    if data["sign_flips"]:
        console.print(f"sign flipped vs θ*: {', '.join(data['sign_flips'])}", style="yellow")

    if data["utterance"] == "":
        console.print("utterance: (silence) — no language model asked")
    elif data["utterance"]:
        console.print(f"utterance: “{data['utterance']}” via {data['backend']['backend']}")
    elif data["backend"]["backend"] is not None:
        said = " · ".join(
            f"{i + 1} “{c['words']}”" if c["words"] is not None else f"{i + 1} (silent)"
            for i, c in enumerate(data["corrections"])
        )
        console.print(f"words: {said} via {data['backend']['backend']}")
    for fb in data["fallbacks"]:
        console.print(
            f"update {fb['update']}: physical-only fallback {fb['step']} — {fb['reason']}",
            style="yellow",
        )
    if out_dir is not None:
        console.print(f"wrote {out_dir / files[0]} and {out_dir / files[1]}")
    if render_path is not None:
        console.print(f"wrote {render_path}")
