"""Published tables are regenerated, never hand-edited: write one between its markers.

A page of the documentation site (docs/) marks each generated table with a pair of HTML
comments, which neither GitHub nor MkDocs shows:

    <!-- table: driving-nmse -->
    | ... the table a benchmark script wrote ... |
    <!-- end table: driving-nmse -->

A benchmark script builds its table with :func:`markdown_table` and calls
:func:`replace_table`; everything between the two markers is replaced, the rest of the file
is left alone. :data:`TABLES` says which page holds each table (``tests/test_docs.py`` checks
that each pair of markers is there exactly once, and that no page has markers nobody writes).
A marker that is missing or doubled is an error, so a moved or renamed table cannot silently
stop being updated.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"

# Every generated table, by marker name, and the page that shows it.
TABLES: dict[str, Path] = {
    "driving-nmse": DOCS / "results.md",  # bench_compare.py
    "driving-replay": DOCS / "results.md",  # bench_compare.py
    "driving-tuned": DOCS / "results.md",  # bench_compare.py
    "robustness-driving": DOCS / "results.md",  # bench_robustness.py
    "robustness-two_block": DOCS / "results.md",  # bench_robustness.py
    "robosuite-two_block": DOCS / "robosuite.md",  # bench_robosuite_grid.py
    "robosuite-two_block_uniform": DOCS / "robosuite.md",  # bench_robosuite_grid.py
    "robosuite-two_block_long": DOCS / "robosuite.md",  # bench_robosuite_grid.py
    "performance": DOCS / "performance.md",  # performance_table.py
    "sensitivity": DOCS / "experiments.md",  # bench_sensitivity.py
    "sensitivity-finding": DOCS / "experiments.md",  # bench_sensitivity.py
    "robosuite-live": DOCS / "person-in-the-loop.md",  # bench_play_robosuite.py
    "real-model-driving": DOCS / "local-models.md",  # real_model_grid.py
    "real-model-robustness": DOCS / "local-models.md",  # real_model_grid.py
    "authors-phri": DOCS / "robosuite.md",  # bench_robosuite_authors.py
    "authors-time": DOCS / "robosuite.md",  # bench_robosuite_authors.py
    "authors-versions": DOCS / "robosuite.md",  # bench_robosuite_authors.py
    "authors-rules": DOCS / "robosuite.md",  # bench_robosuite_authors.py
    "robosuite-family": DOCS / "robosuite.md",  # bench_robosuite_family.py
    "findings-driving": DOCS / "statistics.md",  # findings.py
    "findings-driving-tuned": DOCS / "statistics.md",  # findings.py
    "verdicts-driving": DOCS / "results.md",  # findings.py
    "verdicts-robustness-driving": DOCS / "results.md",  # findings.py
    "verdicts-robustness-two_block": DOCS / "results.md",  # findings.py
    "findings-robustness-driving": DOCS / "statistics.md",  # findings.py
    "findings-robustness-two_block": DOCS / "statistics.md",  # findings.py
}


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


def mean_ci(mean: float | None, ci: Sequence[float] | None, n: int | None, digits: int = 4) -> str:
    """``0.2748 [0.2104, 0.3312] n 6`` (n: the distinct outcomes the interval rests on);
    ``[no spread]`` where the cell has no interval, ``—`` for a missing value."""
    if mean is None or not math.isfinite(mean):
        return "—"
    shown = "[no spread]" if ci is None else f"[{ci[0]:.{digits}f}, {ci[1]:.{digits}f}]"
    return f"{mean:.{digits}f} {shown} n {n}"


def markers(name: str) -> re.Pattern[str]:
    """The ``name`` markers and what lies between them."""
    return re.compile(
        rf"(<!-- table: {re.escape(name)} -->\n)(?:.*?\n)?(<!-- end table: {re.escape(name)} -->)",
        re.DOTALL,
    )


def replace_table(name: str, table: str, path: Path | None = None) -> None:
    """Put ``table`` between the ``name`` markers of ``path`` (default: its page in TABLES)."""
    if path is None:
        if name not in TABLES:
            raise SystemExit(
                f"no page for table '{name}'; add it to TABLES in benchmarks/readme_tables.py"
            )
        path = TABLES[name]
    text = path.read_text(encoding="utf-8")
    pattern = markers(name)
    begins = text.count(f"<!-- table: {name} -->\n")
    ends = text.count(f"<!-- end table: {name} -->")
    if (begins, ends) != (1, 1) or not pattern.search(text):
        raise SystemExit(
            f"{path}: table '{name}' needs one '<!-- table: {name} -->' line and, after it, one "
            f"'<!-- end table: {name} -->'; found {begins} and {ends}"
        )
    new = pattern.sub(lambda m: m[1] + table.rstrip("\n") + "\n" + m[2], text, count=1)
    path.write_text(new, encoding="utf-8")
    shown = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
    print(f"wrote table '{name}' into {shown}")
