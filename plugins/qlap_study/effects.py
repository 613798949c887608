"""What one correction actually did to the weights, in words a participant understands
(pure functions: the window's panel and the exported CSVs say the same thing)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

#: A change of a weight smaller than this counts as none: the panel shows two decimals, so
#: a sentence naming a change the bars do not show would confuse.
NO_CHANGE = 0.005


def effective_delta(before: Sequence[float], after: Sequence[float]) -> np.ndarray:
    """The change the update really made, ``after − before`` (whatever the rule said)."""
    return np.asarray(after, dtype=float) - np.asarray(before, dtype=float)


def words_effect(
    words: str | None,
    dphi: Sequence[float],
    delta: Sequence[float],
    names: Sequence[str],
    interpretation: Mapping[str, Any] | None,
    fallback: Mapping[str, Any] | None,
) -> str:
    """One sentence: whether the words (and the movement) changed what the robot wants."""
    moved = [n for n, d in zip(names, delta, strict=True) if abs(d) > NO_CHANGE]
    still = np.all(np.abs(np.asarray(dphi, dtype=float)) <= NO_CHANGE)
    if not moved:
        if still:
            why = "your correction changed nothing the robot measures (ΔΦ = 0)"
            return f"no effect: {why}" + (", so your words had no effect either" if words else "")
        return "no effect: the rule made no change"
    changed = _names(moved)
    if not (words or "").strip():
        return f"changed {changed} from the movement alone (no words)"
    if fallback is not None:
        return f"changed {changed} from the movement alone: words not used ({fallback['reason']})"
    if interpretation is None:
        return f"changed {changed} from the movement alone (this robot does not read words)"
    attended = [n for n in names if interpretation.get("gate", {}).get(n, 0.0) >= 0.5]
    heard = [n for n in attended if n in moved]
    if not attended:
        return f"changed {changed}; the words pointed at no feature"
    if not heard:
        return f"changed {changed}; the words pointed at {_names(attended)}, which did not change"
    return f"changed {changed}; the words pointed at {_names(heard)}"


def _names(names: Sequence[str]) -> str:
    return ", ".join(n.replace("_", " ") for n in names)
