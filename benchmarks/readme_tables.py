"""Published tables are regenerated, never hand-edited: write one between its markers.

A Markdown file (the README, a page in docs/) marks each generated table with a pair of
HTML comments, which GitHub does not show:

    <!-- table: driving-nmse -->
    | ... the table a benchmark script wrote ... |
    <!-- end table: driving-nmse -->

A benchmark script builds its table with :func:`markdown_table` and calls
:func:`replace_table`; everything between the two markers is replaced, the rest of the file
is left alone. A marker that is missing is an error, so a renamed table cannot silently stop
being updated.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A GitHub Markdown table (``|`` in cells escaped)."""

    def line(cells: Sequence[str]) -> str:
        return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"

    return "\n".join([line(header), "|" + "---|" * len(header), *(line(r) for r in rows)])


def mean_sem(mean: float | None, sem: float | None, digits: int = 4) -> str:
    """``0.2748 ± 0.0471``, or ``—`` for a missing value."""
    if mean is None or not math.isfinite(mean):
        return "—"
    return f"{mean:.{digits}f} ± {sem:.{digits}f}"


def replace_table(name: str, table: str, path: Path = README) -> None:
    """Put ``table`` between the ``name`` markers of ``path``."""
    text = path.read_text(encoding="utf-8")
    pattern = re.compile(
        rf"(<!-- table: {re.escape(name)} -->\n)(?:.*?\n)?(<!-- end table: {re.escape(name)} -->)",
        re.DOTALL,
    )
    if not pattern.search(text):
        raise SystemExit(
            f"{path}: no markers for table '{name}'; add '<!-- table: {name} -->' and "
            f"'<!-- end table: {name} -->' where it belongs"
        )
    new = pattern.sub(lambda m: m[1] + table.rstrip("\n") + "\n" + m[2], text, count=1)
    path.write_text(new, encoding="utf-8")
    print(f"wrote table '{name}' into {path.relative_to(ROOT)}")
