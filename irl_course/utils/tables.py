"""Markdown tables: the one formatter behind every table the package and its benchmarks print. For example::

    print(markdown_table(["method", "success %"], [["LP IRL", 100], ["BC", 0]]))

prints::

    | method | success % |
    |---|---|
    | LP IRL | 100 |
    | BC | 0 |
"""

from __future__ import annotations

from typing import Any, Sequence

__all__ = ["markdown_table"]


def _cell(value: Any) -> str:
    text = "–" if value is None else str(value)
    return text.replace("|", "\\|").replace("\n", " ")  # a pipe or a line break would split the row


def markdown_table(header: Sequence[Any], rows: Sequence[Sequence[Any]]) -> str:
    """A GitHub-flavoured markdown table: one header row, a ``|---|`` rule, one line per row.

    Cells are ``str(value)`` (``None`` prints as "–"), with ``|`` escaped; every row must have the header's
    length.
    """
    width = len(header)
    lines = ["| " + " | ".join(_cell(h) for h in header) + " |", "|" + "---|" * width]
    for number, row in enumerate(rows):
        if len(row) != width:
            raise ValueError(f"row {number} has {len(row)} cells; the header has {width}")
        lines.append("| " + " | ".join(_cell(v) for v in row) + " |")
    return "\n".join(lines)
