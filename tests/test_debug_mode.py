"""Debug mode (`RTNEAT_DEBUG=1`): the core compiled with bounds checks, in a cache folder of its
own, gives the same runs as the normal build.

Slow: it compiles the whole core cold (many minutes on 2 cores), so it is deselected by default;
run it with `pytest -m slow`.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

RUNS = {
    "xor3-combined-2": ["run", "xor3-combined-2", "--set", "run.reproductions=400", "--quiet"],
    "game-combined-2": [
        "game",
        "game-combined-2",
        "--headless",
        "--ticks",
        "400",
        "--agents",
        "30",
    ],
}


def metrics(out: Path, args: list[str], **env: str) -> str:
    """The metrics.csv of `rtneat ARGS --seed 3 --out OUT` run in a fresh process."""
    chosen = ("RTNEAT_DEBUG", "RTNEAT_CACHE_DIR", "NUMBA_CACHE_DIR")  # set here, or not at all
    environment = {k: v for k, v in os.environ.items() if k not in chosen} | env
    subprocess.run(
        [sys.executable, "-m", "rtneat", *args, "--seed", "3", "--out", str(out)],
        env=environment,
        check=True,
        capture_output=True,
        timeout=3600,
    )
    return (out / "metrics.csv").read_text()


@pytest.mark.slow
def test_a_debug_build_runs_exactly_as_the_normal_one(tmp_path: Path) -> None:
    debug_cache = tmp_path / "debug-cache"
    for name, args in RUNS.items():
        normal = metrics(tmp_path / f"{name}-normal", args)
        debug = metrics(
            tmp_path / f"{name}-debug", args, RTNEAT_DEBUG="1", RTNEAT_CACHE_DIR=str(debug_cache)
        )
        assert debug == normal, name
        assert len(normal.splitlines()) > 5
    assert any(debug_cache.rglob("*.nbi"))  # the debug build went to its own folder
