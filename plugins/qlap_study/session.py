"""Session folders: what a person did and said in one episode, as data.

``session.json`` is ``qlap run``'s result contract (weights per update, ΔΦ, interpretations,
final weights, NMSE) plus what only a person produces: ``utterances`` (step, text, source
typed/spoken/script, the correction they went with, the audio clip), the person's raw
``controls`` per step, ``language_calls`` (stage and seconds of each backend call),
``pauses`` (how long the robot stood still while it thought, per update) and ``events``.
Beside it: ``trace.csv`` (one row per step), ``scenario.yaml`` (the exact scenario, so the
folder replays on its own) and ``audio/`` when words were spoken.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from qlap_cli.backends import LanguageBackend, StageResult
from qlap_cli.errors import BackendError, QlapError
from qlap_cli.interpretation import InterpretationRequest
from qlap_study.events import EventLog

SESSION = "session.json"
TRACE = "trace.csv"
SCENARIO_COPY = "scenario.yaml"
AUDIO = "audio"
FORMAT = 1
SOURCES = ("typed", "spoken", "script")


@dataclass
class SessionLog:
    """Collects a session's person-side record while the episode runs."""

    input: str
    utterances: list[dict[str, Any]] = field(default_factory=list)
    controls: list[dict[str, Any]] = field(default_factory=list)
    language_calls: list[dict[str, Any]] = field(default_factory=list)
    pauses: list[dict[str, Any]] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)
    update_in_progress: int | None = None
    #: the append-only ``events.jsonl`` every record also goes to, as it happens
    journal: EventLog = field(default_factory=lambda: EventLog(None))
    device: str = ""  # what the person corrects with (a joystick's name, a script's path)

    def heard(
        self,
        step: int,
        text: str,
        source: str,
        *,
        audio: str | None = None,
        transcription_s: float | None = None,
    ) -> dict[str, Any]:
        """Record words the person gave at ``step``; ``correction`` is filled in when the
        words are handed to a correction."""
        if source not in SOURCES:
            raise ValueError(f"source must be one of {SOURCES}")
        entry: dict[str, Any] = {"step": step, "text": text, "source": source, "correction": None}
        if audio is not None:
            entry["audio"] = audio
        if transcription_s is not None:
            entry["transcription_s"] = round(transcription_s, 4)
        self.utterances.append(entry)
        self.journal.write("words", step, text=text, source=source, audio=audio)
        return entry

    def acted(self, step: int, control: np.ndarray, raw: Mapping[str, float] | None = None) -> None:
        entry: dict[str, Any] = {"step": step, "control": [float(c) for c in control]}
        if raw is not None:
            entry["raw"] = {k: round(float(v), 6) for k, v in raw.items()}
        self.controls.append(entry)
        self.journal.write("control", step, control=entry["control"], raw=entry.get("raw"))

    def paused(self, update: int, seconds: float) -> None:
        self.pauses.append({"update": update, "seconds": round(seconds, 4)})

    def event(self, step: int, what: str) -> None:
        self.events.append({"step": step, "event": what})
        self.journal.write("note", step, text=what)

    def as_dict(self) -> dict[str, Any]:
        return {
            "input": self.input,
            "utterances": self.utterances,
            "controls": self.controls,
            "language_calls": self.language_calls,
            "pauses": self.pauses,
            "events": self.events,
        }


class TimedBackend(LanguageBackend):
    """A backend that notes the stage and wall time of every call in a :class:`SessionLog`
    (any backend, mock included, so the timings of a session are always there)."""

    def __init__(self, backend: LanguageBackend, log: SessionLog) -> None:
        self.backend = backend
        self.log = log
        self.name = backend.name  # type: ignore[misc]
        self.network = bool(getattr(backend, "network", False))

    def _timed(self, stage: str, call: Any, *args: Any) -> Any:
        started = time.perf_counter()
        reply: dict[str, Any] = {}
        try:
            result = call(*args)
            if isinstance(result, StageResult):
                reply["values"] = dict(result.values)
            return result
        except BackendError as err:
            reply["error"] = str(err)
            raise
        finally:
            call_record = {
                "update": self.log.update_in_progress,
                "stage": stage,
                "seconds": round(time.perf_counter() - started, 4),
            }
            self.log.language_calls.append(call_record)
            # The reply goes to the event log so that a resumed block replays it exactly.
            self.log.journal.write("language", None, **call_record, **reply)

    def attend(self, request: InterpretationRequest) -> StageResult:
        return self._timed("attention", self.backend.attend, request)

    def prefer(self, request: InterpretationRequest) -> StageResult:
        return self._timed("preference", self.backend.prefer, request)

    def describe(self) -> Mapping[str, Any]:
        return self.backend.describe()

    @property
    def can_transcribe(self) -> bool:
        return callable(getattr(self.backend, "transcribe", None))

    def transcribe(self, path: Path) -> str:
        return self._timed("transcription", self.backend.transcribe, path)


def provenance(
    options: Any,
    scn: Any,
    method: str,
    label: str,
    device: str,
    extra: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """What every data file of a session carries: the software, when, the plan (by hash),
    the device and the input settings."""
    from qlap_cli import __version__
    from qlap_study.events import iso_now

    study = dict((extra or {}).get("study", {}))
    return {
        "qlap_version": __version__,
        "started": iso_now(),
        "scenario": scn.name,
        "method": method,
        "label": label,
        "plan": study.get("plan"),
        "plan_sha256": study.get("plan_sha256"),
        "participant": study.get("participant"),
        "device": device,
        "input": {
            "input": str(options.input),
            "speech": options.speech,
            "grace_s": options.grace_s,
            "words_wait_s": options.words_wait_s,
            "speed": options.speed,
            "joystick_axes": options.joystick_axes,
            "headless": options.headless,
        },
    }


def check_new_folder(out: Path, flag: str = "--out") -> None:
    """A session is never written over another: one-line error if ``out`` holds one."""
    if (out / SESSION).exists():
        raise QlapError(f"{flag} {out}: already holds a session; choose a new folder so it is kept")


def write_session(
    out: Path, result: Any, log: SessionLog, extra: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """Write ``session.json``, ``trace.csv`` and ``scenario.yaml`` into ``out``; returns the
    session data."""
    from qlap_cli import outputs

    data = {
        "kind": "qlap-session",
        "session_format": FORMAT,
        **result.as_dict(),
        **log.as_dict(),
        **(extra or {}),
    }
    scn = result.scenario
    if scn.path is not None and Path(scn.path).is_file():
        outputs.atomic_write_text(out / SCENARIO_COPY, Path(scn.path).read_text(encoding="utf-8"))
    outputs.atomic_write_text(out / TRACE, outputs.csv_text(result.trace_rows()))
    outputs.write_json(out / SESSION, data)
    return data


def read_session(folder: Path) -> dict[str, Any]:
    """The data of a session folder, or a one-line error saying what is wrong with it."""
    path = folder / SESSION if folder.is_dir() else folder
    if not path.is_file():
        raise QlapError(f"{folder}: has no {SESSION}; pass a folder written by qlap play --out")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise QlapError(f"{path}: cannot read the session ({err})") from None
    if not isinstance(data, dict) or data.get("kind") != "qlap-session":
        raise QlapError(f'{path}: is not a qlap session (no "kind": "qlap-session")')
    if data.get("session_format") != FORMAT:
        raise QlapError(
            f"{path}: session_format {data.get('session_format')!r}; this qlap reads {FORMAT}"
        )
    return data


def session_scenario(folder: Path, data: Mapping[str, Any]) -> Any:
    """The scenario a session ran: its own copy first, else the path it recorded."""
    from qlap_cli import assemble

    copy = folder / SCENARIO_COPY
    if copy.is_file():
        return assemble.scenario(copy)
    recorded = data.get("scenario_path")
    if recorded and Path(recorded).is_file():
        return assemble.scenario(recorded)
    raise QlapError(
        f"{folder}: has no {SCENARIO_COPY} and its scenario {recorded!r} is gone; "
        f"copy the scenario file into the folder as {SCENARIO_COPY}"
    )
