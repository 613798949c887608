"""The live person at the window, and the spectator of a study's demonstration.

A correction starts the moment the person acts on their device and lasts while they act,
plus a grace period after they let go (during it their input is neutral: the car holds its
speed and heading). Words typed in the window's box or spoken with push-to-talk go with the
correction in progress, or in its words-wait, else with the next one. When a correction
ends without words, the robot waits up to ``words_wait_s`` seconds for them.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from qlap_study.controls import Axes, ControlMap
from qlap_study.session import SessionLog

#: A correction starting this soon (s) after the previous one ended is one manoeuvre split.
SPLIT_WARNING_S = 2.0


class LivePerson:
    """A :class:`qlap_cli.episode.Person` driven by an input device at a window."""

    def __init__(
        self,
        device: Any,
        controls: ControlMap,
        window: Any,
        log: SessionLog,
        *,
        grace_steps: int,
        words_wait_s: float,
        speech: Any | None = None,
    ) -> None:
        self.device = device
        self.controls = controls
        self.window = window
        self.log = log
        self.grace_steps = grace_steps
        self.words_wait_s = words_wait_s
        self.speech = speech
        self.last_raw: dict[str, float] | None = None
        self._step = 0
        self._grace_left = 0
        self._correcting = False
        self._started = 0  # corrections begun so far
        self._open: int | None = None  # the correction that words go with now
        self._words: dict[int, list[dict[str, Any]]] = {}
        self._pending: list[dict[str, Any]] = []
        self._ended = False
        self._ended_at: float | None = None  # when the last correction was handed over
        window.on_words = self.typed
        if speech is not None:
            window.on_talk = self.talk
            window.device_talking = getattr(device, "talking", None)

    # -- the Person protocol -------------------------------------------------------------

    def act(self, step: int, world: Any) -> np.ndarray | None:
        self._step = step
        self.window.pump()
        if self.window.quit_requested:
            if not self._ended:
                self._ended = True
                self.log.event(step, "the person ended the session; the robot drove on alone")
            self._correcting = False
            self.window.correction = None
            return None
        axes = self.device.axes()
        if axes.active(self.device.deadzone):
            if not self._correcting:
                self._begin()
            self._correcting = True
            self._grace_left = self.grace_steps
        elif self._correcting and self._grace_left > 0:
            self._grace_left -= 1
            axes = Axes()
        else:
            self._correcting = False
        if not self._correcting:
            self.last_raw = None
            self.window.correction = None
            return None
        self.last_raw = axes.as_dict()
        self.window.correction = (self._open or 0) + 1, self._grace_left < self.grace_steps
        return self.controls.control(axes, world)

    def says(self, index: int, dphi: np.ndarray) -> str | None:
        self._open = index
        if not self._words.get(index) and self.words_wait_s > 0 and not self._ended:
            self.window.wait_for_words(self.words_wait_s, index + 1)
        self._open = None
        self._ended_at = time.monotonic()
        entries = self._words.pop(index, [])
        for entry in entries:
            entry["correction"] = index + 1
        return " ".join(e["text"] for e in entries) or None

    def continue_after(self, corrections: int) -> None:
        """A resumed session: the first ``corrections`` were replayed, so the person's next
        correction is number ``corrections + 1``."""
        self._started = corrections

    # -- words ---------------------------------------------------------------------------

    def _begin(self) -> None:
        self._open = self._started
        self._started += 1
        since = time.monotonic() - self._ended_at if self._ended_at is not None else None
        if since is not None and since < SPLIT_WARNING_S and self._started > 1:
            # One manoeuvre with a pause in it became two corrections: say so, so the person
            # knows the robot already learned from the first part (and its words).
            n = self._started
            self.log.journal.write("split", self._step, correction=n, after_s=round(since, 3))
            self.window.warn(
                f"You paused, so this is a new correction ({n}); correction {n - 1} was "
                "already learned, with the words you gave during it"
            )
        if self._pending:
            self._words.setdefault(self._open, []).extend(self._pending)
            self._pending = []

    def _attach(self, entry: dict[str, Any]) -> None:
        if self._open is None:
            self._pending.append(entry)
        else:
            self._words.setdefault(self._open, []).append(entry)

    def typed(self, text: str) -> None:
        """Words from the window's text box."""
        if text.strip():
            self._attach(self.log.heard(self._step, text.strip(), "typed"))

    def talk(self, pressed: bool) -> None:
        """The push-to-talk button went down (start recording) or up (transcribe)."""
        if pressed:
            self.speech.press()
            return
        self.window.status_now("transcribing…")
        spoken = self.speech.release()
        if spoken is None:
            return
        entry = self.log.heard(
            self._step, spoken.text, "spoken", audio=spoken.audio, transcription_s=spoken.seconds
        )
        if spoken.text:
            self._attach(entry)


class Spectator:
    """A :class:`qlap_cli.episode.Person` who only watches (Enter or Esc skips ahead)."""

    def __init__(self, window: Any) -> None:
        self.window = window

    def act(self, step: int, world: Any) -> np.ndarray | None:
        self.window.pump()
        return None

    def says(self, index: int, dphi: np.ndarray) -> str | None:
        return None
