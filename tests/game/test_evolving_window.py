"""`rtneat game` in a REAL window under Xvfb: 120 ticks of evolution, a screenshot, the circle.

Reuses the viewer window test's private Xvfb display (skipped only when Xvfb is not installed).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from .test_viewer_window import (
    SRC,
    assert_frame_shows_agents_and_circle,
    xvfb_display,  # noqa: F401 - a pytest fixture
)


def test_game_window_runs_120_ticks_and_screenshots_agents_and_circle(
    xvfb_display: str,  # noqa: F811
    tmp_path: Path,
) -> None:
    shot = tmp_path / "game.png"
    env = {k: v for k, v in os.environ.items() if k != "ARCADE_HEADLESS"}
    env |= {"DISPLAY": xvfb_display, "PYTHONPATH": str(SRC)}
    # Agents spawn over the circle's edge, so after 2 s some are inside (blue), some not (red).
    command = [sys.executable, "-m", "rtneat", "game", "game-circle-100", "--ticks", "120"]
    command += ["--screenshot", str(shot), "--agents", "200", "--seed", "2"]
    command += ["--set", "game.spawn_x=460", "--set", "game.spawn_y=260", "--set"]
    command += ["game.spawn_radius=120"]
    result = subprocess.run(command, env=env, capture_output=True, text=True, timeout=90)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "120 ticks" in result.stdout and str(shot) in result.stdout
    assert_frame_shows_agents_and_circle(shot, (460, 360), 100)
