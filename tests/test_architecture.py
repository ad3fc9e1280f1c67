"""Dependencies point one way (DESIGN.md): each layer imports only the layers before it; and
start-up loads only what a command uses (no Arcade outside the game's window)."""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from pathlib import Path

import rtneat

LAYERS = [
    "version", "errors", "jit", "interrupts", "config", "genome", "mutation", "network", "evolution", "io", "game",
    "tasks", "experiments", "sweeps", "analysis", "game.viewer", "cli",
]  # fmt: skip
# game/ (world, objectives, render, session) sits below tasks/, whose game session evolves in it;
# game/viewer.py, the Arcade window over any session, is a leaf only the CLI opens.

# Imports against the flow, each inside a function: a finished run draws its fitness plot in
# `write_outputs`, so importing the runner (a sweep's workers, `rtneat resume`) loads no matplotlib.
LAZY_UPWARD = {
    ("experiments/runfiles.py", "analysis"),
}
WINDOW_ONLY = {"arcade", "pyglet"}  # the `viewer` extra and what it brings


def layer_of(dotted: str) -> str | None:
    """The layer of a module path below rtneat (`game.viewer`, `tasks.game`): its longest prefix."""
    parts = dotted.split(".")
    for end in range(len(parts), 0, -1):
        if ".".join(parts[:end]) in LAYERS:
            return ".".join(parts[:end])
    return None


def test_no_module_imports_a_later_layer():
    rank = {name: i for i, name in enumerate(LAYERS)}
    root = Path(rtneat.__file__).parent
    wrong = []
    for path in root.rglob("*.py"):
        module = path.relative_to(root).as_posix()
        layer = layer_of(module.removesuffix(".py").replace("/", "."))
        if layer is None:
            continue
        text = path.read_text()
        for indent, name in re.findall(r"^(\s*)(?:from|import) rtneat\.([\w.]+)", text, re.M):
            target = layer_of(name)
            if target is not None and rank[target] > rank[layer]:
                if (module, target) in LAZY_UPWARD and indent:
                    continue
                wrong.append(f"{module} imports rtneat.{name}")
    assert not wrong


def module_imports(root: Path) -> dict[str, set[str]]:
    """Every module below rtneat (the package root left out: it names its exports lazily) and
    the rtneat modules it imports anywhere: at the top, in a function, for type checking."""
    modules = {
        ".".join(p.relative_to(root.parent).with_suffix("").parts).removesuffix(".__init__"): p
        for p in root.rglob("*.py")
    }
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        targets: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                # `from package import module` is that module; anything else, its module's
                subs = {f"{node.module}.{alias.name}" for alias in node.names} & modules.keys()
                targets.update(subs or {node.module})
        graph[name] = {t for t in targets if t in modules and t not in ("rtneat", name)}
    graph.pop("rtneat", None)
    return graph


def import_circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected groups of more than one module (Tarjan): each holds a circle."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    circles: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        for target in sorted(graph.get(node, ())):
            if target not in index:
                visit(target)
                low[node] = min(low[node], low[target])
            elif target in stack:
                low[node] = min(low[node], index[target])
        if low[node] == index[node]:
            group = []
            while True:
                member = stack.pop()
                group.append(member)
                if member == node:
                    break
            if len(group) > 1:
                circles.append(sorted(group))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return circles


def test_the_circle_finder_finds_a_circle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert import_circles(graph) == [["a", "b", "c"]]
    assert import_circles({"a": {"b"}, "b": set()}) == []


def test_no_modules_import_each_other_in_a_circle():
    """Within a layer too, and lazily too: a circle of imports is one piece of code in two
    files (the runners' shared files, the tasks' registry, the genome's conveniences)."""
    assert import_circles(module_imports(Path(rtneat.__file__).parent)) == []


def test_the_headless_world_never_imports_arcade():
    world = Path(rtneat.__file__).parent / "game" / "world.py"
    assert "arcade" not in world.read_text()


def test_only_the_viewer_imports_arcade_or_pyglet():
    root = Path(rtneat.__file__).parent
    pattern = re.compile(r"^\s*(?:from|import) (?:arcade|pyglet)\b", re.M)
    importers = {
        p.relative_to(root).as_posix() for p in root.rglob("*.py") if pattern.search(p.read_text())
    }
    assert importers == {"game/viewer.py"}


def python(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(Path(rtneat.__file__).parents[1])}
    command = [sys.executable, *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=120, cwd=cwd, env=env)


def loads_none_of(modules: set[str], code: str) -> None:
    """Run `code` in a fresh interpreter; fail if it imported any of `modules`."""
    check = f"loaded = sorted({{m.partition('.')[0] for m in sys.modules}} & {modules!r})"
    result = python("-c", f"import sys\n{code}\n{check}\nassert not loaded, loaded\n")
    assert result.returncode == 0, result.stderr[-2000:]


def test_importing_rtneat_and_its_cli_loads_no_arcade_and_no_matplotlib():
    loads_none_of(
        WINDOW_ONLY | {"matplotlib"}, "import rtneat, rtneat.cli, rtneat.experiments.runner"
    )


def test_a_run_that_writes_no_plot_never_imports_matplotlib():
    # A sweep's worker: run_experiment without an output directory draws nothing.
    code = (
        "from rtneat.experiments.registry import load_experiment\n"
        "from rtneat.experiments.runner import run_experiment\n"
        "run_experiment(load_experiment('xor2-empty', ['run.reproductions=50']), 1)"
    )
    loads_none_of({"matplotlib"}, code)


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
