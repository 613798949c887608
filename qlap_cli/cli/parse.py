"""``qlap parse``: one utterance, interpreted in a correction's context, and each rule's Δθ."""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
import typer

from qlap_cli import assemble, plugins
from qlap_cli.cli.common import (
    DEFAULT_BACKEND,
    ERROR_CHARS,
    BackendChoice,
    backend_options,
    echo_json,
    make_console,
    parse_assignments,
    user_errors,
    utterance_argument,
)
from qlap_cli.errors import BackendError, InterpretationError, QlapError
from qlap_cli.terminal import inert


@user_errors
@backend_options
def parse_command(
    text: Annotated[
        str | None,
        typer.Argument(
            help="What the person said, e.g. 'Steer clear of the cone.' (or give --audio)."
        ),
    ] = None,
    scenario: Annotated[
        str | None,
        typer.Option(
            "--scenario",
            "-s",
            help="Scenario YAML (a path, or a name from `qlap scenarios`); default driving/c "
            "or QLAP_DEFAULT_SCENARIO.",
        ),
    ] = None,
    audio: Annotated[
        str | None,
        typer.Option("--audio", help="A recording (.wav) to transcribe and parse instead of TEXT."),
    ] = None,
    dphi: Annotated[
        list[str] | None,
        typer.Option(
            "--dphi",
            help="Feature change of the correction, NAME=VALUE; repeatable; others are 0. "
            "Default: the scenario's example_correction (its first correction).",
        ),
    ] = None,
    weights: Annotated[
        list[str] | None,
        typer.Option(
            "--weights", help="Current weight NAME=VALUE; repeatable; default: the initial weights."
        ),
    ] = None,
    methods: Annotated[
        str | None,
        typer.Option(
            "--methods",
            help="Comma-separated rules whose Δθ to show (default: every installed rule that "
            "uses the words or ΔΦ; no-context and no-context-reference, which read the words "
            "again without ΔΦ (and weights), only when named).",
        ),
    ] = None,
    backend: BackendChoice = DEFAULT_BACKEND,
    no_context: Annotated[
        bool,
        typer.Option(
            "--no-context",
            help="Also read the words without ΔΦ and show the no-context rule (2 more calls).",
        ),
    ] = False,
    as_json: Annotated[
        bool,
        typer.Option(
            "--json", help="Print one JSON object (on failure: the error and the model's replies)."
        ),
    ] = False,
) -> None:
    """Interpret one utterance in a correction's context and show each rule's Δθ.

    With no --scenario and no --dphi, `qlap parse "Steer clear of the cone."` reads the words
    in scenario driving/c's first correction."""
    from qlap_cli.explain import default_methods, explain
    from qlap_cli.interpreter import Interpreter

    if text is not None:
        text = utterance_argument(text, "TEXT")
    spec = scenario or assemble.default_scenario()
    scn = assemble.scenario(spec)
    names = scn.feature_names
    changes = parse_assignments(dphi or [], names, "--dphi")
    current = parse_assignments(weights or [], names, "--weights")
    dphi_vec = np.array([changes.get(n, 0.0) for n in names])
    source = "--dphi" if dphi else "none"
    if not dphi and scn.example_correction is not None:
        dphi_vec, source = scn.example_correction.copy(), "example_correction"
    theta = np.array([current.get(n, w) for n, w in zip(names, scn.initial_weights, strict=True)])
    if methods is None:
        rules = default_methods(_loadable_rules())
    else:
        rules = assemble.method_list(methods)
    audio_path = _audio_path(text, audio)
    lm = backend.build(scn)
    if audio_path is not None:
        text = _transcribe(lm, audio_path)
        # stdout stays pure JSON with --json
        typer.echo(f"transcript: {inert(text, ERROR_CHARS)}", err=as_json)
    interpreter = Interpreter(lm, scn.features, scn.environment, seed=scn.seed)
    if no_context and "no-context" not in {r.name for r in rules}:
        rules = [*rules, assemble.updater_option("no-context", "--no-context")]
    try:
        report = explain(scn, interpreter, {r.name: r for r in rules}, text, dphi_vec, theta)
    except (InterpretationError, BackendError) as err:
        raise _failure(err, lm, as_json) from None
    report["context"] = {
        "scenario": spec,
        "scenario_given": scenario is not None,
        "dphi_source": source,
    }
    if as_json:
        echo_json(report)
    else:
        _print_parse(report)


def _failure(err: InterpretationError | BackendError, lm: Any, as_json: bool) -> QlapError:
    """The one-line error of a failed reading, naming what the model last said; with
    ``--json``, the error and every reply are printed first, so nothing the model said is lost."""
    from qlap_cli.serialize import jsonable

    scrub = getattr(lm, "scrub", None) or (lambda s: s)
    trace = _scrubbed(jsonable(err.trace), scrub)
    message = scrub(str(err))
    if as_json:
        echo_json({"error": message, "trace": trace})
    stages = [s for s in trace.values() if isinstance(s, dict)]
    replies = [r for stage in stages for r in stage.get("replies", [])]
    if replies:
        said = " ".join(str(replies[-1]).split())
        message += f"; the model last said: {said[:200]}{'…' if len(said) > 200 else ''}"
    return QlapError(message)


def _scrubbed(value: Any, scrub) -> Any:
    """``value`` with ``scrub`` applied to every string in it."""
    if isinstance(value, dict):
        return {k: _scrubbed(v, scrub) for k, v in value.items()}
    if isinstance(value, list):
        return [_scrubbed(v, scrub) for v in value]
    return scrub(value) if isinstance(value, str) else value


def _loadable_rules() -> list[Any]:
    """Every installed rule; one whose code does not load is left out with a warning."""
    registry = plugins.updaters()
    out = []
    for name in registry.names():
        try:
            out.append(registry.load(name))
        except QlapError as err:
            plugins.warn(f"{err}; it is left out of this table")
    return out


def _context_line(report: dict[str, Any]) -> str:
    """Which scenario and which ΔΦ the reading used, and how to choose others."""
    context = report["context"]
    where = f"scenario {context['scenario']}"
    if not context["scenario_given"]:
        where += " (the default; choose with --scenario)"
    source = context["dphi_source"]
    if source == "example_correction":
        what = "ΔΦ from its example_correction, the first correction of its own episode"
    elif source == "none":
        what = "ΔΦ = 0 (no --dphi given, and the scenario ships no example_correction)"
    else:
        what = "ΔΦ from --dphi (other features 0)"
    return f"{where} · {what}"


def _audio_path(text: str | None, audio: str | None):
    """The ``--audio`` file to transcribe (``None`` when TEXT is given), or a one-line error."""
    from pathlib import Path

    if audio is None:
        if text is None:
            raise QlapError(
                "give what the person said as TEXT ('' for a silent correction), "
                "or a recording with --audio FILE"
            )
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


def _term_columns(
    terms: dict[str, dict[str, dict[str, float]]],
) -> list[tuple[str, dict[str, float]]]:
    """The columns of the rules' own terms (``explain()``): one per term name when every rule
    reporting it agrees (QuickLAP and language-only share w_φ, w_μ), else one per rule."""
    columns: list[tuple[str, dict[str, float]]] = []
    names = dict.fromkeys(term for explained in terms.values() for term in explained)
    for term in names:
        values = [(rule, explained[term]) for rule, explained in terms.items() if term in explained]
        if all(v == values[0][1] for _, v in values):
            columns.append((term, values[0][1]))
        else:
            columns.extend((f"{rule}·{term}", v) for rule, v in values)
    return columns


def _print_parse(report: dict[str, Any]) -> None:
    from rich.table import Table

    backend = report["backend"]["backend"]
    names = report["features"]
    console = make_console()
    console.print(_context_line(report), soft_wrap=True)
    said = "(silence)" if report["silent"] else f"“{report['utterance']}”"
    table = Table(title=f"{said} — {report['scenario']}, backend {backend}")
    table.add_column("feature", no_wrap=True)
    keys = {
        "ΔΦ": "dphi",
        "gate r": "gate",
        "conf m": "confidence",
        "μ": "mu",
    }
    for column in keys:
        table.add_column(column, justify="right")
    terms = _term_columns(report["terms"])
    for column, _ in terms:
        table.add_column(column, justify="right")
    for name in names:
        table.add_row(
            name,
            *(f"{report[key][name]:+.3f}" for key in keys.values()),
            *(f"{values[name]:+.3f}" for _, values in terms),
        )
    console.print(table)
    if report["silent"]:
        console.print(
            "silence: no language model asked; read as gate 1, confidence 0, μ 0, as in qlap "
            "run (docs/humans.md#silence)"
        )
    for reading in [] if report["silent"] else report["withheld"]:
        shown = {"ΔΦ": reading["dphi_shown"], "weights": reading["weights_shown"]}
        hidden = [what for what, seen in shown.items() if not seen]
        title = f"what {', '.join(reading['methods'])} read without {' or '.join(hidden)}"
        if "error" in reading:
            console.print(
                f"{title} failed, so {', '.join(reading['methods'])} has no Δθ: {reading['error']}",
                style="yellow",
            )
            continue
        withheld = Table(title=title)
        withheld.add_column("feature", no_wrap=True)
        for column in ("gate r", "conf m", "μ"):
            withheld.add_column(column, justify="right")
        for name in names:
            withheld.add_row(
                name, *(f"{reading[key][name]:+.3f}" for key in ("gate", "confidence", "mu"))
            )
        console.print(withheld)
    # The authors' code variants get a table of their own, so no rule's name is cut short.
    reference = [m for m in report["delta"] if m.endswith("-reference")]
    for title, methods in (
        ("Δθ each rule would apply", [m for m in report["delta"] if m not in reference]),
        ("Δθ of the authors' code variants (0/1 gate, μ uncapped)", reference),
    ):
        if not methods:
            continue
        deltas = Table(title=title)
        deltas.add_column("feature", no_wrap=True)
        for method in methods:
            deltas.add_column(method, justify="right", no_wrap=True)
        for name in names:
            deltas.add_row(name, *(f"{report['delta'][m][name]:+.3f}" for m in methods))
        console.print(deltas)
    reason = report["trace"].get("attention", {}).get("reason")
    if reason:
        console.print(f"attention: {reason}")
