"""Cold compile time per entry point and cache size, per kind of run (issue 19).

Run as `python bench/compile_table.py [KIND...] [--top N]`. Each kind runs as its own process on
a fresh, empty `RTNEAT_CACHE_DIR` (cold), then once more on the cache it left (warm), and prints
the whole process's time for both, the cache's size and files, and the functions numba compiled,
by their own compile time (numba's event API, `numba.core.event`: a function's time without the
callees it compiled on the way). The baseline is the same kind's warm process, measured beside.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

# Each kind: the command line of a short run of it (after `rtneat`), as a user would first try it.
KINDS: dict[str, list[str]] = {
    "xor3": ["run", "xor3", "--set", "run.reproductions=200"],
    "recurrent": [
        "run",
        "xor3",
        "--set",
        "run.reproductions=200",
        "--set",
        "network.mode=recurrent",
    ],
    "eda": ["run", "xor3-eda-0-10", "--set", "run.reproductions=200"],
    "python": ["run", str(HERE / "compile_python_task.toml")],
    "vector": ["run", "vector-agents", "--set", "run.reproductions=200"],
    "gym": ["run", "gym-cartpole", "--set", "run.reproductions=200"],
    "gym-realtime": ["run", "gym-cartpole-realtime", "--set", "run.reproductions=200"],
    "game": ["game", "--headless", "--ticks", "200", "--agents", "100"],
}


def child(args: list[str], report: Path) -> None:
    """Run `rtneat ARGS` in this process, recording numba's compile events into `report`."""
    from numba.core import event

    from rtneat.cli import app

    with event.install_recorder("numba:compile") as recorder:
        try:
            code = app(args, standalone_mode=False)  # an exit status, or None
        except SystemExit as exc:
            code = exc.code
    stack: list[tuple[str, float, float]] = []  # (name, start, time spent in callees)
    own: dict[str, float] = {}
    for stamp, ev in recorder.buffer:
        dispatcher = ev.data.get("dispatcher") if ev.data else None
        name = getattr(getattr(dispatcher, "py_func", None), "__qualname__", str(dispatcher))
        module = getattr(getattr(dispatcher, "py_func", None), "__module__", "")
        name = f"{module}.{name}"
        if ev.is_start:
            stack.append((name, stamp, 0.0))
        else:
            name, start, inner = stack.pop()
            spent = stamp - start
            own[name] = own.get(name, 0.0) + spent - inner
            if stack:
                parent, pstart, pinner = stack[-1]
                stack[-1] = (parent, pstart, pinner + spent)
    report.write_text(json.dumps(own))
    if code:
        sys.exit(code)


def cache_size(folder: Path) -> tuple[int, int]:
    files = [p for p in folder.rglob("*") if p.is_file()]
    return sum(p.stat().st_size for p in files), len(files)


def measure(kind: str, top: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(
            os.environ,
            RTNEAT_CACHE_DIR=str(Path(tmp) / "cache"),
            PYTHONPATH=os.environ.get("COMPILE_TABLE_SRC", str(HERE.parent / "src"))
            + os.pathsep
            + str(HERE.parent / "tests"),
        )
        env.pop("NUMBA_CACHE_DIR", None)
        times = []
        for attempt in ("cold", "warm"):
            report = Path(tmp) / f"{attempt}.json"
            out = Path(tmp) / f"run-{attempt}"
            command = [*KINDS[kind], "--out", str(out), "--quiet"]
            if kind == "game":
                command = [a for a in command if a != "--quiet"]
            started = time.perf_counter()
            done = subprocess.run(
                [sys.executable, __file__, "--child", str(report), "--", *command],
                env=env,
                cwd=tmp,
                capture_output=True,
                text=True,
            )
            times.append(time.perf_counter() - started)
            if done.returncode != 0:
                print(f"{kind}: {attempt} run failed ({done.returncode}):\n{done.stderr[-2000:]}")
                return
        own = json.loads((Path(tmp) / "cold.json").read_text())
        size, files = cache_size(Path(tmp) / "cache")
        total = sum(own.values())
        print(
            f"\n## {kind}: cold {times[0]:.1f} s, warm {times[1]:.1f} s (cold/warm "
            f"{times[0] / times[1]:.1f}x), compiling {total:.1f} s in {len(own)} functions, "
            f"cache {size / 1e6:.1f} MB in {files} files"
        )
        for name, spent in sorted(own.items(), key=lambda kv: -kv[1])[:top]:
            print(f"  {spent:7.2f} s  {name}")


def main() -> None:
    if "--child" in sys.argv:
        at = sys.argv.index("--child")
        child(sys.argv[sys.argv.index("--") + 1 :], Path(sys.argv[at + 1]))
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("kinds", nargs="*", metavar="KIND", help=f"of {', '.join(KINDS)} (all)")
    parser.add_argument("--top", type=int, default=12, help="functions listed per kind")
    options = parser.parse_args()
    unknown = [k for k in options.kinds if k not in KINDS]
    if unknown:
        parser.error(f"{unknown[0]!r} is not a kind: one of {', '.join(KINDS)}")
    for kind in options.kinds or list(KINDS):
        measure(kind, options.top)


if __name__ == "__main__":
    main()
