"""The documentation stays true to the code (in the style of datasette's docs tests).

- Every ``qlap`` command, found by walking the real command tree, has its own section in
  docs/commands.md (a heading ``## `qlap NAME` ``), and the first column of that section's
  options table names exactly the command's options: none missing, none that do not exist.
- Every ``qlap …`` command line in a code block of the README or a docs page parses: its
  command exists and click accepts every option and value (nothing runs).
- Generated tables: every table a benchmark script writes has its markers exactly once in the
  page :data:`readme_tables.TABLES` names, and no page carries markers nobody writes.
"""

from __future__ import annotations

import re
import shlex
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import typer.main

from qlap_cli.cli import app

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
sys.path.insert(0, str(ROOT / "benchmarks"))

import readme_tables  # noqa: E402

PAGES = sorted(DOCS.glob("*.md"))
MARKER = re.compile(r"^<!-- (end )?table: (\S+) -->$", re.MULTILINE)
COMMANDS_PAGE = DOCS / "commands.md"
QLAP = typer.main.get_command(app)


def leaf_commands(command: Any = QLAP, path: tuple[str, ...] = ()) -> Iterator[tuple[str, Any]]:
    """Every runnable command under ``command``, as ``("keys set", click command)``."""
    subcommands = getattr(command, "commands", None)
    if not subcommands:
        yield " ".join(path), command
        return
    for name, sub in subcommands.items():
        yield from leaf_commands(sub, (*path, name))


def options_of(command: Any) -> set[str]:
    """Every flag the command accepts (``--no-cache`` and short forms included), not --help."""
    return {
        flag
        for param in command.params
        if param.param_type_name == "option" and not param.hidden
        for flag in (*param.opts, *param.secondary_opts)
    }


def command_sections(text: str) -> dict[str, str]:
    """docs/commands.md's ``## `qlap NAME` `` sections, by NAME, each up to the next heading."""
    parts = re.split(r"^(#{1,3} .*)$", text, flags=re.MULTILINE)
    sections = {}
    for heading, body in zip(parts[1::2], parts[2::2], strict=True):
        if m := re.fullmatch(r"#{2,3} `qlap ([a-z -]+)`", heading.strip()):
            sections[m[1]] = body
    return sections


def documented_options(section: str) -> set[str]:
    """The flags named in the first column of a section's options table."""
    flags = set()
    for line in section.splitlines():
        if line.startswith("| `"):
            first_cell = line[1:].split(" | ")[0]
            flags |= {span.split()[0] for span in re.findall(r"`([^`]+)`", first_cell)}
    return {flag for flag in flags if flag.startswith("-")}


SECTIONS = command_sections(COMMANDS_PAGE.read_text(encoding="utf-8"))
LEAVES = dict(leaf_commands())


def test_the_command_tree_is_walked() -> None:
    assert {"parse", "run", "compare", "report", "keys set", "study run"} <= set(LEAVES)
    assert {"--scenario", "-s", "--dphi", "--no-cache", "--json"} <= options_of(LEAVES["parse"])


@pytest.mark.parametrize("name", sorted(LEAVES))
def test_every_command_has_a_section_in_the_commands_page(name: str) -> None:
    assert name in SECTIONS, f"docs/commands.md has no section '## `qlap {name}`'"


@pytest.mark.parametrize("name", sorted(LEAVES))
def test_every_option_is_documented_in_its_commands_section(name: str) -> None:
    documented = documented_options(SECTIONS.get(name, ""))
    actual = options_of(LEAVES[name])
    assert not actual - documented, f"qlap {name}: {sorted(actual - documented)} undocumented"
    assert not documented - actual, f"qlap {name}: {sorted(documented - actual)} are no options"


def test_no_section_documents_a_command_that_does_not_exist() -> None:
    assert set(SECTIONS) <= set(LEAVES)


FENCE = re.compile(r"^(`{3,})[^\n`]*\n(.*?)^\1[ \t]*$", re.MULTILINE | re.DOTALL)


def documented_command_lines() -> Iterator[tuple[str, str]]:
    """``(page, line)`` for every ``qlap …`` command in a fenced code block."""
    for page in [ROOT / "README.md", *PAGES]:
        for block in FENCE.finditer(page.read_text(encoding="utf-8")):
            for line in block[2].replace("\\\n", " ").splitlines():
                line = line.strip().removeprefix("$ ")
                for command in re.split(r"&&|\|\||;", line):
                    if command.strip().startswith("qlap "):
                        yield page.name, command.strip()


def parse_command_line(argv: list[str]) -> Any:
    """Resolve and parse ``qlap argv…`` as click would, without running it."""
    command, ctx = QLAP, QLAP.make_context("qlap", list(argv))
    while getattr(command, "commands", None):
        rest = [*ctx._protected_args, *ctx.args]
        name, command, rest = command.resolve_command(ctx, rest)
        ctx = command.make_context(name, rest, parent=ctx)
    return command


COMMAND_LINES = sorted(set(documented_command_lines()))
# typer parses with its own copy of click: its UsageError is every bad command line's base.
USAGE_ERROR = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError")


def test_the_docs_show_command_lines() -> None:
    assert len(COMMAND_LINES) >= 10
    assert any(
        line.startswith("qlap compare scenarios/driving/*.yaml") for _, line in COMMAND_LINES
    )


@pytest.mark.parametrize(("page", "line"), COMMAND_LINES)
def test_every_documented_command_line_parses(page: str, line: str) -> None:
    # A synopsis's optional parts ([--json]) are parsed as if given.
    argv = shlex.split(re.sub(r"\[(-[^\]]*)\]", r"\1", line), comments=True)[1:]
    parse_command_line(argv)


def mentioned_command(words: list[str]) -> tuple[str, Any]:
    """The command a prose mention such as ``qlap study report DIR`` names, and its name."""
    command, path = QLAP, []
    while getattr(command, "commands", None):
        word = words[len(path)] if len(path) < len(words) else ""
        if word.startswith("-") and not path:  # `qlap --help`: the group itself
            break
        if word not in command.commands:
            if path == ["study"]:  # `qlap study PLAN …` is `qlap study run PLAN …`
                word = "run"
            else:
                raise AssertionError(f"no command 'qlap {' '.join([*path, word])}'")
            words = [*path, word, *words[len(path) :]]
        path.append(word)
        command = command.commands[word]
    return " ".join(path), command


MENTIONS = sorted(
    {
        (page.name, span)
        for page in [ROOT / "README.md", *PAGES]
        for span in re.findall(r"(?<!`)`(qlap [^`]+)`(?!`)", FENCE.sub("", page.read_text()))
    }
)


@pytest.mark.parametrize(("page", "span"), MENTIONS)
def test_every_command_mentioned_in_prose_exists_with_its_flags(page: str, span: str) -> None:
    words = span.replace("[", " ").replace("]", " ").split()[1:]
    name, command = mentioned_command(words)
    flags = {w.split("=")[0] for w in words if re.fullmatch(r"--?[a-zA-Z][\w-]*(=.*)?", w)}
    unknown = flags - options_of(command) - {"--help"}
    assert not unknown, f"{sorted(unknown)} are no options of qlap {name}"


@pytest.mark.parametrize(
    "argv",
    [
        ["compare", "--methods", "phri", "--no-such-flag"],
        ["run", "--seed", "abc"],
        ["no-such-command"],
        ["study", "plan.yaml", "-p", "P07", "--no-such-flag"],
        ["keys", "set"],
    ],
)
def test_a_wrong_command_line_does_not_parse(argv: list[str]) -> None:
    with pytest.raises(USAGE_ERROR):
        parse_command_line(argv)


def test_an_option_missing_from_the_page_is_caught() -> None:
    text = COMMANDS_PAGE.read_text(encoding="utf-8")
    row = next(line for line in text.splitlines() if line.startswith("| `--wait` |"))
    section = command_sections(text.replace(row + "\n", ""))["compare"]
    assert options_of(LEAVES["compare"]) - documented_options(section) == {"--wait"}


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
