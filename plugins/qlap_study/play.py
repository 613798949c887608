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

from qlap_cli import runner
from qlap_cli.episode import Moment, Person
from qlap_cli.errors import QlapError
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
    """Wraps a person for the session: logs their controls, takeovers and releases, times
    the robot's pauses, writes each update to the event log and keeps the window (if any)
    up to date."""

    def __init__(self, person: Person, log: SessionLog, window: Any | None = None) -> None:
        self.person = person
        self.log = log
        self.window = window
        self._thinking_since = 0.0
        self._driving = False
        self._last_step = 0

    def act(self, step: int, world: Any) -> np.ndarray | None:
        self._last_step = step
        control = self.person.act(step, world)
        if (control is not None) != self._driving:
            self._driving = control is not None
            self.log.journal.write("takeover" if self._driving else "release", step)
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

    def updated(self, update: runner.Update) -> None:
        number = update.correction.index + 1
        self.log.paused(number, time.perf_counter() - self._thinking_since)
        self.log.update_in_progress = None
        corr = update.correction
        journal = self.log.journal
        if update.interpretation is not None or update.fallback is not None:
            interp = {k: v for k, v in (update.interpretation or {}).items() if k != "trace"}
            journal.write("interpretation", self._last_step, update=number, **interp,
                          fallback=update.fallback)  # fmt: skip
        journal.write(
            "update",
            self._last_step,
            update=number,
            steps=[corr.start, corr.end],
            update_step=corr.end + 1,
            words=corr.words,
            utterances=[
                {k: u[k] for k in ("step", "text", "source")}
                for u in self.log.utterances
                if u["correction"] == number
            ],
            dphi=corr.dphi,
            before=update.before,
            after=update.after,
            effective_dtheta=update.after - update.before,
        )
        check = getattr(self.person, "check", None)
        if check is not None:
            check(corr.index, update.after)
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
    resume: Any | None = None,
) -> runner.RunResult:
    """Run one episode with ``person`` correcting; ``log`` collects their side of it.
    ``resume`` (:class:`qlap_study.resume.Resume`): replay an aborted attempt up to its last
    completed correction first."""
    if window is not None:
        window.start(scn, domain)
    if resume is not None:
        from qlap_study.resume import ReplayedBackend, ResumingPerson

        person = ResumingPerson(person, resume, log, window)
        if resume.replies or backend is not None:
            backend = ReplayedBackend(backend, resume.replies)
    timed = TimedBackend(backend, log) if backend is not None else None
    watched = Watched(person, log, window)
    return runner.run(
        scn,
        domain,
        updater,
        timed,
        seed=seed,
        person=watched,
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
    from qlap_cli import outputs
    from qlap_study.session import check_new_folder

    if out is None:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        out = str(Path("qlap-sessions") / f"{stamp}-{scenario}-{method}")
    path = Path(out)
    check_new_folder(path)
    return outputs.output_dir(path)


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
    resume: Any | None = None,
) -> dict[str, Any]:
    """One session from start to folder: build the person for ``options`` (and a window,
    unless headless or given one, which then stays open), run it, write ``out``.
    ``label`` is what the window calls the method (the study hides the real name).

    Everything is written to ``out/events.jsonl`` as it happens. Ctrl-C or SIGTERM writes
    an ``aborted`` event and re-raises ``KeyboardInterrupt``; an earlier unfinished attempt
    in ``out`` is kept as ``aborted-N.events.jsonl``. ``resume`` continues such an attempt
    from its last completed correction (see :mod:`qlap_study.resume`)."""
    from qlap_cli import assemble
    from qlap_cli.progress import EpisodeProgress
    from qlap_study.events import EVENTS, EventLog, Terminated, keep_aborted
    from qlap_study.session import check_new_folder, provenance, write_session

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
    outer_journal = getattr(window, "journal", None)
    try:
        if window is not None:
            window.prepare(scn, label)
        dom = domain if domain is not None else assemble.domain(scn)
        person = _person(spec, scn, dom, log, options, window, speech)
        keep_aborted(out)
        stage = (extra or {}).get("study", {}).get("stage")
        log.journal = EventLog(out / EVENTS, **({"stage": stage} if stage else {}))
        if window is not None:
            window.journal = log.journal
        about = provenance(options, scn, updater.name, label, log.device, extra)
        log.journal.write("start", None, **about,
                          resumed_from=None if resume is None else resume.source.name)  # fmt: skip
        try:
            if window is None:
                with EpisodeProgress(scn.episode.steps, f"{scn.name} {updater.name}") as advance:
                    result = play(scn, dom, updater, backend, person, log, seed=seed,
                                  progress=advance, resume=resume)  # fmt: skip
            else:
                result = play(scn, dom, updater, backend, person, log, seed=seed, window=window,
                              resume=resume)  # fmt: skip
        except KeyboardInterrupt as err:
            signal_name = "SIGTERM" if isinstance(err, Terminated) else "SIGINT"
            log.journal.write("aborted", None, signal=signal_name)
            raise
        extra = {"label": label, **(extra or {}), "provenance": about}
        if resume is not None:
            extra["resumed_from"] = {
                "events": resume.source.name,
                "corrections": resume.corrections,
            }
        data = write_session(out, result, log, extra)
        from qlap_study.study.export import write_beside

        write_beside(out, data)
        log.journal.write("finished", None, status=data["status"], nmse=data["nmse"])
        return data
    finally:
        log.journal.close()
        if window is not None:
            window.journal = outer_journal
        if own_window:
            window.close()


def _person(
    spec: InputSpec,
    scn: Any,
    dom: Any,
    log: SessionLog,
    options: Options,
    window: Any | None,
    speech: Any | None,
) -> Person:
    from qlap_study.controls import SIZES, control_map, step_seconds

    if not spec.live:
        from qlap_study.script import ScriptedPerson, read_script

        scale = getattr(dom, "control_scale", None)
        script = read_script(spec.path, scn.episode.steps, SIZES.get(scn.domain), scale)
        log.device = f"script {spec.path}"
        return ScriptedPerson(script, log)
    from qlap_study.devices import open_device
    from qlap_study.persons import LivePerson

    controls = control_map(scn.domain, dom)
    device = open_device(spec.kind, dom, window, options.joystick_axes)
    log.device = getattr(device, "name", spec.kind)
    return LivePerson(
        device,
        controls,
        window,
        log,
        grace_steps=round(options.grace_s / step_seconds(scn.domain, dom)),
        words_wait_s=options.words_wait_s,
        speech=speech,
    )


def watch(window: Any, scn: Any, domain: Any, weights: Any, title: str) -> None:
    """Let the person watch the robot drive with ``weights``, no corrections (a study's
    demonstration and learned-behaviour stages); Enter skips to the end."""
    from qlap_cli.episode import run_episode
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
