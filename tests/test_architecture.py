"""Dependencies point one way (DESIGN.md): each layer imports only the layers before it."""

from __future__ import annotations

import re
from pathlib import Path

import rtneat

LAYERS = [
    "errors", "jit", "config", "genome", "mutation", "network", "evolution", "io", "tasks",
    "game", "experiments", "sweeps", "analysis", "cli",
]  # fmt: skip

# The one import against the flow: a finished run draws its fitness plot. It stays inside
# `write_outputs`, so importing the runner (a sweep's workers, `rtneat resume`) loads no matplotlib.
LAZY_UPWARD = {("experiments/runner.py", "analysis")}


def test_no_module_imports_a_later_layer():
    rank = {name: i for i, name in enumerate(LAYERS)}
    root = Path(rtneat.__file__).parent
    wrong = []
    for path in root.rglob("*.py"):
        module = path.relative_to(root).as_posix()
        layer = module.split("/")[0].removesuffix(".py")
        if layer not in rank:
            continue
        text = path.read_text()
        for indent, target in re.findall(r"^(\s*)(?:from|import) rtneat\.(\w+)", text, re.M):
            if target in rank and rank[target] > rank[layer]:
                if (module, target) in LAZY_UPWARD and indent:
                    continue
                wrong.append(f"{module} imports rtneat.{target}")
    assert not wrong


def test_the_headless_world_never_imports_arcade():
    world = Path(rtneat.__file__).parent / "game" / "world.py"
    assert "arcade" not in world.read_text()
