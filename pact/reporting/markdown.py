"""Markdown tables: rendering for report.md and parsing them back (tests, the pipeline console)."""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

# Cells that read as numbers (counts, rates, k/n, intervals) are right-aligned.
_NUMERIC = re.compile(r"^[\d\s.,/\[\]%+-]+$")
_PLACEHOLDERS = {"", "-", "n/a", "missing"}


def _cell(value: Any) -> str:
    text = "" if value is None else str(value)
    return text.replace("|", "\\|").replace("\n", " ")


def render_table(columns: Sequence[str], rows: Sequence[Sequence[Any]],
                 align: Sequence[str] | None = None) -> str:
    """A GitHub-flavoured markdown table; ``align`` per column is 'l', 'c' or 'r'.

    By default a column is right-aligned when all its cells read as numbers, else left-aligned.
    """
    if any(len(row) != len(columns) for row in rows):
        raise ValueError(f"render_table: every row needs {len(columns)} cells")
    if align is None:
        align = []
        for i in range(len(columns)):
            cells = [_cell(row[i]) for row in rows if _cell(row[i]) not in _PLACEHOLDERS]
            align.append("r" if cells and all(_NUMERIC.match(c) for c in cells) else "l")
    rule = {"l": ":---", "c": ":---:", "r": "---:"}
    lines = [
        "| " + " | ".join(_cell(c) for c in columns) + " |",
        "|" + "|".join(rule[a] for a in align) + "|",
    ]
    lines += ["| " + " | ".join(_cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def parse_tables(text: str) -> list[list[dict[str, str]]]:
    """Every markdown table in ``text``, each as a list of {column: cell} rows."""
    tables: list[list[dict[str, str]]] = []
    block: list[str] = []
    for line in [*text.splitlines(), ""]:
        if line.strip().startswith("|"):
            block.append(line.strip())
            continue
        if len(block) >= 2:
            tables.append(_parse_block(block))
        block = []
    return tables


def _split_row(line: str) -> list[str]:
    cells, current, escaped = [], "", False
    for char in line.strip()[1:-1]:
        if escaped:
            current += char
            escaped = False
        elif char == "\\":
            escaped = True
        elif char == "|":
            cells.append(current.strip())
            current = ""
        else:
            current += char
    cells.append(current.strip())
    return cells


def _parse_block(lines: list[str]) -> list[dict[str, str]]:
    header = _split_row(lines[0])
    return [dict(zip(header, _split_row(line), strict=False)) for line in lines[2:]]


def find_table(text: str, first_column: str, required: Sequence[str] = ()) -> list[dict[str, str]]:
    """The first table whose header starts with ``first_column`` and has every ``required``."""
    for table in parse_tables(text):
        if table and next(iter(table[0])) == first_column and all(c in table[0] for c in required):
            return table
    raise ValueError(f"no markdown table with first column {first_column!r} and {list(required)}")
