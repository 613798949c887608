"""``qlap study PLAN.yaml --participant ID`` and ``qlap study report DIR``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from qlap_cli.api import (
    DEFAULT_BACKEND,
    BackendChoice,
    backend_options,
    echo_json,
    make_console,
    user_errors,
)
from qlap_study.options import JoystickAxesOpt


@user_errors
@backend_options
def study_run_command(
    plan_file: Annotated[str, typer.Argument(metavar="PLAN.yaml", help="The study plan.")],
    participant: Annotated[
        str,
        typer.Option(
            "--participant", "-p", help="Participant ID ending in their number, e.g. P07."
        ),
    ],
    out: Annotated[
        str | None,
        typer.Option("--out", help="Study folder (default: study-results/<plan name>)."),
    ] = None,
    input_spec: Annotated[
        str | None,
        typer.Option(
            "--input",
            "-i",
            help="Override the plan's input: keyboard, joystick, spacemouse, script:FILE, "
            "or script:DIR with familiarisation.jsonl, block-1.jsonl, …",
        ),
    ] = None,
    headless: Annotated[
        bool, typer.Option("--headless", help="No window (scripted input only).")
    ] = False,
    joystick_axes: JoystickAxesOpt = None,
    speech: Annotated[
        bool | None,
        typer.Option("--speech/--no-speech", help="Override the plan's push-to-talk setting."),
    ] = None,
    backend: BackendChoice = DEFAULT_BACKEND,
) -> None:
    """Run one participant through a study plan: familiarisation, the counterbalanced
    blocks (demonstration, corrections, learned behaviour) and the closing questionnaire.
    Method names stay hidden; a rerun resumes where the participant stopped."""
    from qlap_cli.api import get_rule, load_scenario
    from qlap_study import play
    from qlap_study.study import protocol
    from qlap_study.study.plan import load_plan
    from qlap_study.study.questionnaire import terminal_ask

    plan = load_plan(plan_file)
    spec = play.InputSpec.parse(input_spec or plan.input or "keyboard")
    talk = plan.speech if speech is None else speech
    options = play.Options(
        input=spec,
        headless=headless,
        speech=talk and spec.live,
        grace_s=plan.grace,
        words_wait_s=plan.words_wait,
        joystick_axes=joystick_axes or plan.joystick_axes,
    )
    rules = [get_rule(m) for m in plan.conditions]
    lm = None
    if options.speech or any(r.uses_language for r in rules):
        first = load_scenario(plan.scenarios[0])
        lm = backend.build(first, plan.backend)
    console = make_console()
    window = None
    if not headless:
        from qlap_study.window import Window

        window = Window(title=f"qlap study · {plan.title}")
    try:
        folder = protocol.run_participant(
            plan,
            participant,
            Path(out or Path("study-results") / plan.name),
            options,
            lm,
            ask=terminal_ask,
            say=lambda text: console.print(text, markup=False),
            window=window,
        )
    finally:
        if window is not None:
            window.close()
    console.print(f"{participant} done: everything is saved in {folder}", markup=False)


@user_errors
def study_report_command(
    directory: Annotated[str, typer.Argument(help="The study folder (qlap study --out).")],
    as_json: Annotated[bool, typer.Option("--json", help="Print study_summary.json.")] = False,
) -> None:
    """Per-method tables over all participants (NMSE, replay regret where recorded, ranking,
    questionnaire constructs) and a figure, written into the folder."""
    from qlap_study.study import report

    folder = Path(directory)
    summary = report.summarise(report.collect(folder))
    report.write(summary, folder)
    if as_json:
        echo_json(summary)
    else:
        report.print_summary(summary, make_console())
        make_console().print(
            f"wrote {folder / report.SUMMARY} and {folder / report.FIGURE}", markup=False
        )
