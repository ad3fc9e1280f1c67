"""An Arcade 3 window over a running game session (thesis §4.3; SPEC §8 "the window is a viewer").

The viewer owns no evolution logic: it calls `session.step()` at the world's fixed tick rate (an
accumulator in `on_update`, decoupled from the frame rate, with a cap so a slow machine slows the
simulation down instead of spiralling), draws `session.world` and forwards user input.

Drawing: all agents in ONE draw call — a point-shader program over a float32 buffer written from
the numpy positions each frame (notes/arcade.md: 113 fps at 10,000 agents on llvmpipe, against 44
for a SpriteList and 3 for a draw call per agent). Antialiasing is off (4× MSAA costs 10–17 ms a
frame on software GL). Agents are blue inside the objective and red outside, as in fig. 18.

Keys: space pause, +/- simulation speed, R restart, S screenshot, Esc quit; a mouse click moves
the objective there (the NERO idea). `run_viewer(session, ticks=T, screenshot=FILE)` runs T ticks
as fast as the window allows, saves the last frame and exits (CI, docs, bug reports).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path

import arcade
import arcade.gl
import numpy as np
from numpy.typing import NDArray

from rtneat.game.render import AGENT_RADIUS, PALETTE_RGB
from rtneat.game.session import GameSession, RandomBrainSession, SessionStats

SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0)
MAX_TICKS_PER_FRAME = 64
SCRIPTED_TICKS_PER_FRAME = 8  # `run_viewer(ticks=T)`: T ticks as fast as frames allow
BACKGROUND, OUTSIDE, INSIDE, OUTLINE, TEXT = PALETTE_RGB

POINT_VERTEX_SHADER = """
#version 330
uniform vec2 world_size;
in vec2 in_pos;
in float in_inside;
out float v_inside;
void main() {
    gl_Position = vec4(in_pos / world_size * 2.0 - 1.0, 0.0, 1.0);
    v_inside = in_inside;
}
"""

POINT_FRAGMENT_SHADER = """
#version 330
uniform vec3 inside_colour;
uniform vec3 outside_colour;
in float v_inside;
out vec4 f_colour;
void main() {
    vec2 p = gl_PointCoord * 2.0 - 1.0;
    if (dot(p, p) > 1.0) discard;  // round points
    f_colour = vec4(mix(outside_colour, inside_colour, v_inside), 1.0);
}
"""


def ticks_due(
    accumulator: float, elapsed: float, speed: float, dt: float, cap: int = MAX_TICKS_PER_FRAME
) -> tuple[int, float]:
    """Fixed-timestep accumulator: ticks to run this frame and the carried-over time.

    Simulated time advances by `elapsed · speed`; whole ticks of `dt` are run. Past `cap` ticks the
    backlog is dropped, so the simulation runs slower than asked rather than falling behind.
    """
    total = accumulator + elapsed * speed
    count = int(total / dt + 1e-9)
    if count > cap:
        return cap, 0.0
    return count, max(0.0, total - count * dt)


def _unit_rgb(rgb: tuple[int, int, int]) -> tuple[float, float, float]:
    return rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0


class AgentPoints:
    """Every agent as one round GL point, drawn in one call from the world's numpy arrays."""

    def __init__(self, ctx: arcade.ArcadeContext, world_size: tuple[float, float]) -> None:
        self.ctx = ctx
        self.program = ctx.program(
            vertex_shader=POINT_VERTEX_SHADER, fragment_shader=POINT_FRAGMENT_SHADER
        )
        self.program["world_size"] = world_size
        self.program["inside_colour"] = _unit_rgb(INSIDE)
        self.program["outside_colour"] = _unit_rgb(OUTSIDE)
        self.capacity = 0
        self.buffer, self.geometry = self._reserve(1)

    def _reserve(self, count: int) -> tuple[arcade.gl.Buffer, arcade.gl.Geometry]:
        """A vertex buffer for `count` agents (growing by doubling) and its point geometry."""
        self.capacity = max(count, 2 * self.capacity)
        buffer = self.ctx.buffer(reserve=self.capacity * 12)  # 3 float32 per agent
        description = arcade.gl.BufferDescription(buffer, "2f 1f", ["in_pos", "in_inside"])
        return buffer, self.ctx.geometry([description], mode=self.ctx.POINTS)

    def draw(self, positions: NDArray[np.floating], inside: NDArray[np.bool_], radius: int) -> None:
        count = len(positions)
        if count > self.capacity:
            self.buffer, self.geometry = self._reserve(count)
        data = np.empty((count, 3), dtype=np.float32)
        data[:, :2] = positions
        data[:, 2] = inside
        self.buffer.write(data.tobytes())
        self.ctx.point_size = 2 * radius
        self.geometry.render(self.program, vertices=count)


@dataclass
class FrameClock:
    """Frames per second as an exponential moving average of frame intervals."""

    last: float = 0.0
    interval: float = 0.0

    def tick(self) -> float:
        now = time.perf_counter()
        if self.last:
            gap = now - self.last
            self.interval = gap if not self.interval else 0.9 * self.interval + 0.1 * gap
        self.last = now
        return 1.0 / self.interval if self.interval else 0.0


def hud_line(stats: SessionStats, speed: float, fps: float, paused: bool) -> str:
    """The HUD: simulated time, speed, reproductions, species, share inside, fps."""
    text = (
        f"t {stats.simulated_time:.1f}s  x{speed:g}  reproductions {stats.reproductions}  "
        f"species {stats.species}  inside {stats.fraction_inside:.1%}  "
        f"best {stats.best_fitness:.1f}  fps {fps:.0f}"
    )
    return text + ("  PAUSED" if paused else "")


class GameWindow(arcade.Window):
    """The window: steps the session at its tick rate, draws the world, forwards input."""

    def __init__(
        self,
        session: GameSession,
        *,
        ticks: int | None = None,
        screenshot: Path | None = None,
        speed: float = 1.0,
        agent_radius: int = AGENT_RADIUS,
        title: str = "rtneat — real-time NEAT",
    ) -> None:
        world = session.world
        fast = ticks is not None  # scripted run: as many ticks per frame as the cap allows
        rate = 1 / 1000 if fast else 1 / 60
        super().__init__(
            round(world.width),
            round(world.height),
            title,
            antialiasing=False,
            update_rate=rate,
            draw_rate=rate,
            vsync=False,
        )
        self.session = session
        self.ticks_left = ticks
        self.screenshot = screenshot
        self.saved: Path | None = None
        self.pending_screenshot: Path | None = None  # saved at the end of the next on_draw
        self.speed = speed
        self.agent_radius = agent_radius
        self.paused = False
        self.accumulator = 0.0
        self.clock = FrameClock()
        self.background_color = (*BACKGROUND, 255)
        self.points = AgentPoints(self.ctx, (world.width, world.height))
        self.hud = arcade.Text("", 8, self.height - 18, (*TEXT, 255), font_size=10)
        self.done = False

    # -- simulation ---------------------------------------------------------------------------

    def on_update(self, delta_time: float) -> None:
        if self.done:
            self.close()
            return
        if self.paused:
            return
        if self.ticks_left is not None:
            count = min(self.ticks_left, SCRIPTED_TICKS_PER_FRAME)
            self.ticks_left -= count
        else:
            dt = self.session.world.dt
            count, self.accumulator = ticks_due(self.accumulator, delta_time, self.speed, dt)
        for _ in range(count):
            self.session.step()

    # -- drawing ------------------------------------------------------------------------------

    def on_draw(self) -> None:
        self.clear()
        world = self.session.world
        sx, sy = self.width / world.width, self.height / world.height
        for line in world.objective.outlines():
            points = [(float(x) * sx, float(y) * sy) for x, y in line]
            arcade.draw_line_strip(points, (*OUTLINE, 255), line_width=2)
        self.points.draw(world.positions, world.inside(), self.agent_radius)
        stats = self.session.stats()
        self.hud.text = hud_line(stats, self.speed, self.clock.tick(), self.paused)
        self.hud.y = self.height - 18
        self.hud.draw()
        if self.ticks_left == 0 and not self.done:
            self.pending_screenshot = self.screenshot
            self.done = True  # close on the next update, after this frame is saved
        if self.pending_screenshot is not None:
            self.saved = self.save_screenshot(self.pending_screenshot)
            self.pending_screenshot = None

    def save_screenshot(self, path: Path) -> Path:
        """Save the frame just drawn as a PNG (call from on_draw, before the buffer flips)."""
        path.parent.mkdir(parents=True, exist_ok=True)
        arcade.get_image(0, 0, self.width, self.height).convert("RGB").save(path)
        return path

    # -- input --------------------------------------------------------------------------------

    def on_key_press(self, symbol: int, modifiers: int) -> None:
        keys = arcade.key
        if symbol == keys.SPACE:
            self.paused = not self.paused
        elif symbol in (keys.PLUS, keys.EQUAL, keys.NUM_ADD):
            self.speed = _next_speed(self.speed, +1)
        elif symbol in (keys.MINUS, keys.NUM_SUBTRACT):
            self.speed = _next_speed(self.speed, -1)
        elif symbol == keys.R:
            self.session.restart()
            self.accumulator = 0.0
        elif symbol == keys.S:
            self.pending_screenshot = Path(f"rtneat-tick{self.session.world.tick:08d}.png")
        elif symbol == keys.ESCAPE:
            self.close()

    def on_mouse_press(self, x: int, y: int, button: int, modifiers: int) -> None:
        """Move the objective to the click (window → world coordinates)."""
        world = self.session.world
        world.objective.move_to(x * world.width / self.width, y * world.height / self.height)


def _next_speed(speed: float, direction: int) -> float:
    """The next simulation speed up (+1) or down (-1) in `SPEEDS`."""
    index = int(np.argmin([abs(s - speed) for s in SPEEDS]))
    return SPEEDS[min(max(index + direction, 0), len(SPEEDS) - 1)]


def run_viewer(
    session: GameSession,
    *,
    ticks: int | None = None,
    screenshot: str | Path | None = None,
    speed: float = 1.0,
    agent_radius: int = AGENT_RADIUS,
) -> Path | None:
    """Open the window over `session` and run until closed; returns the screenshot path if saved.

    With `ticks`, run that many ticks as fast as the window allows, save `screenshot` (if given)
    from the last frame and close.
    """
    if ticks is not None and ticks < 0:
        raise ValueError(f"ticks must be ≥ 0, got {ticks}")
    target = Path(screenshot) if screenshot is not None else None
    window = GameWindow(
        session, ticks=ticks, screenshot=target, speed=speed, agent_radius=agent_radius
    )
    arcade.run()
    return window.saved


def main(argv: list[str] | None = None) -> None:
    """`python -m rtneat.game.viewer`: the viewer over fixed random brains (no evolution)."""
    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--agents", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--ticks", type=int, default=None)
    parser.add_argument("--screenshot", type=Path, default=None)
    parser.add_argument("--swap-every", type=int, default=30)
    args = parser.parse_args(argv)
    session = RandomBrainSession(args.agents, seed=args.seed, swap_every=args.swap_every)
    saved = run_viewer(session, ticks=args.ticks, screenshot=args.screenshot)
    if saved is not None:
        print(f"screenshot: {saved}")


if __name__ == "__main__":
    main()
