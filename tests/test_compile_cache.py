"""The compiled core's cache: what an edit recompiles (issue 19), and the compile notice."""

from __future__ import annotations

from pathlib import Path

import numba

from rtneat.compile_cache import _analyse, _modules, reach
from rtneat.jit import compile_notice


def _digest(tmp_path: Path, source: str) -> str:
    path = tmp_path / "module.py"
    path.write_text(source)
    return str(_analyse(path)["digest"])


CODE = '''"""A module."""
from rtneat.jit import jit


@jit
def twice(x):
    """Twice x."""
    return 2 * x  # a comment
'''


def test_docstrings_comments_and_blank_lines_are_not_code(tmp_path: Path) -> None:
    edited = CODE.replace('"""Twice x."""', '"""Twice x,\n    on two lines."""')
    edited = edited.replace("# a comment", "# another comment").replace("\n\n\n", "\n\n\n\n")
    assert _digest(tmp_path, edited) == _digest(tmp_path, CODE)


def test_an_edit_to_code_is_a_new_digest(tmp_path: Path) -> None:
    assert _digest(tmp_path, CODE.replace("2 * x", "3 * x")) != _digest(tmp_path, CODE)


def test_no_compiled_module_reaches_the_command_line_or_the_api() -> None:
    compiled = [name for name, module in _modules().items() if module["compiled"]]
    assert "rtneat.evolution.core" in compiled and "rtneat.genome.store" in compiled
    for name in compiled:
        reached = reach(name)
        assert not reached & {"rtneat.cli", "rtneat.experiments.api", "rtneat.experiments.runner"}


def test_a_caller_reaches_its_callees_and_the_implementations_of_its_generics() -> None:
    reached = reach("rtneat.evolution.core")
    assert {"rtneat.genome.store", "rtneat.mutation.neat", "rtneat.jit"} <= reached
    # `breed` is generic: vector agents register their own, which the core's loop may inline.
    assert "rtneat.evolution.vector_agents" in reached
    assert "rtneat.tasks.truth_table" in reach("rtneat.tasks.steady_state")


def test_the_notice_speaks_when_numba_compiles_and_is_silent_when_nothing_does() -> None:
    lines: list[str] = []

    @numba.njit
    def fresh(x: float) -> float:
        return x + 1.0

    with compile_notice(lines.append):
        assert fresh(1.0) == 2.0
    assert len(lines) == 2 and lines[0].startswith("compiling") and "compiled in" in lines[1]
    lines.clear()
    with compile_notice(lines.append):
        assert fresh(2.0) == 3.0  # compiled already
    assert lines == []
