"""The documentation stays true to the code.

Generated tables: every table a benchmark script writes has its markers exactly once in the
page :data:`readme_tables.TABLES` names, and no page carries markers nobody writes.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
sys.path.insert(0, str(ROOT / "benchmarks"))

import readme_tables  # noqa: E402

PAGES = sorted(DOCS.glob("*.md"))
MARKER = re.compile(r"^<!-- (end )?table: (\S+) -->$", re.MULTILINE)


@pytest.mark.parametrize("name", sorted(readme_tables.TABLES))
def test_each_generated_table_has_one_pair_of_markers_in_its_page(name: str) -> None:
    text = readme_tables.TABLES[name].read_text(encoding="utf-8")
    assert text.count(f"<!-- table: {name} -->\n") == 1
    assert text.count(f"<!-- end table: {name} -->") == 1
    assert len(readme_tables.markers(name).findall(text)) == 1


def test_no_page_has_markers_no_script_writes() -> None:
    found = {
        (page.name, m[2])
        for page in [*PAGES, ROOT / "README.md"]
        for m in MARKER.finditer(page.read_text())
    }
    registered = {(path.name, name) for name, path in readme_tables.TABLES.items()}
    assert found == registered


def test_replace_table_rewrites_only_between_the_markers(tmp_path: Path) -> None:
    page = tmp_path / "page.md"
    page.write_text("before\n<!-- table: t -->\n| old |\n<!-- end table: t -->\nafter\n")
    readme_tables.replace_table("t", "| new |\n|---|", page)
    assert (
        page.read_text()
        == "before\n<!-- table: t -->\n| new |\n|---|\n<!-- end table: t -->\nafter\n"
    )


@pytest.mark.parametrize(
    "text, found",
    [
        ("no markers here\n", "found 0 and 0"),
        ("<!-- table: t -->\n<!-- end table: t -->\n" * 2, "found 2 and 2"),
        ("<!-- end table: t -->\n<!-- table: t -->\n", "found 1 and 1"),
    ],
)
def test_replace_table_refuses_a_missing_or_doubled_table(
    tmp_path: Path, text: str, found: str
) -> None:
    page = tmp_path / "page.md"
    page.write_text(text)
    with pytest.raises(SystemExit, match=found):
        readme_tables.replace_table("t", "| new |", page)
    assert page.read_text() == text


def test_replace_table_names_the_registry_for_an_unknown_table() -> None:
    with pytest.raises(SystemExit, match="add it to TABLES in benchmarks/readme_tables.py"):
        readme_tables.replace_table("no-such-table", "| x |")
