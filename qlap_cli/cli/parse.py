"""``qlap parse``: one utterance, interpreted in a correction's context, and each rule's Δθ."""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
import typer

from qlap_cli import assemble, plugins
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
    parse_assignments,
    user_errors,
)
from qlap_cli.errors import QlapError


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
        scn, backend, **backend_settings(model, api_base, cache, no_cache, offline)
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


def _print_parse(report: dict[str, Any]) -> None:
    from rich.table import Table

    backend = report["backend"]["backend"]
    names = report["features"]
    console = make_console()
    said = "(silence)" if report["silent"] else f"“{report['utterance']}”"
    table = Table(title=f"{said} — {report['scenario']}, backend {backend}")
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
    if report["silent"]:
        console.print("silence: nothing attended and no language model asked")
    for reading in [] if report["silent"] else report["withheld"]:
        shown = {"ΔΦ": reading["dphi_shown"], "weights": reading["weights_shown"]}
        hidden = [what for what, seen in shown.items() if not seen]
        title = f"what {', '.join(reading['methods'])} read without {' or '.join(hidden)}"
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
