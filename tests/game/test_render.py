"""Headless frames (numpy + Pillow): blue inside, red outside (fig. 18), outline, GIF recording."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from rtneat.game import Circle, RectangleFrame, World
from rtneat.game.render import PALETTE_RGB, GifRecorder, render_frame

BACKGROUND, OUTSIDE, INSIDE, OUTLINE, _ = PALETTE_RGB


def pixel(image: Image.Image, x: float, y: float, world_height: float = 600.0) -> tuple:
    """The colour at world point (x, y) (y up) of a scale-1 frame."""
    return image.getpixel((int(x), int(world_height - y)))


def two_agent_world() -> World:
    world = World(2, objective=Circle((400.0, 300.0), 60.0))
    world.reset(seed=0)
    world.positions[:] = [[400.0, 300.0], [100.0, 500.0]]
    return world


def test_agents_are_blue_inside_and_red_outside_with_the_outline_drawn() -> None:
    image = render_frame(two_agent_world())
    assert image.size == (800, 600) and image.mode == "RGB"
    assert pixel(image, 400, 300) == INSIDE
    assert pixel(image, 100, 500) == OUTSIDE
    assert pixel(image, 460, 300) == OUTLINE or pixel(image, 459, 300) == OUTLINE
    assert pixel(image, 700, 100) == BACKGROUND


def test_frame_objective_draws_two_rectangles() -> None:
    world = World(1, objective=RectangleFrame((400.0, 300.0), 200.0, 100.0, 20.0))
    world.reset(seed=0)
    image = np.asarray(render_frame(world))
    row = image[300]  # the horizontal line through the centre crosses 4 vertical edges
    hits = np.flatnonzero(np.all(row == OUTLINE, axis=1))
    edges = [c for c in (180, 220, 580, 620) if np.any(np.abs(hits - c) <= 1)]
    assert len(edges) == 4


def test_ten_thousand_agents_render_and_agents_at_walls_do_not_crash() -> None:
    world = World(10_000)
    world.reset(seed=1)
    world.positions[:] = np.random.default_rng(0).uniform(0, 1, (10_000, 2)) * [800, 600]
    world.positions[:2] = [[0.0, 0.0], [800.0, 600.0]]
    image = np.asarray(render_frame(world, hud="t=0.00s"))
    blue = np.all(image == INSIDE, axis=2).sum()
    red = np.all(image == OUTSIDE, axis=2).sum()
    assert red > blue > 1000


def test_gif_recorder_keeps_every_kth_tick(tmp_path: Path) -> None:
    world = two_agent_world()
    recorder = GifRecorder(tmp_path / "run.gif", every=5, scale=0.25)
    kept = []
    for _ in range(12):
        world.step(np.array([[30.0, 0.0], [0.0, -30.0]]))  # Pillow merges identical frames
        kept.append(recorder.capture(world))
    assert kept == [i % 5 == 0 for i in range(12)]
    assert recorder.save() == 3
    with Image.open(tmp_path / "run.gif") as gif:
        assert gif.n_frames == 3 and gif.size == (200, 150)
