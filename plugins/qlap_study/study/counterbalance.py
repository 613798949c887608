"""Which condition, in which scenario, a participant meets in each block (pure functions).

The order of conditions is a row of a balanced Latin square (Williams design: each condition
appears once in each position and follows each other condition equally often; n rows for an
even number of conditions, 2n for an odd one). With ``pairing: rotate`` the order of the
scenarios is another row of the same square, chosen so that over one cycle of rows every
(condition, scenario) pair occurs equally often: for 3 conditions the cycle is the 6 rows
(each pair twice), for 5 it is 10. Where no such choice of rows exists (2, 4 or 6
conditions), the cycle is ``rows × n`` participants: the scenario of condition ``c`` is
``(c + shift) mod n``, the shift growing by one every full set of rows. Either way method
and scenario are never confounded, and scenario order is as balanced as condition order.
With ``pairing: fixed`` condition ``c`` always runs in scenario ``c``.
Participant ``number`` takes row ``(number − 1) mod cycle``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from qlap_cli.errors import QlapError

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
    """The number in a participant ID (``P07`` → 7), which picks their counterbalanced row."""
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


def normalise_participant(participant: str) -> str:
    """One spelling per participant: the prefix in capitals, the number with at least two
    digits (``P1``, ``p01`` and ``P01`` are all ``P01``)."""
    number = participant_number(participant)
    prefix = re.sub(r"\d+$", "", participant).upper()
    return f"{prefix}{number:02d}"


@dataclass(frozen=True)
class Design:
    """One counterbalancing cycle: ``rows[r]`` is the (condition, scenario) of each block."""

    rows: tuple[tuple[tuple[int, int], ...], ...]
    pairing: str

    @property
    def cycle(self) -> int:
        return len(self.rows)

    def row_of(self, number: int) -> int:
        """The 0-based row of participant ``number`` (1-based)."""
        return (number - 1) % self.cycle


def _scenario_rows(square: list[list[int]], n: int) -> list[int] | None:
    """For each row of ``square``, another row to order the scenarios by, so that every
    (condition, scenario) pair occurs equally often; ``None`` when no such assignment exists
    (a bounded depth-first search; the first found is used, so the design is fixed)."""
    rows = len(square)
    if rows % n:
        return None
    target = rows // n
    counts = [[0] * n for _ in range(n)]
    chosen: list[int] = []
    budget = [100_000]

    def extend(r: int) -> bool:
        if r == rows:
            return True
        for other in range(rows):
            budget[0] -= 1
            if budget[0] < 0:
                return False
            if other in chosen:
                continue
            pairs = list(zip(square[r], square[other], strict=True))
            if all(counts[c][s] < target for c, s in pairs):
                for c, s in pairs:
                    counts[c][s] += 1
                chosen.append(other)
                if extend(r + 1):
                    return True
                chosen.pop()
                for c, s in pairs:
                    counts[c][s] -= 1
        return False

    return chosen if extend(0) else None


def design(n: int, pairing: str = "rotate") -> Design:
    """The counterbalancing cycle of ``n`` conditions (see the module's docstring)."""
    square = balanced_latin_square(n)
    if pairing == "fixed":
        return Design(tuple(tuple((c, c) for c in row) for row in square), pairing)
    mates = _scenario_rows(square, n)
    if mates is not None:
        rows = [
            tuple(zip(row, square[m], strict=True)) for row, m in zip(square, mates, strict=True)
        ]
        return Design(tuple(rows), pairing)
    shifted = [tuple((c, (c + shift) % n) for c in row) for shift in range(n) for row in square]
    return Design(tuple(shifted), pairing)


def assign(n: int, number: int, pairing: str = "rotate") -> list[Assignment]:
    """The blocks of participant ``number`` (1-based) over ``n`` conditions."""
    d = design(n, pairing)
    row = d.rows[d.row_of(number)]
    return [Assignment(j + 1, c, s) for j, (c, s) in enumerate(row)]
