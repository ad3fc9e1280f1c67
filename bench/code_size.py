"""Code lines in src/ per package and in total, so a rewrite's "before and after" can be quoted.

Run as `python bench/code_size.py [ROOT]` (ROOT defaults to src/ of this checkout). Counted: the
lines of `.py` files that hold at least one token of code. Not counted: blank lines, lines holding
only a comment, and docstrings (the string that opens a module, class or function); those are
printed beside. A statement spread over several lines counts each line.
"""

from __future__ import annotations

import argparse
import ast
import io
import tokenize
from pathlib import Path
from typing import NamedTuple

SRC = Path(__file__).resolve().parent.parent / "src"
NOT_CODE = {
    tokenize.COMMENT,
    tokenize.NL,
    tokenize.NEWLINE,
    tokenize.INDENT,
    tokenize.DEDENT,
    tokenize.ENCODING,
    tokenize.ENDMARKER,
}


class Counts(NamedTuple):
    files: int
    code: int
    docstring: int
    comment: int
    blank: int

    def __add__(self, other: object) -> Counts:
        assert isinstance(other, Counts)
        return Counts(*(a + b for a, b in zip(self, other, strict=True)))


def docstring_lines(tree: ast.Module) -> set[int]:
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            first = node.body[0] if node.body else None
            if (
                isinstance(first, ast.Expr)
                and isinstance(first.value, ast.Constant)
                and isinstance(first.value.value, str)
            ):
                lines.update(range(first.lineno, (first.end_lineno or first.lineno) + 1))
    return lines


def count_file(path: Path) -> Counts:
    text = path.read_text(encoding="utf-8")
    code: set[int] = set()
    comment: set[int] = set()
    for token in tokenize.generate_tokens(io.StringIO(text).readline):
        if token.type == tokenize.COMMENT:
            comment.add(token.start[0])
        elif token.type not in NOT_CODE:
            code.update(range(token.start[0], token.end[0] + 1))
    docs = docstring_lines(ast.parse(text)) & code
    total = len(text.splitlines())
    code_only = code - docs
    comment_only = comment - code
    return Counts(1, len(code_only), len(docs), len(comment_only), total - len(code | comment))


def package_of(path: Path, root: Path) -> str:
    """`rtneat/genome` for src/rtneat/genome/**, `rtneat/*.py` for the top-level modules."""
    parts = path.relative_to(root).parts
    return "/".join(parts[:2]) if len(parts) > 2 else f"{parts[0]}/*.py"


def count_tree(root: Path = SRC) -> dict[str, Counts]:
    packages: dict[str, Counts] = {}
    for path in sorted(root.rglob("*.py")):
        name = package_of(path, root)
        packages[name] = packages.get(name, Counts(0, 0, 0, 0, 0)) + count_file(path)
    return packages


def total(packages: dict[str, Counts]) -> Counts:
    return sum(packages.values(), Counts(0, 0, 0, 0, 0))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", nargs="?", type=Path, default=SRC)
    args = parser.parse_args()
    packages = count_tree(args.root)
    header = ("package", *Counts._fields)
    rows = [(name, *map(str, c)) for name, c in sorted(packages.items())]
    rows.append(("total", *map(str, total(packages))))
    widths = [max(len(r[i]) for r in (header, *rows)) for i in range(len(header))]
    for row in (header, *rows):
        print(
            row[0].ljust(widths[0]), *(c.rjust(w) for c, w in zip(row[1:], widths[1:], strict=True))
        )
    print("code: lines with a code token; docstrings, comment-only and blank lines not counted")


if __name__ == "__main__":
    main()
