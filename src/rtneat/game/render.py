"""Headless frames of the game with numpy and Pillow, and a GIF recorder (thesis figs. 18, 23, 30).

Agents are drawn blue inside the objective and red outside, as in the thesis's figures; the
objective is outlined. Frames are painted as palette indices into a `uint8` array (one byte per
pixel) by stamping one disc offset at a time for all agents at once, so 10,000 agents cost a few
milliseconds and GIF frames need no colour quantisation. Never imports Arcade.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw

from rtneat.game.world import World
from rtneat.io.jsonio import atomic_path

BACKGROUND, OUTSIDE, INSIDE, OUTLINE, TEXT = range(5)
PALETTE_RGB: tuple[tuple[int, int, int], ...] = (
    (245, 245, 240),  # background
    (220, 40, 40),  # agents outside the objective: red
    (40, 80, 230),  # agents inside the objective: blue
    (30, 150, 60),  # objective outline: green
    (20, 20, 20),  # HUD text
)
AGENT_RADIUS = 4
MAX_GIF_FRAMES = 2000  # a GIF keeps at most this many frames (memory: one byte a pixel each)


@cache
def disc_offsets(radius: int) -> NDArray[np.intp]:
    """Integer pixel offsets `(dx, dy)` of a filled disc of `radius` pixels."""
    r = np.arange(-radius, radius + 1)
    dx, dy = np.meshgrid(r, r)
    keep = dx * dx + dy * dy <= radius * radius + radius  # a slightly fuller, rounder small disc
    return np.column_stack([dx[keep], dy[keep]])


def _palette_bytes() -> list[int]:
    flat = [channel for rgb in PALETTE_RGB for channel in rgb]
    return flat + [0] * (768 - len(flat))


def stamp_discs(
    canvas: NDArray[np.uint8],
    pixels: NDArray[np.intp],
    colours: NDArray[np.uint8],
    radius: int,
) -> None:
    """Paint a disc of palette index `colours[i]` at `pixels[i] = (col, row)` for every agent.

    Works on a copy padded by `radius` on every side, so no offset needs bounds checks (one flat
    fancy-index write per disc offset for all agents), then crops back; off-canvas parts vanish.
    """
    height, width = canvas.shape
    pad = radius + 1
    padded = np.zeros((height + 2 * pad, width + 2 * pad), dtype=np.uint8)
    padded[pad:-pad, pad:-pad] = canvas
    cols = np.clip(pixels[:, 0], -1, width) + pad
    rows = np.clip(pixels[:, 1], -1, height) + pad
    base = rows * padded.shape[1] + cols
    flat = padded.reshape(-1)
    for dx, dy in disc_offsets(radius):
        flat[base + (dy * padded.shape[1] + dx)] = colours
    canvas[:] = padded[pad:-pad, pad:-pad]


def to_pixels(points: NDArray[np.floating], world_height: float, scale: float) -> NDArray[np.intp]:
    """World coordinates (y up) to image pixels `(col, row)` (row 0 at the top)."""
    cols = np.floor(points[:, 0] * scale)
    rows = np.floor((world_height - points[:, 1]) * scale)
    return np.column_stack([cols, rows]).astype(np.intp)


def render_indexed(
    world: World,
    *,
    scale: float = 1.0,
    hud: str | None = None,
    agent_radius: int = AGENT_RADIUS,
) -> Image.Image:
    """The frame as a palette ("P") image: background, outline, agents, optional HUD text."""
    width, height = round(world.width * scale), round(world.height * scale)
    canvas = np.full((height, width), BACKGROUND, dtype=np.uint8)
    inside = world.inside()
    colours = np.where(inside, INSIDE, OUTSIDE).astype(np.uint8)
    stamp_discs(canvas, to_pixels(world.positions, world.height, scale), colours, agent_radius)
    image = Image.frombytes("P", (width, height), canvas.tobytes())
    image.putpalette(_palette_bytes())
    draw = ImageDraw.Draw(image)
    for line in world.objective.outlines():
        points = [tuple(p) for p in to_pixels(line, world.height, scale).tolist()]
        draw.line(points, fill=OUTLINE, width=2)
    if hud:
        box = draw.multiline_textbbox((6, 4), hud)
        draw.rectangle((box[0] - 3, box[1] - 2, box[2] + 3, box[3] + 2), fill=BACKGROUND)
        draw.multiline_text((6, 4), hud, fill=TEXT)
    return image


def hud_text(world: World, reproductions: int | None = None, species: int | None = None) -> str:
    """A short HUD: simulated time, share inside, and evolution counters when known."""
    parts = [f"t={world.simulated_time:7.2f}s", f"inside {world.fraction_inside():6.1%}"]
    if reproductions is not None:
        parts.append(f"reproductions {reproductions}")
    if species is not None:
        parts.append(f"species {species}")
    return "  ".join(parts)


def render_frame(
    world: World,
    *,
    scale: float = 1.0,
    hud: str | None = None,
    agent_radius: int = AGENT_RADIUS,
) -> Image.Image:
    """One RGB frame of the world: agents blue inside the objective, red outside (fig. 18)."""
    return render_indexed(world, scale=scale, hud=hud, agent_radius=agent_radius).convert("RGB")


class GifRecorder:
    """Record every `every`-th tick of a world into an animated GIF that plays in real time.

    Encoding costs ~35 ms a frame whatever the agent count (notes/arcade.md), so record sparsely.
    Call `capture(world)` once per tick; `save()` writes the file and returns the frame count.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        every: int = 6,
        scale: float = 1.0,
        max_frames: int = MAX_GIF_FRAMES,
    ) -> None:
        if every < 1:
            raise ValueError(f"every must be ≥ 1, got {every}")
        self.path = Path(path)
        self.every = every
        self.scale = scale
        self.max_frames = max_frames
        self.frames: list[Image.Image] = []
        self._calls = 0
        self._tick_rate = 60

    def capture(self, world: World, hud: str | None = None) -> bool:
        """Keep this tick's frame if it is an `every`-th one; True when a frame was kept."""
        self._calls += 1
        self._tick_rate = world.tick_rate
        if (self._calls - 1) % self.every or len(self.frames) >= self.max_frames:
            return False
        self.frames.append(render_indexed(world, scale=self.scale, hud=hud))
        return True

    def save(self) -> int:
        """Write the GIF (real-time playback: `every / tick_rate` seconds a frame)."""
        if not self.frames:
            raise ValueError("no frames captured; call capture(world) each tick first")
        duration_ms = max(20, round(1000 * self.every / self._tick_rate))
        first, *rest = self.frames
        with atomic_path(self.path) as tmp:
            first.save(
                tmp,
                format="GIF",
                save_all=True,
                append_images=rest,
                duration=duration_ms,
                loop=0,
                optimize=False,
            )
        return len(self.frames)
