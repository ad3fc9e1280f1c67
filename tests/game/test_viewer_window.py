"""The Arcade viewer in a REAL window under Xvfb: 120 ticks, a screenshot, agents and outline.

Xvfb is started here on a free display (`-displayfd`), the viewer runs in a child process bounded
by a timeout, and both are torn down. Skipped only when Xvfb is not installed
(`.ci/install-display.sh` installs it).
"""

from __future__ import annotations

import os
import select
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from rtneat.game.render import PALETTE_RGB

_, OUTSIDE, INSIDE, OUTLINE, TEXT = PALETTE_RGB
SRC = Path(__file__).resolve().parents[2] / "src"

VIEWER_SCRIPT = """
import sys
from rtneat.config import GameConfig
from rtneat.game.session import RandomBrainSession
from rtneat.game.viewer import run_viewer

# Agents spawn on the objective and drift slowly (small weights), so after 120 ticks some are
# still inside (blue) and some have walked out (red).
game = GameConfig(centre_x=400.0, centre_y=300.0, radius=100.0, spawn_x=400.0, spawn_y=300.0,
                  spawn_radius=150.0)
session = RandomBrainSession(300, seed=5, num_brains=16, swap_every=20, weight_dev=0.5, game=game)
saved = run_viewer(session, ticks=120, screenshot=sys.argv[1])
assert saved is not None and session.world.tick == 120, (saved, session.world.tick)
print("ok", session.world.tick, session.stats().fraction_inside)
"""


@pytest.fixture(scope="module")
def xvfb_display() -> Iterator[str]:
    """A private Xvfb display (`:N`), killed after the module's tests."""
    xvfb = shutil.which("Xvfb")
    if xvfb is None:
        pytest.skip("Xvfb is not installed; run .ci/install-display.sh to test the real window")
    read_fd, write_fd = os.pipe()
    command = [xvfb, "-displayfd", str(write_fd), "-screen", "0", "1024x768x24", "-nolisten", "tcp"]
    proc = subprocess.Popen(
        command, pass_fds=(write_fd,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    os.close(write_fd)
    try:
        ready, _, _ = select.select([read_fd], [], [], 15.0)
        if not ready:
            raise RuntimeError("Xvfb did not report a display within 15 s")
        number = os.read(read_fd, 64).decode().strip()
        yield f":{number}"
    finally:
        os.close(read_fd)
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def colour_count(image: np.ndarray, rgb: tuple[int, int, int], tolerance: int = 8) -> int:
    return int(np.all(np.abs(image.astype(int) - rgb) <= tolerance, axis=2).sum())


def assert_frame_shows_agents_and_circle(
    shot: Path, centre: tuple[float, float], radius: float
) -> np.ndarray:
    """The 800×600 frame has blue agents inside, red ones outside, and the circle's green outline
    (world y points up, image rows down). Returns the image for further checks."""
    image = np.asarray(Image.open(shot).convert("RGB"))
    assert image.shape == (600, 800, 3)
    assert colour_count(image, INSIDE) > 100, "no blue agents (inside the objective)"
    assert colour_count(image, OUTSIDE) > 100, "no red agents (outside the objective)"
    rows, cols = np.nonzero(np.all(np.abs(image.astype(int) - OUTLINE) <= 8, axis=2))
    radii = np.hypot(cols - centre[0], (600 - rows) - centre[1])
    assert np.sum(np.abs(radii - radius) <= 3) > 200, "the objective outline is missing"
    return image


def test_real_window_runs_120_ticks_and_screenshots_agents_and_objective(
    xvfb_display: str, tmp_path: Path
) -> None:
    shot = tmp_path / "viewer.png"
    env = {k: v for k, v in os.environ.items() if k != "ARCADE_HEADLESS"}
    env |= {"DISPLAY": xvfb_display, "PYTHONPATH": str(SRC)}
    result = subprocess.run(
        [sys.executable, "-c", VIEWER_SCRIPT, str(shot)],
        env=env,
        capture_output=True,
        text=True,
        timeout=90,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.startswith("ok 120")
    # The circle of radius 100 around the world centre (400, 300).
    image = assert_frame_shows_agents_and_circle(shot, (400, 300), 100)
    assert colour_count(image[:30], TEXT, tolerance=60) > 20, "the HUD text is missing"
