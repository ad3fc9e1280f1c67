"""Where numba keeps rtneat's compiled core, and when a cached function is stale.

numba checks only a cached function's own file, but a caller's object code holds the callees it
inlined or linked, from other modules. So each module of the core is cached in a folder named by
a digest of its code and of the code of every compiled module it can reach: the modules it
imports (transitively), and for each `generic` operation the modules that register an
implementation of it. Code means the syntax tree without docstrings: editing a comment, a
docstring, or a module with no compiled code (the command line, the API, a test) recompiles
nothing; editing a compiled module recompiles just the modules that reach it, and never loads a
caller that inlined an old callee.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import json
import os
from pathlib import Path
from typing import Any

PACKAGE = Path(__file__).resolve().parent
COMPILED_MARKS = ("@jit", "jit(", "@struct", "@generic", ".register(")  # in a module's text


def cache_root(debug: bool) -> Path:
    """The folder of every module's cache (`RTNEAT_CACHE_DIR`, else the user's cache folder)."""
    base = os.environ.get("RTNEAT_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache", "rtneat"
    )
    return Path(base) / "numba" / ("debug" if debug else "release")


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _top_level(tree: ast.Module) -> list[ast.stmt]:
    """The module's own statements, into `if` and `try` blocks (an import inside a function is
    Python's business at run time, never compiled code's)."""
    found, todo = [], list(tree.body)
    while todo:
        node = todo.pop(0)
        found.append(node)
        if isinstance(node, ast.If | ast.Try):
            todo.extend(node.body + node.orelse + getattr(node, "finalbody", []))
    return found


def _analyse(path: Path) -> dict[str, Any]:
    """One source file: its code's digest, whether it holds compiled code, the package modules
    it imports, and the modules whose generic operations it extends (`op.register(...)`)."""
    source = path.read_text(encoding="utf-8")
    tree = ast.parse(source)
    imports: set[str] = set()
    imported_from: dict[str, str] = {}
    for node in _top_level(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module.startswith("rtneat"):
                imports.add(node.module)
                for alias in node.names:
                    imported_from[alias.asname or alias.name] = node.module
                    imports.add(f"{node.module}.{alias.name}")  # a submodule, maybe
        elif isinstance(node, ast.Import):
            imports.update(a.name for a in node.names if a.name.startswith("rtneat"))
    registers = set()
    for found in ast.walk(tree):
        if isinstance(found, ast.Call) and isinstance(found.func, ast.Attribute):
            target = found.func.value
            if found.func.attr == "register" and isinstance(target, ast.Name):
                if target.id in imported_from:
                    registers.add(imported_from[target.id])
        if isinstance(found, ast.FunctionDef | ast.ClassDef | ast.AsyncFunctionDef | ast.Module):
            body = found.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                body[0].value.value = ""  # docstrings are not code
    return {
        "digest": hashlib.sha256(ast.dump(tree, include_attributes=False).encode()).hexdigest(),
        "compiled": any(mark in source for mark in COMPILED_MARKS),
        "imports": sorted(imports),
        "registers": sorted(registers),
    }


def _memo_path() -> Path:
    return cache_root(False).parent / "modules.json"


@functools.cache
def _modules() -> dict[str, dict[str, Any]]:
    """Every module of the package, analysed (`_analyse`); kept in the cache folder by each
    file's size and time, so a process parses only the files that changed."""
    try:
        memo = json.loads(_memo_path().read_text())
    except (OSError, ValueError):
        memo = {}
    modules, changed = {}, False
    for path in sorted(PACKAGE.rglob("*.py")):
        stat = path.stat()
        stamp = [stat.st_size, stat.st_mtime_ns]
        name = _module_name(path)
        entry = memo.get(name)
        if not isinstance(entry, dict) or entry.get("stamp") != stamp:
            entry = {"stamp": stamp, **_analyse(path)}
            changed = True
        modules[name] = entry
    if changed:
        try:
            _memo_path().parent.mkdir(parents=True, exist_ok=True)
            temporary = _memo_path().with_suffix(f".{os.getpid()}.tmp")
            temporary.write_text(json.dumps(modules))
            os.replace(temporary, _memo_path())
        except OSError:
            pass  # a read-only cache: parsed again next time
    return modules


def reach(name: str) -> set[str]:
    """The modules whose code compiled code of module `name` may hold: those it imports at its
    top level, transitively, and the modules that register implementations of the generic
    operations of any of them."""
    modules = _modules()
    extended_by: dict[str, set[str]] = {}
    for other, module in modules.items():
        for target in module["registers"]:
            extended_by.setdefault(target, set()).add(other)
    seen: set[str] = set()
    todo = [name]
    while todo:
        current = todo.pop()
        if current in seen or current not in modules:
            continue
        seen.add(current)
        todo.extend(modules[current]["imports"])
        todo.extend(extended_by.get(current, ()))
    return seen


@functools.cache
def module_digest(name: str) -> str:
    """The digest of module `name`'s code and of the compiled modules in its `reach`."""
    modules = _modules()
    digest = hashlib.sha256()
    for reached in sorted(reach(name)):
        if modules[reached]["compiled"] or reached == name:
            digest.update(f"{reached}:{modules[reached]['digest']}\n".encode())
    return digest.hexdigest()[:16]


def install(numba: Any, debug: bool) -> None:
    """Make numba cache every function of rtneat's package by `module_digest`, other functions
    as it always does. (`NUMBA_CACHE_DIR` set by the user: numba's own locator, by source file.)"""
    from numba.core import caching

    root = cache_root(debug)

    class ModuleDigestLocator(caching._CacheLocator):
        def __init__(self, py_func: Any, py_file: str) -> None:
            self._py_file = py_file  # numba names it in its warnings
            self._name = _module_name(Path(py_file).resolve())
            code = py_func.__code__
            self._code = hashlib.sha256(
                code.co_code + repr((code.co_names, code.co_varnames)).encode()
            ).hexdigest()[:8]
            self._path = root / f"{self._name}-{module_digest(self._name)}"

        def get_cache_path(self) -> str:
            return str(self._path)

        def get_source_stamp(self) -> Any:
            return module_digest(self._name)  # the folder says it already; lines may move

        def get_disambiguator(self) -> str:
            return self._code  # not the line: lines move when a docstring changes

        @classmethod
        def from_function(cls, py_func: Any, py_file: str) -> Any:
            path = Path(py_file).resolve()
            if not path.is_file() or PACKAGE not in path.parents:
                return None
            return cls(py_func, py_file)

    locators = caching.CacheImpl._locator_classes
    if not any(c.__name__ == "ModuleDigestLocator" for c in locators):
        locators.insert(0, ModuleDigestLocator)
