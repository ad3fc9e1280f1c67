"""Dependencies point one way (DESIGN.md): each layer imports only the layers before it; and
start-up loads only what a command uses (no Arcade outside the game's window)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import rtneat

LAYERS = [
    "errors", "jit", "config", "genome", "mutation", "network", "evolution", "io", "tasks",
    "game", "experiments", "sweeps", "analysis", "cli",
]  # fmt: skip

# The one import against the flow: a finished run draws its fitness plot. It stays inside
# `write_outputs`, so importing the runner (a sweep's workers, `rtneat resume`) loads no matplotlib.
LAZY_UPWARD = {("experiments/runner.py", "analysis")}
WINDOW_ONLY = {"arcade", "pyglet"}  # the `viewer` extra and what it brings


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


def python(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(Path(rtneat.__file__).parents[1])}
    command = [sys.executable, *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=120, cwd=cwd, env=env)


def test_importing_rtneat_and_its_cli_loads_no_arcade():
    code = (
        "import sys, rtneat, rtneat.cli, rtneat.experiments.runner\n"
        f"loaded = sorted({{m.partition('.')[0] for m in sys.modules}} & {WINDOW_ONLY!r})\n"
        "assert not loaded, loaded\n"
    )
    result = python("-c", code)
    assert result.returncode == 0, result.stderr


def test_rtneat_run_never_imports_arcade(tmp_path):
    args = ["run", "xor2-empty", "--quiet", "--set", "run.reproductions=50"]
    result = python("-X", "importtime", "-m", "rtneat", *args, "--out", "run", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    imported = {
        line.rpartition("|")[2].strip().partition(".")[0]
        for line in result.stderr.splitlines()
        if line.startswith("import time:")
    }
    assert "rtneat" in imported and not imported & WINDOW_ONLY
    assert (tmp_path / "run" / "summary.json").exists()
