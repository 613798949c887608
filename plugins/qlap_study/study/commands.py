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
    hide_weights: Annotated[
        bool,
        typer.Option(
            "--hide-weights",
            help="Do not show θ or what the robot understood (also `show_weights: false`).",
        ),
    ] = False,
) -> None:
    """Run one participant through a study plan: familiarisation, the counterbalanced
    blocks (demonstration, corrections, learned behaviour) and the closing questionnaire.
    Method names stay hidden; a rerun resumes where the participant stopped."""
    from qlap_cli.api import get_rule, load_scenario
    from qlap_study import play
    from qlap_study.events import interrupts_as_keyboard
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

        # The title names nothing that tells the participant which method is which.
        window = Window(title="Study session")
        window.show_weights = plan.show_weights and not hide_weights

    def check_device() -> None:
        if window is not None and spec.kind == "joystick":
            from qlap_study.devices import open_device

            open_device("joystick", None, window, options.joystick_axes)

    try:
        with interrupts_as_keyboard():
            folder = protocol.run_participant(
                plan,
                participant,
                Path(out or Path("study-results") / plan.name),
                options,
                lm,
                ask=terminal_ask,
                say=lambda text: console.print(text, markup=False),
                window=window,
                check_device=check_device,
            )
    except KeyboardInterrupt:
        typer.echo(
            f"interrupted: everything so far is kept (events.jsonl in {participant}'s folder); "
            "run the same command again to continue",
            err=True,
        )
        raise typer.Exit(130) from None
    finally:
        if window is not None:
            window.close()
    console.print(f"{folder.name} done: everything is saved in {folder}", markup=False)


@user_errors
def study_plan_command(
    plan_file: Annotated[str, typer.Argument(metavar="PLAN.yaml", help="The study plan.")],
    show: Annotated[
        bool, typer.Option("--show", help="Print every order row and who has it.")
    ] = False,
    out: Annotated[
        str | None,
        typer.Option(
            "--out",
            help="Study folder to count participants in (default: study-results/<plan name>).",
        ),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the rows as JSON.")] = False,
) -> None:
    """Check a plan and show its counterbalancing: each order row's blocks (rule and
    scenario), how many participants have it, how many finished, and what the others lack.
    (The experimenter's view: it names the rules.)"""
    from rich.table import Table

    from qlap_study.study import protocol
    from qlap_study.study.plan import load_plan

    plan = load_plan(plan_file)
    folder = Path(out or Path("study-results") / plan.name)
    rows = protocol.order_table(plan, folder if folder.is_dir() else None)
    if as_json:
        echo_json({"plan": plan.name, "plan_sha256": plan.sha256, "rows": rows})
        return
    console = make_console()
    people = sum(len(r["participants"]) for r in rows)
    console.print(
        f"{plan.path}: ok · {len(plan.conditions)} conditions · pairing {plan.pairing} · "
        f"a cycle of {len(rows)} participants balances every (rule, scenario) pair · "
        f"{people} participant{'' if people == 1 else 's'} in {folder}",
        markup=False,
    )
    if not show:
        return
    table = Table(title=f"Order rows of {plan.name} (participant number n takes row "
                  f"(n − 1) mod {len(rows)} + 1)")  # fmt: skip
    table.add_column("row", justify="right")
    for j in range(len(plan.conditions)):
        table.add_column(f"block {j + 1}")
    for column in ("participants", "complete", "incomplete"):
        table.add_column(column, justify="right" if column == "complete" else "left")
    for r in rows:
        incomplete = "; ".join(f"{p}: {', '.join(m)}" for p, m in r["incomplete"].items())
        table.add_row(
            str(r["row"]),
            *(f"{b['method']} · {b['scenario']}" for b in r["blocks"]),
            str(len(r["participants"])),
            str(r["complete"]),
            incomplete or "—",
        )
    console.print(table)


@user_errors
def study_export_command(
    directory: Annotated[str, typer.Argument(help="The study folder (qlap study --out).")],
    to: Annotated[
        str | None, typer.Option("--to", help="Where the CSVs go (default: DIR/export).")
    ] = None,
) -> None:
    """Tidy CSVs for R or pandas: answers.csv (one row per questionnaire answer, with its
    response time), blocks.csv (one row per block) and corrections.csv (one row per
    correction: ΔΦ, words, interpretation, effective Δθ)."""
    from qlap_study.study import export

    folder = Path(directory)
    dest = Path(to) if to else folder / "export"
    counts = export.write(folder, dest)
    for name, n in counts.items():
        make_console().print(f"wrote {dest / name} ({n} rows)", markup=False)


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
