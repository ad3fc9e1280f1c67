"""Dependencies point one way (DESIGN.md): each layer imports only the layers before it."""

from __future__ import annotations

import re
from pathlib import Path

import rtneat

LAYERS = [
    "errors", "jit", "config", "genome", "mutation", "network", "evolution", "io", "tasks",
    "game", "experiments", "cli",
]  # fmt: skip


def test_no_module_imports_a_later_layer():
    rank = {name: i for i, name in enumerate(LAYERS)}
    root = Path(rtneat.__file__).parent
    wrong = []
    for path in root.rglob("*.py"):
        layer = path.relative_to(root).parts[0].removesuffix(".py")
        if layer not in rank:
            continue
        for target in re.findall(r"^\s*(?:from|import) rtneat\.(\w+)", path.read_text(), re.M):
            if target in rank and rank[target] > rank[layer]:
                wrong.append(f"{path.relative_to(root)} imports rtneat.{target}")
    assert not wrong


def test_the_headless_world_never_imports_arcade():
    world = Path(rtneat.__file__).parent / "game" / "world.py"
    assert "arcade" not in world.read_text()
