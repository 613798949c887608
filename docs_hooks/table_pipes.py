"""MkDocs hook: a ``\\|`` inside a code span of a table row renders as ``|``.

GitHub needs the pipe in ``| `a\\|b` |`` escaped, even inside backticks, or it splits the
cell; Python-Markdown already keeps a code span's pipes in their cell, and would show the
backslash. The pages are written for GitHub; this drops the backslash for the site.
"""

from __future__ import annotations

import re
from typing import Any

CODE_SPAN = re.compile(r"`[^`\n]+`")


def on_page_markdown(markdown: str, **kwargs: Any) -> str:
    lines = []
    for line in markdown.split("\n"):
        if line.lstrip().startswith("|"):
            line = CODE_SPAN.sub(lambda m: m[0].replace("\\|", "|"), line)
        lines.append(line)
    return "\n".join(lines)
