"""A scripted person (``--input script:FILE``): JSON lines, one action per line.

``{"step": N, "control": [...]}`` is the person's control at step N (consecutive steps form
one correction); ``{"step": N, "say": "TEXT"}`` is words at step N, which go with the
correction in progress at N, or else with the next one. A line may carry both. Blank lines
and lines starting with ``#`` are skipped. Every mistake is one line naming the file, the
line and the fix.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from qlap_cli.errors import QlapError
from qlap_study.session import SessionLog

KEYS = ("step", "control", "say")


@dataclass(frozen=True)
class Script:
    """A validated script: controls by step, the corrections they form, words per correction."""

    path: Path
    controls: dict[int, np.ndarray]
    corrections: tuple[tuple[int, int], ...]
    words: tuple[tuple[tuple[int, str], ...], ...]  # per correction: (step, text) in order


def read_script(
    path: str | Path,
    steps: int,
    control_size: int | None = None,
    control_scale: Any | None = None,
) -> Script:
    """Read ``path`` for an episode of ``steps`` steps whose controls have ``control_size``
    numbers (``None``: any one size), each within ± the domain's ``control_scale`` (its
    full control, where the domain declares one)."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except FileNotFoundError:
        raise QlapError(f"--input script:{path}: no such file; pass a .jsonl script") from None
    except (OSError, UnicodeDecodeError) as err:
        raise QlapError(f"--input script:{path}: cannot read it ({err})") from None
    controls: dict[int, np.ndarray] = {}
    said: list[tuple[int, str, int]] = []
    for number, line in enumerate(lines, start=1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        where = f"{path}: line {number}"
        item = _line(text, where)
        step = item["step"]
        if isinstance(step, bool) or not isinstance(step, int) or not 1 <= step <= steps:
            raise QlapError(f'{where}: "step" must be a whole number from 1 to {steps}')
        if "control" in item:
            if step in controls:
                raise QlapError(f"{where}: step {step} already has a control; give one per step")
            controls[step] = _control(item["control"], where, control_size)
            control_size = len(controls[step])
            _in_range(controls[step], where, control_scale)
        if "say" in item:
            words = item["say"]
            if not isinstance(words, str) or not words.strip():
                raise QlapError(f'{where}: "say" must be the words as non-empty text')
            said.append((step, words.strip(), number))
    corrections = _runs(sorted(controls))
    if corrections and corrections[-1][1] >= steps:
        a, b = corrections[-1]
        raise QlapError(
            f"{path}: the correction at steps {a}-{b} reaches the last step {steps}, so it "
            f"would never be applied; end it by step {steps - 1}"
        )
    words: list[list[tuple[int, str]]] = [[] for _ in corrections]
    for step, text, number in sorted(said):
        index = next((i for i, (_, b) in enumerate(corrections) if step <= b), None)
        if index is None:
            raise QlapError(
                f"{path}: line {number}: the words at step {step} come after the last "
                f"correction, so no update would hear them; move them to a correction's steps"
            )
        words[index].append((step, text))
    return Script(path, controls, tuple(corrections), tuple(tuple(w) for w in words))


def _line(text: str, where: str) -> dict[str, Any]:
    try:
        item = json.loads(text)
    except json.JSONDecodeError as err:
        raise QlapError(f"{where}: not JSON ({err.msg}); write one object per line") from None
    if not isinstance(item, dict):
        raise QlapError(f'{where}: must be a JSON object such as {{"step": 3, "say": "Hi"}}')
    unknown = [k for k in item if k not in KEYS]
    if unknown:
        raise QlapError(f"{where}: unknown key {unknown[0]!r}; use step, control and say")
    if "step" not in item or not ({"control", "say"} & set(item)):
        raise QlapError(f'{where}: needs "step" and a "control" or "say"')
    return item


def _control(value: Any, where: str, size: int | None) -> np.ndarray:
    ok = (
        isinstance(value, list)
        and value
        and all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in value
        )
    )
    if not ok:
        raise QlapError(f'{where}: "control" must be a list of finite numbers')
    if size is not None and len(value) != size:
        raise QlapError(f'{where}: "control" has {len(value)} numbers; this domain takes {size}')
    return np.array(value, dtype=float)


def _in_range(control: np.ndarray, where: str, scale: Any | None) -> None:
    if scale is None:
        return
    limits = np.broadcast_to(np.abs(np.asarray(scale, dtype=float)), control.shape)
    for i, (value, limit) in enumerate(zip(control, limits, strict=True)):
        if abs(value) > limit:
            raise QlapError(
                f'{where}: "control"[{i}] is {value:g}, beyond this domain\'s full control '
                f"{limit:g} (control_scale); give a value from {-limit:g} to {limit:g}"
            )


def _runs(steps: list[int]) -> list[tuple[int, int]]:
    runs: list[tuple[int, int]] = []
    for k in steps:
        if runs and runs[-1][1] == k - 1:
            runs[-1] = (runs[-1][0], k)
        else:
            runs.append((k, k))
    return runs


class ScriptedPerson:
    """Plays a :class:`Script` as a :class:`qlap_cli.episode.Person`."""

    def __init__(self, script: Script, log: SessionLog) -> None:
        self.script = script
        self.log = log

    def act(self, step: int, world: Any) -> np.ndarray | None:
        control = self.script.controls.get(step)
        return None if control is None else control.copy()

    def says(self, index: int, dphi: np.ndarray) -> str | None:
        said = self.script.words[index] if index < len(self.script.words) else ()
        for step, text in said:
            self.log.heard(step, text, "script")["correction"] = index + 1
        return " ".join(text for _, text in said) or None
