"""The text table every benchmark script prints: one line a row, columns padded, notes after."""

from __future__ import annotations

from collections.abc import Sequence


def print_lines(
    header: Sequence[str], lines: Sequence[Sequence[str]], notes: Sequence[str], sep: str = "  "
) -> None:
    widths = [max(len(x) for x in column) for column in zip(header, *lines, strict=True)]
    for line in (header, tuple("-" * w for w in widths), *lines):
        print(sep.join(cell.ljust(w) for cell, w in zip(line, widths, strict=True)).rstrip())
    for note in notes:
        print(f"note: {note}")
