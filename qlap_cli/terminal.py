"""What qlap prints: text from people, scenario files, plugins and language models made inert.

Such text is never read as rich markup (``[/]`` or ``[red]`` print as they are) and its control
characters (escape sequences, carriage returns, bidirectional overrides, lone surrogates) are
shown as escapes (``\\x1b``), so nothing it holds can restyle, move or rewrite the terminal.
Every console qlap prints through is a :class:`SafeConsole`; lines printed without rich go
through :func:`inert`.
"""

from __future__ import annotations

import re
import sys
from typing import Any

from rich.console import Console
from rich.text import Text

from qlap_cli import keys

# C0 and C1 controls, DEL, zero-width and bidirectional format characters, line and paragraph
# separators, and lone surrogates (bytes that were not UTF-8).
_UNSAFE = re.compile(
    "[\x00-\x1f\x7f-\x9f\u061c\u200b-\u200f\u2028-\u202e\u2060-\u2069\ufeff\ud800-\udfff]"
)


def _escape(match: re.Match[str]) -> str:
    return match.group().encode("unicode_escape", "backslashreplace").decode("ascii")


def inert(value: Any, limit: int | None = None) -> str:
    """``value`` as text safe to print: control characters escaped, at most ``limit``
    characters (the rest counted, not shown)."""
    text = str(value)
    if limit is not None and len(text) > limit:
        text = f"{text[:limit]}… [{len(text) - limit} more characters]"
    return _UNSAFE.sub(_escape, text)


class SafeConsole(Console):
    """A rich console that prints every string literally: no markup, no emoji codes, no
    highlighting, control characters escaped, known keys scrubbed. Style comes only from
    ``style=`` arguments."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(markup=False, emoji=False, highlight=False, **kwargs)
        self._secrets = keys.known_secrets()

    def render_str(self, text: str, **kwargs: Any) -> Text:
        kwargs.update(markup=False, emoji=False, highlight=False)
        return super().render_str(inert(keys.scrub(text, self._secrets)), **kwargs)


def console(stderr: bool = False) -> SafeConsole:
    """A console for tables: the terminal's width, or 120 columns when output is piped."""
    stream = sys.stderr if stderr else sys.stdout
    return SafeConsole(stderr=stderr, width=None if stream.isatty() else 120)
