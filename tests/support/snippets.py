"""The runnable code blocks of a Markdown page (```` ```sh ```` and ```` ```python ````)."""

from __future__ import annotations

import re
from pathlib import Path

_BLOCK = re.compile(r"^( *)```(sh|python)\n(.*?)^\1```", re.S | re.M)


def snippets(page: Path) -> list[tuple[str, str]]:
    """``(language, code)`` of every runnable block of ``page``, in order, indentation
    removed."""
    out = []
    for indent, language, body in _BLOCK.findall(page.read_text()):
        lines = [line[len(indent):] for line in body.splitlines()]
        out.append((language, "\n".join(lines) + "\n"))
    return out
