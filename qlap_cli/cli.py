"""The ``qlap`` command line. Commands stay thin: they parse flags, call the library, print."""

from __future__ import annotations

import functools
import json
import math
import sys
from collections.abc import Callable
from typing import Annotated, Any, TypeVar

import numpy as np
import pluggy
import typer

from qlap_cli import assemble, plugins
from qlap_cli.errors import QlapError
from qlap_cli.keys import keys_app
from qlap_cli.progress import EpisodeProgress, SweepProgress

app = typer.Typer(
    name="qlap",
    help="QuickLAP: learn a robot's reward weights from physical corrections and language.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

F = TypeVar("F", bound=Callable[..., Any])


def user_errors(func: F) -> F:
    """Print a :class:`QlapError` as one ``error:`` line on stderr and exit 1 (Ctrl-C: 130),
    never a traceback."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except QlapError as err:
            typer.echo(f"error: {err}", err=True)
            raise typer.Exit(1) from None
        except KeyboardInterrupt:
            typer.echo("interrupted", err=True)
            raise typer.Exit(130) from None

    return wrapper  # type: ignore[return-value]


def echo_json(data: Any) -> None:
    typer.echo(json.dumps(data, indent=2, allow_nan=False))


def parse_assignments(items: list[str], names: tuple[str, ...], flag: str) -> dict[str, float]:
    """``NAME=VALUE`` flags as a mapping, each name a known feature and each value a number."""
    out: dict[str, float] = {}
    for item in items:
        name, sep, raw = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise QlapError(f"{flag} {item!r}: expected NAME=VALUE, e.g. {flag} {names[0]}=1.5")
        if name not in names:
            raise QlapError(
                f"{flag} {item!r}: unknown feature '{name}'; choose from {', '.join(names)}"
            )
        try:
            value = float(raw)
        except ValueError:
            raise QlapError(f"{flag} {item!r}: {raw!r} is not a number") from None
        if not math.isfinite(value):
            raise QlapError(f"{flag} {item!r}: the value must be a finite number")
        out[name] = value
    return out


BackendOpt = Annotated[
    str | None,
    typer.Option("--backend", "-b", help="Language backend (default: the scenario's llm.backend)."),
]
ModelOpt = Annotated[str | None, typer.Option("--model", help="Model name for the backend.")]
ApiBaseOpt = Annotated[
    str | None, typer.Option("--api-base", help="OpenAI-compatible server URL for the backend.")
]
CacheOpt = Annotated[
    str | None,
    typer.Option("--cache", help="Directory of cached model replies (default: user cache dir)."),
]
NoCacheOpt = Annotated[bool, typer.Option("--no-cache", help="Neither read nor write the cache.")]
OfflineOpt = Annotated[
    bool, typer.Option("--offline", help="Answer only from the cache; a miss is an error.")
]


def _backend_settings(
    model: str | None, api_base: str | None, cache: str | None, no_cache: bool, offline: bool
) -> dict[str, Any]:
    """Backend settings from the shared flags; unset ones fall back to scenario or defaults."""
    if no_cache and offline:
        raise QlapError("--offline replays the cache, so it cannot be combined with --no-cache")
    settings: dict[str, Any] = {"model": model, "api_base": api_base, "cache_dir": cache}
    if no_cache:
        settings["use_cache"] = False
    if offline:
        settings["offline"] = True
    return settings


@app.command("plugins")
@user_errors
def plugins_command(
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of a table.")] = False,
) -> None:
    """List installed plugins and the domains, backends and updaters each registered."""
    summaries = plugins.plugin_summaries()
    if as_json:
        echo_json(summaries)
        return
    from rich.table import Table

    table = Table(title="qlap plugins")
    for column in ("plugin", "version", "domains", "backends", "updaters"):
        table.add_column(column)
    for s in summaries:
        name = s["name"] + (" (built-in)" if s["builtin"] else "")
        table.add_row(
            name,
            s["version"] or "",
            *(", ".join(s[k]) for k in ("domains", "backends", "updaters")),
        )
    _console().print(table)


@app.command("scenarios")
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
    _console().print(table)


@app.command("parse")
@user_errors
def parse_command(
    text: Annotated[
        str | None,
        typer.Argument(
            help="What the person said, e.g. 'Steer clear of the cone.' (or give --audio)."
        ),
    ] = None,
    scenario: Annotated[
        str,
        typer.Option(
            "--scenario", "-s", help="Scenario YAML (a path, or a built-in name like driving/c)."
        ),
    ] = ...,
    audio: Annotated[
        str | None,
        typer.Option("--audio", help="A recording (.wav) to transcribe and parse instead of TEXT."),
    ] = None,
    dphi: Annotated[
        list[str] | None,
        typer.Option(
            "--dphi",
            help="Feature change of the correction, NAME=VALUE; repeatable; others are 0.",
        ),
    ] = None,
    weights: Annotated[
        list[str] | None,
        typer.Option(
            "--weights", help="Current weight NAME=VALUE; repeatable; default: the initial weights."
        ),
    ] = None,
    backend: BackendOpt = None,
    model: ModelOpt = None,
    api_base: ApiBaseOpt = None,
    cache: CacheOpt = None,
    no_cache: NoCacheOpt = False,
    offline: OfflineOpt = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Interpret one utterance in a correction's context and show each rule's Δθ."""
    from qlap_cli.explain import PARSE_METHODS, explain
    from qlap_cli.interpreter import Interpreter

    scn = assemble.scenario(scenario)
    names = scn.feature_names
    changes = parse_assignments(dphi or [], names, "--dphi")
    current = parse_assignments(weights or [], names, "--weights")
    dphi_vec = np.array([changes.get(n, 0.0) for n in names])
    theta = np.array([current.get(n, w) for n, w in zip(names, scn.initial_weights, strict=True)])
    audio_path = _audio_path(text, audio)
    lm = assemble.backend(
        scn, backend, **_backend_settings(model, api_base, cache, no_cache, offline)
    )
    if audio_path is not None:
        text = _transcribe(lm, audio_path)
        typer.echo(f"transcript: {text}", err=as_json)  # stdout stays pure JSON with --json
    interpreter = Interpreter(lm, scn.features, scn.environment)
    registry = plugins.updaters()
    updaters = {n: registry.get(n).load() for n in PARSE_METHODS if n in registry}
    report = explain(scn, interpreter, updaters, text, dphi_vec, theta)
    if as_json:
        echo_json(report)
    else:
        _print_parse(report)


def _console(stderr: bool = False):
    """A console for tables: the terminal's width, or 120 columns when output is piped."""
    from rich.console import Console

    stream = sys.stderr if stderr else sys.stdout
    return Console(stderr=stderr, width=None if stream.isatty() else 120)


def _audio_path(text: str | None, audio: str | None):
    """The ``--audio`` file to transcribe (``None`` when TEXT is given), or a one-line error."""
    from pathlib import Path

    if audio is None:
        if text is None or not text.strip():
            raise QlapError("give what the person said as TEXT, or a recording with --audio FILE")
        return None
    if text is not None:
        raise QlapError("give either TEXT or --audio FILE, not both")
    path = Path(audio)
    if not path.is_file():
        raise QlapError(f"--audio {audio}: no such file; pass the path of a .wav recording")
    return path


def _transcribe(lm: Any, path) -> str:
    transcribe = getattr(lm, "transcribe", None)
    if transcribe is None:
        raise QlapError(
            f"--audio: the {lm.describe()['backend']} backend cannot transcribe speech; "
            f"use --backend openai (Whisper), or pass the words as TEXT"
        )
    text = transcribe(path)
    if not text:
        raise QlapError(f"--audio {path}: the transcript is empty; is there speech in it?")
    return text


def _print_parse(report: dict[str, Any]) -> None:
    from rich.table import Table

    backend = report["backend"]["backend"]
    names = report["features"]
    console = _console()
    table = Table(title=f"“{report['utterance']}” — {report['scenario']}, backend {backend}")
    table.add_column("feature", no_wrap=True)
    keys = {
        "ΔΦ": "dphi",
        "gate r": "gate",
        "conf m": "confidence",
        "μ": "mu",
        "μ capped": "mu_capped",
        "w_φ": "w_phi",
        "w_μ": "w_mu",
    }
    for column in keys:
        table.add_column(column, justify="right")
    for name in names:
        table.add_row(name, *(f"{report[key][name]:+.3f}" for key in keys.values()))
    console.print(table)
    deltas = Table(title="Δθ each rule would apply")
    deltas.add_column("feature", no_wrap=True)
    for method in report["delta"]:
        deltas.add_column(method, justify="right")
    for name in names:
        deltas.add_row(name, *(f"{d[name]:+.3f}" for d in report["delta"].values()))
    console.print(deltas)
    reason = report["trace"].get("attention", {}).get("reason")
    if reason:
        console.print(f"attention: {reason}")


@app.command("run")
@user_errors
def run_command(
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
    utterance: Annotated[
        str | None,
        typer.Option("--utterance", "-u", help="What the human says (default: scenario's)."),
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
    regret: Annotated[
        bool, typer.Option("--regret", help="Also run the oracle episode and report regret.")
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
) -> None:
    """Run one closed-loop episode: the robot drives, the simulated human corrects and speaks,
    the chosen rule learns."""
    from qlap_cli import outputs, runner

    scn = assemble.scenario(scenario)
    upd = assemble.updater_option(method, "--method")
    lm = (
        assemble.backend(
            scn, backend, **_backend_settings(model, api_base, cache, no_cache, offline)
        )
        if upd.uses_language
        else None
    )
    out_dir = outputs.output_dir(out) if out else None
    render_path = _render_path(render) if render else None
    dom = assemble.domain(scn)
    with EpisodeProgress(
        scn.episode.steps * (2 if regret else 1), f"{scn.name} {upd.name}"
    ) as advance:
        result = runner.run(scn, dom, upd, lm, utterance=utterance, seed=seed, progress=advance)
        if regret:
            oracle = runner.run(
                scn, dom, assemble.updater("oracle"), None, seed=result.seed, progress=advance
            )
            runner.with_regret(result, oracle)
    data = result.as_dict()
    if out_dir is not None:
        outputs.write_json(out_dir / "result.json", data)
        outputs.atomic_write_text(out_dir / "trace.csv", outputs.csv_text(result.trace_rows()))
    if render_path is not None:
        assemble.render(dom, result, render_path)
    if as_json:
        echo_json(data)
    else:
        _print_run(data, out_dir, render_path)


def _render_path(render: str):
    from pathlib import Path

    path = Path(render)
    if path.suffix.lower() not in (".png", ".gif"):
        raise QlapError(f"--render {render}: the picture must end in .png or .gif")
    if path.parent and not path.parent.exists():
        raise QlapError(f"--render {render}: the folder {path.parent} does not exist")
    return path


def _print_run(data: dict[str, Any], out_dir, render_path) -> None:
    from rich.table import Table

    console = _console()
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
        line += f" · regret {data['regret']:.2f}"
    console.print(line + f" · {data['wall_s']:.2f} s")
    if data["utterance"]:
        console.print(f"utterance: “{data['utterance']}” via {data['backend']['backend']}")
    for fb in data["fallbacks"]:
        console.print(
            f"[yellow]update {fb['update']}: physical-only fallback — {fb['reason']}[/yellow]"
        )
    if out_dir is not None:
        console.print(f"wrote {out_dir / 'result.json'} and {out_dir / 'trace.csv'}")
    if render_path is not None:
        console.print(f"wrote {render_path}")


@app.command("compare")
@user_errors
def compare_command(
    scenarios: Annotated[
        list[str], typer.Argument(help="Scenario YAML files (paths or built-in names).")
    ],
    methods: Annotated[
        str, typer.Option("--methods", help="Comma-separated learning rules, e.g. phri,quicklap.")
    ],
    utterances: Annotated[
        str,
        typer.Option(
            "--utterances",
            help="'paper' (each scenario's list) or a .txt/.yaml file of utterances.",
        ),
    ] = "paper",
    seeds: Annotated[
        int | None,
        typer.Option("--seeds", min=1, help="Use the first N seeds of the authors' sweep."),
    ] = None,
    seed_list: Annotated[
        str | None, typer.Option("--seed-list", help="Explicit comma-separated seeds.")
    ] = None,
    backend: BackendOpt = None,
    model: ModelOpt = None,
    api_base: ApiBaseOpt = None,
    cache: CacheOpt = None,
    no_cache: NoCacheOpt = False,
    offline: OfflineOpt = False,
    workers: Annotated[
        int | None, typer.Option("--workers", min=1, help="Worker processes (default: cores).")
    ] = None,
    max_concurrency: Annotated[
        int,
        typer.Option(
            "--max-concurrency",
            min=1,
            help="Episodes in flight at once (one process each) with a network backend.",
        ),
    ] = 8,
    out: Annotated[
        str, typer.Option("--out", help="Directory for results.csv, summary.json and figures.")
    ] = "qlap-results",
    regret: Annotated[bool, typer.Option("--regret", help="Also compute regret.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print summary.json to stdout.")] = False,
) -> None:
    """Run every (scenario, method, utterance, seed) episode; resume where a run stopped."""
    from concurrent.futures import ProcessPoolExecutor

    from qlap_cli import compare, outputs, report

    if seeds is not None and seed_list is not None:
        raise QlapError("give either --seeds N or --seed-list a,b,c, not both")
    seed_values = (
        _seed_list(seed_list) if seed_list is not None else compare.paper_seeds(seeds or 1)
    )
    scns = [assemble.scenario(s) for s in scenarios]
    names = [s.name for s in scns]
    if len(set(names)) != len(names):
        raise QlapError("two scenarios share a name; give each scenario file a distinct name")
    upds = assemble.method_list(methods)
    words = compare.read_utterances(utterances)
    settings = _backend_settings(model, api_base, cache, no_cache, offline)
    network = False
    if any(u.uses_language for u in upds):
        probe = assemble.backend(scns[0], backend, **settings)
        network = bool(getattr(probe, "network", False))
    out_dir = outputs.output_dir(out)
    jobs = compare.plan(scns, upds, words, seed_values, backend=backend, model=model)
    sweep_settings = compare.SweepSettings(
        backend=backend, backend_settings=settings, regret=regret
    )
    console = _console(stderr=as_json)
    if network:
        # Episodes waiting on a model: one process each, so their simulation CPU spreads over
        # the cores too; forked children inherit the client library the probe imported.
        executor = ProcessPoolExecutor(max_workers=max_concurrency, mp_context=_fork_context())
    else:
        executor = ProcessPoolExecutor(max_workers=workers or compare.default_workers())
    try:
        with SweepProgress(len(jobs)) as progress:
            outcome = compare.sweep(
                jobs,
                sweep_settings,
                out_dir,
                executor=executor,
                on_start=progress.skip,
                on_done=progress.advance,
            )
    except KeyboardInterrupt:
        executor.shutdown(wait=False, cancel_futures=True)
        typer.echo(
            f"interrupted: finished episodes are saved in {out_dir / compare.RESULTS}; "
            "rerun the same command to resume",
            err=True,
        )
        raise typer.Exit(130) from None
    executor.shutdown()
    console.print(
        f"{outcome.ran} episode{'' if outcome.ran == 1 else 's'} run, "
        f"{outcome.skipped} already done, {outcome.failed} rows failed"
        f" → {out_dir / compare.RESULTS}"
    )
    data = report.write_all(outcome.rows, out_dir, console)
    if as_json:
        echo_json(data)
    if data["failed"]:
        raise typer.Exit(1)


@app.command("report")
@user_errors
def report_command(
    directory: Annotated[str, typer.Argument(help="The --out directory of a sweep.")],
    as_json: Annotated[bool, typer.Option("--json", help="Print summary.json to stdout.")] = False,
) -> None:
    """Re-print a sweep's tables and redraw its figures from results.csv (finished or not)."""
    from pathlib import Path

    from qlap_cli import report

    out_dir = Path(directory)
    data = report.write_all(report.rows_from(out_dir), out_dir, _console(stderr=as_json))
    if as_json:
        echo_json(data)


def _fork_context():
    """Fork where the platform has it (no re-import per worker), else the default."""
    import multiprocessing

    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("fork" if "fork" in methods else None)


def _seed_list(text: str) -> list[int]:
    try:
        values = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise QlapError(f"--seed-list {text!r}: give whole numbers separated by commas") from None
    if not values or any(v < 0 for v in values):
        raise QlapError(f"--seed-list {text!r}: give one or more non-negative whole numbers")
    return list(dict.fromkeys(values))


app.add_typer(keys_app, name="keys")


def main() -> None:
    """Console-script entry point."""
    app(prog_name="qlap")


# Third-party plugins may add commands; loading them here keeps `qlap --help` complete.
try:
    plugins.load_plugins()
    plugins.pm.hook.register_commands(app=app)
except (QlapError, pluggy.PluginValidationError) as _err:
    typer.echo(f"error: {_err}", err=True)
    sys.exit(1)
