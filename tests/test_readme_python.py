"""The README's "Use it from Python" section runs: its Python blocks, in order, as one script."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).parents[1] / "README.md"


def python_blocks() -> list[str]:
    text = README.read_text()
    start = text.index("## Use it from Python\n")
    end = text.index("\n## ", start + 1)
    return re.findall(r"^```python\n(.*?)^```$", text[start:end], re.S | re.M)


@pytest.mark.skipif(not README.exists(), reason="README.md is not beside the tests")
def test_every_python_block_of_use_it_from_python_runs(tmp_path, monkeypatch, capsys) -> None:
    blocks = python_blocks()
    assert len(blocks) >= 5, "the section's Python blocks were not found"
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {"__name__": "__readme__"}
    for number, block in enumerate(blocks, start=1):
        exec(compile(block, f"README block {number}", "exec"), namespace)  # noqa: S102
    printed = capsys.readouterr().out
    assert "slot 0: fitness nan is not a finite number" in printed
    assert (tmp_path / "runs" / "py-xor" / "summary.json").is_file()
    assert (tmp_path / "runs" / "population.json").is_file()
