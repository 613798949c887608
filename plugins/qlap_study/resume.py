"""Continuing an aborted session from its last completed correction.

An episode is determined by its seed, the person's control at every step and what the
language model answered. The aborted attempt's ``events.jsonl`` holds all three up to the
moment it stopped, so the resumed attempt replays them, as fast as it runs, up to the update
of the last correction that was finished, then hands the robot back to the person. The
replayed weights are checked against the recorded ones; a difference is written to the log
(``resume_mismatch``), never hidden.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from qlap_cli.backends import LanguageBackend, StageResult
from qlap_cli.errors import BackendError
from qlap_cli.interpretation import InterpretationRequest
from qlap_study.session import SessionLog


@dataclass(frozen=True)
class Resume:
    """What the aborted attempt ``source`` fixes: steps 1 … ``until`` and ``corrections``
    updates."""

    source: Path
    until: int  # the step of the last completed update (the person did not act there)
    corrections: int
    controls: Mapping[int, Mapping[str, Any]]  # step -> the control event
    words: Sequence[Sequence[Mapping[str, Any]]]  # per correction: its utterances
    replies: Sequence[Mapping[str, Any]]  # the language events, in order
    weights: Sequence[Sequence[float]]  # after each update


def from_events(source: Path, events: Sequence[Mapping[str, Any]]) -> Resume | None:
    """The resumable part of an aborted attempt, ``None`` when no correction was finished."""
    updates = [e for e in events if e["event"] == "update"]
    if not updates:
        return None
    until = int(updates[-1]["update_step"])
    controls = {int(e["step"]): e for e in events if e["event"] == "control" and e["step"] < until}
    replies = [
        e
        for e in events
        if e["event"] == "language"
        and e.get("stage") != "transcription"
        and e.get("update") is not None
        and e["update"] <= len(updates)
    ]
    return Resume(
        source=source,
        until=until,
        corrections=len(updates),
        controls=controls,
        words=[u.get("utterances", []) for u in updates],
        replies=replies,
        weights=[u["after"] for u in updates],
    )


class ResumingPerson:
    """Replays the aborted attempt's person up to ``resume.until``, then is ``person``."""

    def __init__(self, person: Any, resume: Resume, log: SessionLog, window: Any | None) -> None:
        self.person = person
        self.resume = resume
        self.log = log
        self.window = window
        self.handed_over = False
        self._raw: Mapping[str, float] | None = None
        if window is not None:
            window.fast_forward = True

    @property
    def last_raw(self) -> Mapping[str, float] | None:
        return self._raw if not self.handed_over else getattr(self.person, "last_raw", None)

    def act(self, step: int, world: Any) -> np.ndarray | None:
        if step <= self.resume.until:
            recorded = self.resume.controls.get(step)
            self._raw = None if recorded is None else recorded.get("raw")
            return None if recorded is None else np.array(recorded["control"], dtype=float)
        if not self.handed_over:
            self._hand_over(step)
        return self.person.act(step, world)

    def says(self, index: int, dphi: np.ndarray) -> str | None:
        if index >= self.resume.corrections:
            return self.person.says(index, dphi)
        texts = []
        for u in self.resume.words[index]:
            entry = self.log.heard(int(u["step"]), u["text"], u["source"])
            entry["correction"] = index + 1
            texts.append(u["text"])
        return " ".join(texts) or None

    def check(self, index: int, after: np.ndarray) -> None:
        """Log a difference between the replayed and the recorded weights of an update."""
        if index < self.resume.corrections:
            recorded = np.asarray(self.resume.weights[index], dtype=float)
            if not np.array_equal(recorded, after):
                self.log.journal.write(
                    "resume_mismatch", None, update=index + 1, recorded=recorded, replayed=after
                )

    def _hand_over(self, step: int) -> None:
        self.handed_over = True
        continue_after = getattr(self.person, "continue_after", None)
        if continue_after is not None:
            continue_after(self.resume.corrections)
        self.log.journal.write(
            "resumed", step, source=self.resume.source.name, corrections=self.resume.corrections
        )
        if self.window is not None:
            self.window.fast_forward = False
            n = self.resume.corrections
            learned = "your first correction" if n == 1 else f"your first {n} corrections"
            self.window.announce(
                "Continuing where you stopped",
                f"The robot has learned from {learned} again. Go on teaching it from here.",
                footer="Press Enter to go on",
            )


class ReplayedBackend(LanguageBackend):
    """Answers the recorded calls in order (a recorded failure fails again), then asks
    ``backend``."""

    def __init__(self, backend: LanguageBackend | None, replies: Sequence[Mapping[str, Any]]):
        self.backend = backend
        self.replies = list(replies)
        self.name = backend.name if backend is not None else "replayed"  # type: ignore[misc]
        self.network = bool(getattr(backend, "network", False))

    def _answer(self, stage: str, request: InterpretationRequest) -> StageResult:
        if self.replies and self.replies[0].get("stage") == stage:
            reply = self.replies.pop(0)
            if "error" in reply:
                raise BackendError(str(reply["error"]))
            return StageResult(reply.get("values", {}), {"replayed": True})
        if self.backend is None:
            raise BackendError("no language backend to continue the resumed session with")
        call = self.backend.attend if stage == "attention" else self.backend.prefer
        return call(request)

    def attend(self, request: InterpretationRequest) -> StageResult:
        return self._answer("attention", request)

    def prefer(self, request: InterpretationRequest) -> StageResult:
        return self._answer("preference", request)

    def describe(self) -> Mapping[str, Any]:
        return self.backend.describe() if self.backend is not None else {"backend": None}
