"""``qlap compare`` and ``qlap report``: the experiment grid, resumable, and its tables."""

from __future__ import annotations

from typing import Annotated

import typer

from qlap_cli import assemble, humans
from qlap_cli.cli.common import (
    DEFAULT_BACKEND,
    BackendChoice,
    RegretOpt,
    ReplaySeedsOpt,
    TuneByOpt,
    TuneOnOpt,
    backend_options,
    echo_json,
    make_console,
    print_error,
    print_warning,
    user_errors,
)
from qlap_cli.errors import QlapError
from qlap_cli.progress import SweepProgress
from qlap_cli.terminal import inert

AgainstOpt = Annotated[
    str | None,
    typer.Option(
        "--against",
        help="The reference rule of the pairwise table (a rule, or one 'rule (setting)' label): "
        "every other rule's paired difference from it, its interval and verdict. "
        "Default: the first rule.",
    ),
]


@user_errors
@backend_options
def compare_command(
    scenarios: Annotated[
        list[str] | None,
        typer.Argument(
            help="Scenario YAML files (paths or names from `qlap scenarios`); default: every "
            "scenario qlap ships for the default scenario's domain (driving: C, CP, CPC-3, "
            "CPC-4).",
            show_default=False,
        ),
    ] = None,
    methods: Annotated[
        str, typer.Option("--methods", help="Comma-separated learning rules, e.g. phri,quicklap.")
    ] = ...,
    utterances: Annotated[
        str,
        typer.Option(
            "--utterances",
            help="'paper' (each scenario's own utterances: the paper's six in qlap's "
            "scenarios), 'paraphrases' (ten fresh wordings of each of the paper's six "
            "specificity levels, about the feature the scenario's corrections are about; "
            "docs/experiments.md), or a file: .txt (one a line), a .yaml list, or a .yaml "
            "paraphrase bank.",
        ),
    ] = "paper",
    seeds: Annotated[
        int | None,
        typer.Option(
            "--seeds",
            min=1,
            help="N seeds per scenario, from the scenario's seed: seed, seed+1, ... (default 1). "
            "In the paper's driving layouts seeds barely differ; add --set "
            "simulation.layout=random for independent replicates (docs/experiments.md).",
        ),
    ] = None,
    seed_list: Annotated[
        str | None,
        typer.Option(
            "--seed-list",
            help="Explicit comma-separated seeds, or 'paper' for the authors' five "
            "(paper:N for their first N).",
        ),
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Rerun every episode, even those already done.")
    ] = False,
    backend: BackendChoice = DEFAULT_BACKEND,
    workers: Annotated[
        int | None,
        typer.Option(
            "--workers",
            min=1,
            help="Worker processes (default: cores; never more than jobs); with Ray, episodes "
            "handed to it at a time (default: twice its CPUs).",
        ),
    ] = None,
    max_concurrency: Annotated[
        int | None,
        typer.Option(
            "--max-concurrency",
            min=1,
            help="Episodes in flight at once (one process or Ray task each) with a network "
            "backend (default: openai 8; local the server's slot count, 1 if it reports none).",
        ),
    ] = None,
    executor_name: Annotated[
        str,
        typer.Option(
            "--executor",
            help="Where episodes run: 'process' (this machine) or 'ray' (a Ray cluster).",
        ),
    ] = "process",
    address: Annotated[
        str | None,
        typer.Option(
            "--address",
            help="With --executor ray: the cluster ('auto', 'ray://HOST:10001'); "
            "default: a local Ray started for the sweep.",
        ),
    ] = None,
    out: Annotated[
        str, typer.Option("--out", help="Directory for results.csv, summary.json and figures.")
    ] = "qlap-results",
    wait: Annotated[
        bool,
        typer.Option(
            "--wait", help="If another qlap is writing to --out, wait for it instead of failing."
        ),
    ] = False,
    regret: RegretOpt = False,
    replay_seeds: ReplaySeedsOpt = 0,
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="A grid axis over a scenario key for every rule, KEY=V1,V2,... "
            "(e.g. learning.lr.phri=0.5,2, episode.windows=[[8,17]],[[8,13]] or "
            "simulation.layout=random); repeatable.",
        ),
    ] = None,
    tune: Annotated[
        list[str] | None,
        typer.Option(
            "--tune",
            help="A grid axis for one rule, METHOD:KEY=V1,V2,...; the tables then also show "
            "each rule at the setting chosen on --tune-on by --tune-by; repeatable.",
        ),
    ] = None,
    human: Annotated[
        str | None,
        typer.Option(
            "--human",
            help="A grid axis over simulated people, NAME[,NAME…] (e.g. expert,noisy,silent; "
            "see docs/humans.md): each replaces the scenario's human: block at its defaults; "
            "more than one also draws robustness.png.",
        ),
    ] = None,
    tune_by: TuneByOpt = "nmse",
    against: AgainstOpt = None,
    tune_on: TuneOnOpt = "reported",
    as_json: Annotated[bool, typer.Option("--json", help="Print summary.json to stdout.")] = False,
) -> None:
    """Run every (scenario, method, human, setting, utterance, seed) episode; resume where a
    run stopped.

    Exits 1 when any row is degraded (a correction fell back to the physical-only step) or
    failed; rerunning the same command retries exactly those rows.
    """
    from qlap_cli import outputs
    from qlap_cli.sweep import execute, executors, plan, report, summary, tuning
    from qlap_cli.sweep.lock import FolderLock
    from qlap_cli.sweep.results import RESULTS

    if seeds is not None and seed_list is not None:
        raise QlapError("give either --seeds N or --seed-list a,b,c, not both")
    seed_values = _seed_list(seed_list) if seed_list is not None else seeds or 1
    console = make_console(stderr=as_json)
    if not scenarios:
        scenarios = assemble.default_scenarios()
        typer.echo(
            f"no scenario given: running {', '.join(scenarios)} (name scenarios to choose others)",
            err=as_json,
        )
    scns = [assemble.scenario(s) for s in scenarios]
    names = [s.name for s in scns]
    if len(set(names)) != len(names):
        raise QlapError("two scenarios share a name; give each scenario file a distinct name")
    upds = assemble.method_list(methods)
    if against is not None and against.partition(" (")[0] not in [u.name for u in upds]:
        raise QlapError(
            f"--against {against}: not one of --methods ({', '.join(u.name for u in upds)})"
        )
    tune_metric = summary.tune_metric(tune_by)
    axes = [plan.parse_axis(text) for text in set_ or []]
    axes += [plan.parse_tune(text, [u.name for u in upds]) for text in tune or []]
    split = tuning.parse_split(tune_on)
    if split.kind != "reported" and not any(len(a.values) > 1 for a in axes):
        raise QlapError(
            f"--tune-on {tune_on}: nothing is tuned; give a rule candidate settings with "
            "--tune METHOD:KEY=V1,V2,... (or --set KEY=V1,V2,...)"
        )
    seed_count = len(seed_values) if isinstance(seed_values, list) else seed_values
    tuning.check_split(split, len(scns), seed_count)
    if human is not None:
        if any(a.key == plan.HUMAN for a in axes):
            raise QlapError("give the simulated people with --human or --set human=..., not both")
        people = plan.human_axis(human)
        for person in people.values:
            humans.option(person["name"], scns[0])
        axes.insert(0, people)  # first, so --set human.sigma=... sets the chosen model's
    _check_axes(scns, upds, axes)
    for scn in scns:
        # Built and stepped before any episode, so a domain whose numbers would be silently
        # wrong (a reset that ignores its seed, say) is reported now; the workers check it
        # too, so its episodes are failed rows and the other scenarios' run.
        try:
            assemble.checked_domain(scn)
        except QlapError as err:
            print_warning(f"scenario {scn.name}: {err}; its episodes will be failed rows")
    words = plan.read_utterances(utterances)
    settings = backend.settings()
    network = False
    if any(u.uses_language for u in upds):
        # Built here, before any episode, so a bad setting or an unreachable server is one line.
        probe = backend.build(scns[0])
        network = bool(getattr(probe, "network", False))
        if network and max_concurrency is None:
            default = getattr(probe, "default_concurrency", None)
            max_concurrency = default() if callable(default) else 8
    out_dir = outputs.output_dir(out)
    sweep_settings = plan.SweepSettings(
        backend=backend.name, backend_settings=settings, regret=regret, replay_seeds=replay_seeds
    )
    jobs = plan.plan(scns, upds, words, seed_values, sweep_settings, axes=axes)
    make_executor = executors.executor_factory(
        executor_name,
        jobs,
        workers=workers,
        network=network,
        max_concurrency=max_concurrency,
        address=address,
    )
    if network:
        console.print(  # the console prints text literally: no markup here
            f"{max_concurrency} episode{'' if max_concurrency == 1 else 's'} in flight "
            "at once (--max-concurrency)"
        )

    def waiting(holder: str) -> None:
        typer.echo(
            f"waiting for qlap (pid {inert(holder, 20)}) to finish writing {out_dir}…", err=True
        )

    try:
        with FolderLock(out_dir, wait=wait, on_wait=waiting):
            with SweepProgress(len(jobs)) as bar:
                outcome = execute.sweep(
                    jobs,
                    sweep_settings,
                    out_dir,
                    make_executor=make_executor,
                    force=force,
                    on_start=bar.skip,
                    on_done=bar.advance,
                    warn=print_warning,
                )
            console.print(
                f"{outcome.ran} episode{'' if outcome.ran == 1 else 's'} run, "
                f"{outcome.skipped} already done → {out_dir / RESULTS}"
            )
            data = report.write_all(
                outcome.rows,
                out_dir,
                console,
                tune_by=tune_metric,
                against=against,
                tune_on=split.text,
            )
    except KeyboardInterrupt:
        saved = (
            f"finished episodes are saved in {out_dir / RESULTS}"
            if (out_dir / RESULTS).exists()
            else "no episode had finished"
        )
        typer.echo(f"interrupted: {saved}; rerun the same command to resume", err=True)
        raise typer.Exit(130) from None
    if as_json:
        echo_json(data)
    if data["degraded"] or data["failed"]:
        for reason, count in _distinct_errors(outcome.rows):
            print_warning(f"{count} row{'' if count == 1 else 's'}: {reason}")
        print_error(
            f"{data['degraded']} degraded and {data['failed']} failed of {data['episodes']} "
            f"rows in {out_dir / RESULTS}; rerun the same command to retry them"
        )
        raise typer.Exit(1)


def _distinct_errors(rows: list[dict]) -> list[tuple[str, int]]:
    """Each distinct reason rows failed or fell back, with how many rows give it, most first."""
    counts: dict[str, int] = {}
    for row in rows:
        reasons = [row.get("error") or ""] if row.get("status") == "failed" else []
        if row.get("status") == "degraded":
            reasons = str(row.get("fallback_reasons") or "").split(" | ")
        for reason in dict.fromkeys(r for r in reasons if r):
            counts[reason] = counts.get(reason, 0) + 1
    return sorted(counts.items(), key=lambda item: -item[1])


@user_errors
def report_command(
    directory: Annotated[
        str, typer.Argument(help="The --out directory of a sweep, or of run/session folders.")
    ],
    tune_by: TuneByOpt = "nmse",
    against: AgainstOpt = None,
    tune_on: TuneOnOpt = "reported",
    as_json: Annotated[bool, typer.Option("--json", help="Print summary.json to stdout.")] = False,
) -> None:
    """Re-print a sweep's tables and redraw its figures from results.csv (finished or not);
    for folders of `qlap run --out` or `qlap play --out` results, their tables over them.

    While a compare is still writing the folder, the tables are printed and no file is
    rewritten.
    """
    from pathlib import Path

    from qlap_cli.sweep import report, summary, tuning
    from qlap_cli.sweep.lock import FolderLock

    out_dir = Path(directory)
    metric = summary.tune_metric(tune_by)
    split = tuning.parse_split(tune_on).text
    rows = report.rows_from(out_dir, warn=print_warning)
    console = make_console(stderr=as_json)
    lock = FolderLock(out_dir)
    try:
        lock.acquire()
    except QlapError as err:  # a compare still writing there, or a folder we cannot write
        data = report.write_all(
            rows, out_dir, console, files=False, tune_by=metric, against=against, tune_on=split
        )
        print_warning(f"{err}; the tables are printed, summary.json and figures not redrawn")
    else:
        try:
            data = report.write_all(
                rows, out_dir, console, tune_by=metric, against=against, tune_on=split
            )
        finally:
            lock.release()
    if as_json:
        echo_json(data)


def _check_axes(scenarios, updaters, axes) -> None:
    """Load every scenario at every setting the grid will use, exactly as a worker will (the
    overrides applied to the YAML, then the loader's checks; a ``simulation`` key also builds
    the domain), so a bad value is one line now rather than a column of failed rows later."""
    from qlap_cli.errors import ScenarioError
    from qlap_cli.sweep import plan

    def check(setting, flag: str) -> None:
        for scn in scenarios:
            try:
                checked = assemble.scenario(scn.path, setting)
                if any(key.split(".")[0] == "simulation" for key, _ in setting):
                    assemble.domain(checked)
            except ScenarioError as err:
                raise QlapError(f"{flag}: {err}") from None

    people = any(a.key == plan.HUMAN for a in axes)
    for axis in axes:
        if people and axis.key.startswith(f"{plan.HUMAN}."):
            continue  # a person's parameter: checked below, with each --human it belongs to
        for value in axis.values:
            point = ((axis.key, value),)
            flag = "--set " if axis.methods is None else f"--tune {','.join(axis.methods)}:"
            check(point, flag + plan.describe(point))
    combined = {plan.describe(s): s for u in updaters for s in plan.settings_for(axes, u.name)}
    for text, setting in combined.items():
        if len(setting) > 1:
            check(setting, f"the setting {text}")


def _seed_list(text: str) -> list[int]:
    from qlap_cli.sweep.plan import PAPER_SEED_COUNT, paper_seeds

    name, _, count = text.strip().partition(":")
    if name == "paper":
        if count and not (count.isdigit() and int(count) > 0):
            raise QlapError(f"--seed-list {text!r}: paper:N needs a whole number N ≥ 1")
        return paper_seeds(int(count) if count else PAPER_SEED_COUNT)
    try:
        values = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise QlapError(f"--seed-list {text!r}: give whole numbers separated by commas") from None
    if not values or any(v < 0 for v in values):
        raise QlapError(f"--seed-list {text!r}: give one or more non-negative whole numbers")
    return list(dict.fromkeys(values))
