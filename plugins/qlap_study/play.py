"""One session: a person (live or scripted) corrects the robot through the same runner,
interpreter and rule as ``qlap run``; the session folder records it.

With a window the loop runs in real time at the scenario's ``dt``; at each update the robot
stands still while the language model thinks (the window says so) and goes on with the new
weights. Headless, the same loop runs as fast as it can.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from qlap_cli.api import Moment, Person, QlapError, RunResult, Update
from qlap_study.session import SessionLog, TimedBackend

LIVE_INPUTS = ("keyboard", "joystick", "spacemouse")


@dataclass(frozen=True)
class InputSpec:
    """``--input``: a live device, or ``script`` with the script's path."""

    kind: str
    path: Path | None = None

    @classmethod
    def parse(cls, text: str) -> InputSpec:
        kind, sep, rest = text.partition(":")
        if kind == "script":
            if not sep or not rest:
                raise QlapError("--input script: give the file, e.g. --input script:moves.jsonl")
            return cls("script", Path(rest))
        if sep or kind not in LIVE_INPUTS:
            raise QlapError(f"--input {text}: choose keyboard, joystick, spacemouse or script:FILE")
        return cls(kind)

    @property
    def live(self) -> bool:
        return self.kind != "script"

    def __str__(self) -> str:
        return f"script:{self.path}" if self.path is not None else self.kind


class Watched:
    """Wraps a person for the session: logs their controls, times the robot's pauses and
    keeps the window (if any) up to date."""

    def __init__(self, person: Person, log: SessionLog, window: Any | None = None) -> None:
        self.person = person
        self.log = log
        self.window = window
        self._thinking_since = 0.0

    def act(self, step: int, world: Any) -> np.ndarray | None:
        control = self.person.act(step, world)
        if control is not None:
            self.log.acted(step, control, getattr(self.person, "last_raw", None))
        return control

    def says(self, index: int, dphi: np.ndarray) -> str | None:
        self.log.update_in_progress = index + 1
        words = self.person.says(index, dphi)
        self._thinking_since = time.perf_counter()
        if self.window is not None:
            self.window.thinking(words)
        return words

    def observe(self, moment: Moment) -> None:
        if self.window is not None:
            self.window.show(moment)

    def updated(self, update: Update) -> None:
        self.log.paused(update.correction.index + 1, time.perf_counter() - self._thinking_since)
        self.log.update_in_progress = None
        if self.window is not None:
            self.window.learned(update)


def play(
    scn: Any,
    domain: Any,
    updater: Any,
    backend: Any | None,
    person: Person,
    log: SessionLog,
    *,
    seed: int | None = None,
    window: Any | None = None,
    progress: Any | None = None,
) -> RunResult:
    """Run one episode with ``person`` correcting; ``log`` collects their side of it."""
    from qlap_cli.api import evaluate

    timed = TimedBackend(backend, log) if backend is not None else None
    watched = Watched(person, log, window)
    if window is not None:
        window.start(scn, domain)
    return evaluate(
        scn,
        updater,
        timed,
        watched,
        domain=domain,
        seed=seed,
        replay=False,
        progress=progress,
        observe=watched.observe,
        on_update=watched.updated,
    )


@dataclass(frozen=True)
class Options:
    """How a session takes its input (see ``qlap play --help``)."""

    input: InputSpec
    headless: bool = False
    speech: bool = False
    grace_s: float = 0.5
    words_wait_s: float = 3.0
    speed: float = 1.0
    joystick_axes: str | None = None


def session_folder(out: str | None, scenario: str, method: str) -> Path:
    """``--out`` as a new, writable session folder (default: a timestamped one)."""
    from qlap_cli.api import output_dir
    from qlap_study.session import check_new_folder

    if out is None:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        out = str(Path("qlap-sessions") / f"{stamp}-{scenario}-{method}")
    path = Path(out)
    check_new_folder(path)
    return output_dir(path)


def run_block(
    scn: Any,
    updater: Any,
    backend: Any | None,
    options: Options,
    out: Path,
    *,
    seed: int | None = None,
    label: str,
    window: Any | None = None,
    domain: Any | None = None,
    extra: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """One session from start to folder: build the person for ``options`` (and a window,
    unless headless or given one, which then stays open), run it, write ``out``.
    ``label`` is what the window calls the method (the study hides the real name)."""
    from qlap_cli.api import EpisodeProgress, build_domain
    from qlap_study.session import check_new_folder, write_session

    check_new_folder(out)
    spec = options.input
    if options.headless and spec.live:
        raise QlapError(
            f"--headless: a live person needs the window; use --input script:FILE "
            f"or leave out --headless (got --input {spec})"
        )
    if options.speech and not spec.live:
        raise QlapError("--speech: a script already gives its words; use --speech with live input")
    log = SessionLog(input=str(spec))
    speech = None
    if options.speech:
        from qlap_study.speech import PushToTalk

        speech = PushToTalk.open(backend, out)
    own_window = window is None and not options.headless
    if own_window:
        from qlap_study.window import Window

        window = Window(title=f"qlap play · {scn.title or scn.name}", speed=options.speed)
    try:
        if window is not None:
            window.prepare(scn, label)
        dom = domain if domain is not None else build_domain(scn)
        person = _person(spec, scn, dom, log, options, window, speech)
        if window is None:
            with EpisodeProgress(scn.episode.steps, f"{scn.name} {updater.name}") as advance:
                result = play(scn, dom, updater, backend, person, log, seed=seed, progress=advance)
        else:
            result = play(scn, dom, updater, backend, person, log, seed=seed, window=window)
    finally:
        if own_window:
            window.close()
    extra = {"label": label, **(extra or {})}
    return write_session(out, result, log, extra)


def _person(
    spec: InputSpec,
    scn: Any,
    dom: Any,
    log: SessionLog,
    options: Options,
    window: Any | None,
    speech: Any | None,
) -> Person:
    from qlap_study.controls import control_map, control_size, step_seconds

    if not spec.live:
        from qlap_study.script import ScriptedPerson, read_script

        script = read_script(spec.path, scn.episode.steps, control_size(dom))
        return ScriptedPerson(script, log)
    from qlap_study.devices import open_device
    from qlap_study.persons import LivePerson

    controls = control_map(scn.domain, dom)
    device = open_device(spec.kind, dom, window, options.joystick_axes)
    return LivePerson(
        device,
        controls,
        window,
        log,
        grace_steps=round(options.grace_s / step_seconds(dom)),
        words_wait_s=options.words_wait_s,
        speech=speech,
    )


def watch(window: Any, scn: Any, domain: Any, weights: Any, title: str) -> None:
    """Let the person watch the robot drive with ``weights``, no corrections (a study's
    demonstration and learned-behaviour stages); Enter skips to the end."""
    from qlap_cli.api import run_episode
    from qlap_study.persons import Spectator

    def never(correction: Any, theta: np.ndarray) -> np.ndarray:
        raise AssertionError("a spectator never corrects")

    window.prepare(scn, title, watching=True)
    window.start(scn, domain)
    run_episode(
        domain,
        seed=scn.seed,
        initial_weights=np.asarray(weights, dtype=float),
        steps=scn.episode.steps,
        person=Spectator(window),
        update=never,
        observe=window.show,
    )
