"""The commands: ``qlap play``, ``qlap replay`` and ``qlap study`` (thin: flags in, library
calls, tables out). Nothing heavy is imported until a command runs."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from typer.core import TyperGroup

from qlap_cli import assemble
from qlap_cli.cli.common import (
    ApiBaseOpt,
    BackendOpt,
    CacheOpt,
    ModelOpt,
    NoCacheOpt,
    OfflineOpt,
    backend_settings,
    echo_json,
    make_console,
    user_errors,
)

InputOpt = Annotated[
    str,
    typer.Option(
        "--input",
        "-i",
        help="keyboard (arrows/WASD), joystick (any pygame joystick or wheel), spacemouse "
        "(robosuite), or script:FILE (JSON lines).",
    ),
]
HeadlessOpt = Annotated[
    bool, typer.Option("--headless", help="No window (scripted input only); as fast as it runs.")
]
SpeechOpt = Annotated[
    bool,
    typer.Option(
        "--speech", help="Hold Space (or joystick button 0) to talk; needs --backend openai."
    ),
]
GraceOpt = Annotated[
    float,
    typer.Option("--grace", min=0.0, help="Seconds a correction lasts after the person lets go."),
]
WordsWaitOpt = Annotated[
    float,
    typer.Option(
        "--words-wait",
        min=0.0,
        help="Seconds the robot waits for words after a silent correction (live input).",
    ),
]

JoystickAxesOpt = Annotated[
    str | None,
    typer.Option(
        "--joystick-axes",
        help="Joystick axes, NAME=INDEX (-INDEX inverts, INDEXp is a pedal released at +1): "
        "default right=0,forward=-1 (a gamepad); a wheel with pedals: right=0,gas=2p,brake=3p.",
    ),
]


@user_errors
def play_command(
    scenario: Annotated[str, typer.Argument(help="Scenario YAML (a path, or a built-in name).")],
    method: Annotated[
        str, typer.Option("--method", "-m", help="Learning rule (see `qlap plugins`).")
    ] = "quicklap",
    backend: BackendOpt = None,
    model: ModelOpt = None,
    api_base: ApiBaseOpt = None,
    cache: CacheOpt = None,
    no_cache: NoCacheOpt = False,
    offline: OfflineOpt = False,
    input_spec: InputOpt = "keyboard",
    headless: HeadlessOpt = False,
    speech: SpeechOpt = False,
    grace: GraceOpt = 0.5,
    words_wait: WordsWaitOpt = 3.0,
    joystick_axes: JoystickAxesOpt = None,
    speed: Annotated[
        float,
        typer.Option(
            "--speed", min=0.05, help="Simulated seconds per second: 1 real time, 0.5 slow motion."
        ),
    ] = 1.0,
    seed: Annotated[
        int | None, typer.Option("--seed", min=0, help="World seed (default: scenario's).")
    ] = None,
    out: Annotated[
        str | None,
        typer.Option("--out", help="Session folder (default: qlap-sessions/<time>-<scenario>)."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print session.json.")] = False,
) -> None:
    """Correct the robot yourself, live: it drives with its current weights, you take over
    with the keyboard, a joystick or a SpaceMouse, say or type what you mean, and the rule
    updates its weights. Esc ends the session (the robot finishes the episode alone)."""
    from qlap_cli.cli.run import print_run
    from qlap_study import play

    scn = assemble.scenario(scenario)
    upd = assemble.updater_option(method, "--method")
    settings = backend_settings(model, api_base, cache, no_cache, offline)
    lm = assemble.backend(scn, backend, **settings) if upd.uses_language or speech else None
    options = play.Options(
        input=play.InputSpec.parse(input_spec),
        headless=headless,
        speech=speech,
        grace_s=grace,
        words_wait_s=words_wait,
        speed=speed,
        joystick_axes=joystick_axes,
    )
    out_dir = play.session_folder(out, scn.name, upd.name)
    from qlap_study.events import EVENTS, interrupts_as_keyboard

    try:
        with interrupts_as_keyboard():
            data = play.run_block(scn, upd, lm, options, out_dir, seed=seed, label=upd.name)
    except KeyboardInterrupt:
        typer.echo(
            f"interrupted: what happened so far is kept in {out_dir / EVENTS} (marked aborted)",
            err=True,
        )
        raise typer.Exit(130) from None
    if as_json:
        echo_json(data)
    else:
        print_run(data, out_dir, None, files=("session.json", "trace.csv"))
        _print_words(data)


def _print_words(data: dict[str, Any]) -> None:
    console = make_console()
    for u in data["utterances"]:
        where = f"correction {u['correction']}" if u["correction"] else "never used"
        console.print(f"step {u['step']} ({u['source']}, {where}): “{u['text']}”", markup=False)


@user_errors
def replay_command(
    directory: Annotated[str, typer.Argument(help="A session folder (qlap play --out).")],
    methods: Annotated[
        str, typer.Option("--methods", help="Comma-separated rules to re-apply, e.g. phri,masked.")
    ],
    backend: BackendOpt = None,
    model: ModelOpt = None,
    api_base: ApiBaseOpt = None,
    cache: CacheOpt = None,
    no_cache: NoCacheOpt = False,
    offline: OfflineOpt = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print replay.json.")] = False,
) -> None:
    """Re-apply rules to a recorded session, open loop: the recorded ΔΦ of each correction
    and its words (re-interpreted, or reused where the request is the live one). Writes
    replay.json into the folder."""
    from qlap_cli import outputs
    from qlap_study import replay, session

    folder = Path(directory)
    data = session.read_session(folder)
    scn = session.session_scenario(folder, data)
    upds = assemble.method_list(methods)
    settings = backend_settings(model, api_base, cache, no_cache, offline)
    lm = None
    if any(u.uses_language for u in upds):
        lm = assemble.backend(scn, backend or data["backend"].get("backend"), **settings)
    report = replay.replay(data, scn, upds, lm)
    outputs.write_json(folder / replay.REPLAY, report)
    if as_json:
        echo_json(report)
    else:
        replay.print_replay(report, make_console())
        make_console().print(f"wrote {folder / replay.REPLAY}", markup=False)


class _PlanOrCommand(TyperGroup):
    """``qlap study PLAN.yaml …`` runs a plan; ``qlap study report DIR`` reports."""

    def parse_args(self, ctx: Any, args: list[str]) -> list[str]:
        if args and args[0] not in self.commands and not args[0].startswith("-"):
            args = ["run", *args]
        return super().parse_args(ctx, args)


study_app = typer.Typer(
    cls=_PlanOrCommand,
    help="A user study: `qlap study PLAN.yaml --participant ID` runs one participant's "
    "session; `qlap study plan PLAN.yaml --show` shows the counterbalancing and who has each "
    "order; `qlap study report DIR` tabulates all participants; `qlap study export DIR` "
    "writes tidy CSVs.",
    no_args_is_help=True,
)


def add_commands(app: typer.Typer) -> None:
    from qlap_study.study import commands

    app.command("play")(play_command)
    app.command("replay")(replay_command)
    study_app.command("run")(commands.study_run_command)
    study_app.command("report")(commands.study_report_command)
    study_app.command("plan")(commands.study_plan_command)
    study_app.command("export")(commands.study_export_command)
    app.add_typer(study_app, name="study")
