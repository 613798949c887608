"""Push-to-talk (``--speech``): record while the talk button is held, save the clip in the
session's ``audio/`` folder, transcribe it with the language backend's speech model (the same
path as ``qlap parse --audio``)."""

from __future__ import annotations

import time
import wave
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from qlap_cli.api import MissingExtraError, QlapError
from qlap_study.session import AUDIO

RATE = 16_000  # Whisper's rate; mono 16-bit
SHORTEST_S = 0.25  # shorter presses are slips of the finger, not words


class Microphone:
    """The default input device through sounddevice (PortAudio)."""

    def __init__(self, sounddevice: Any) -> None:
        self.sd = sounddevice
        self._chunks: list[np.ndarray] = []
        self._stream = None

    def start(self) -> None:
        self._chunks = []
        self._stream = self.sd.InputStream(
            samplerate=RATE, channels=1, dtype="int16", callback=self._take
        )
        self._stream.start()

    def _take(self, data: np.ndarray, frames: int, at: Any, status: Any) -> None:
        self._chunks.append(data.copy())

    def stop(self) -> np.ndarray:
        if self._stream is not None:
            self._stream.stop()
            self._stream.close()
            self._stream = None
        if not self._chunks:
            return np.zeros(0, dtype=np.int16)
        return np.concatenate(self._chunks).reshape(-1).astype(np.int16)


def write_wav(path: Path, samples: np.ndarray, rate: int = RATE) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with wave.open(str(path), "wb") as out:
        out.setnchannels(1)
        out.setsampwidth(2)
        out.setframerate(rate)
        out.writeframes(np.asarray(samples, dtype=np.int16).tobytes())


@dataclass(frozen=True)
class Spoken:
    text: str
    audio: str  # relative to the session folder
    seconds: float  # transcription time


class PushToTalk:
    """Records between :meth:`press` and :meth:`release`; ``release`` returns the words."""

    def __init__(self, microphone: Any, transcribe: Callable[[Path], str], folder: Path) -> None:
        self.microphone = microphone
        self.transcribe = transcribe
        self.folder = folder
        self.clips = 0
        self.recording = False

    @classmethod
    def open(cls, backend: Any, folder: Path) -> PushToTalk:
        """Push-to-talk on the default microphone, or a one-line error naming what is missing."""
        transcribe = getattr(backend, "transcribe", None)
        if transcribe is None:
            name = backend.describe()["backend"] if backend is not None else "no"
            raise QlapError(
                f"--speech: the {name} backend cannot transcribe speech; use --backend openai "
                "(Whisper), or type the words in the window"
            )
        try:
            import sounddevice
        except ImportError:
            raise MissingExtraError("--speech", "sounddevice", "speech") from None
        except OSError:
            raise QlapError(
                "--speech: sounddevice needs the PortAudio library; install it "
                "(apt-get install libportaudio2, brew install portaudio)"
            ) from None
        try:
            sounddevice.check_input_settings(samplerate=RATE, channels=1, dtype="int16")
        except Exception as err:  # noqa: BLE001 - PortAudio reports a missing microphone many ways
            raise QlapError(f"--speech: no usable microphone ({err})") from None
        return cls(Microphone(sounddevice), transcribe, folder)

    def press(self) -> None:
        if not self.recording:
            self.recording = True
            self.microphone.start()

    def release(self) -> Spoken | None:
        """Stop recording; the clip and its transcript (empty for silence; ``None`` for a
        press too short to hold words)."""
        if not self.recording:
            return None
        self.recording = False
        samples = self.microphone.stop()
        if len(samples) < SHORTEST_S * RATE:
            return None
        self.clips += 1
        relative = f"{AUDIO}/utterance-{self.clips}.wav"
        write_wav(self.folder / relative, samples)
        started = time.perf_counter()
        text = (self.transcribe(self.folder / relative) or "").strip()
        seconds = time.perf_counter() - started
        return Spoken(text, relative, seconds)
