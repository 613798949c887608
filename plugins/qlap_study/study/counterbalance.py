"""Which condition, in which scenario, a participant meets in each block (pure functions).

The order of conditions is a row of a balanced Latin square (Williams design: each condition
appears once in each position and follows each other condition equally often; n rows for an
even number of conditions, 2n for an odd one), row ``(number − 1) mod rows``. With
``pairing: rotate`` condition ``c`` runs in scenario ``(c + shift) mod n``, the shift growing
by one every full set of rows, so over ``n × rows`` participants every condition meets every
scenario equally often (and scenario order is balanced like condition order); with
``pairing: fixed`` condition ``c`` always runs in scenario ``c``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from qlap_cli.api import QlapError

ID_PATTERN = re.compile(r"[A-Za-z0-9_-]+")


@dataclass(frozen=True)
class Assignment:
    """Block ``block`` (1-based) of a participant: condition index and scenario index."""

    block: int
    condition: int
    scenario: int

    @property
    def code(self) -> int:
        """What the participant calls the algorithm: the block it came in (names stay hidden)."""
        return self.block


def balanced_latin_square(n: int) -> list[list[int]]:
    """Williams' balanced Latin square of ``n`` conditions (rows of condition indices)."""
    if n < 1:
        raise ValueError("need at least one condition")
    first = [0]
    low, high = 1, n - 1
    for i in range(1, n):
        if i % 2:
            first.append(low)
            low += 1
        else:
            first.append(high)
            high -= 1
    rows = [[(c + r) % n for c in first] for r in range(n)]
    if n % 2:
        rows += [row[::-1] for row in rows]
    return rows


def participant_number(participant: str) -> int:
    """The number in a participant ID (``P07`` → 7), which picks their Latin-square row."""
    if not ID_PATTERN.fullmatch(participant):
        raise QlapError(
            f"--participant {participant!r}: use letters, digits, - and _ only, e.g. P07"
        )
    digits = re.search(r"(\d+)$", participant)
    if digits is None or int(digits.group(1)) < 1:
        raise QlapError(
            f"--participant {participant}: end the ID in the participant's number (P07), "
            "which picks their counterbalanced order"
        )
    return int(digits.group(1))


def assign(n: int, number: int, pairing: str = "rotate") -> list[Assignment]:
    """The blocks of participant ``number`` (1-based) over ``n`` conditions."""
    square = balanced_latin_square(n)
    row = square[(number - 1) % len(square)]
    shift = (number - 1) // len(square) % n if pairing == "rotate" else 0
    return [Assignment(j + 1, c, (c + shift) % n) for j, c in enumerate(row)]
