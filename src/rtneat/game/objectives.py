"""Objectives: the game's fitness landscapes (thesis §4.3 "Objectives", §5.2 eq. 14, fig. 18).

An objective maps agent positions to instantaneous fitness, says which agents are inside it, can be
moved (the viewer's mouse click, the NERO idea of SPEC §8) and describes its outline as closed
polylines in world coordinates, so any renderer can draw it without knowing its kind.

Both objectives read eq. 14 the same way: `d` is the distance from the agent to the objective's
*core* (the circle's centre; the frame's centre line), the agent is inside when `d ≤ R` (the
circle's radius; half the frame's thickness) and earns `100`, and outside it earns `100 / d`.
Eq. 14 compares `d` with `R`, which only makes sense when `d` is measured from the centre: were it
the distance to the edge, the condition would be `d > 0` and `100/d` would grow without bound just
outside the edge, paying more than being inside. Measured from the centre, outside fitness stays
below `100/R`, rises toward the objective and jumps to 100 on entering, as the thesis intends:
"agents outside the circle 'feel' the fitness gradient while ... inside ... equal amount".
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

INSIDE_FITNESS = 100.0
"""Instantaneous fitness of an agent inside the objective, and the numerator outside (eq. 14)."""

Positions = NDArray[np.floating]


@runtime_checkable
class Objective(Protocol):
    """A fitness landscape over the world (thesis §4.3): fitness, inside test, move, outline."""

    name: str

    def fitness(self, positions: Positions) -> NDArray[np.float64]:
        """Instantaneous fitness of each agent, `positions[N, 2]` → `[N]`, finite and ≥ 0."""
        ...

    def inside(self, positions: Positions) -> NDArray[np.bool_]:
        """Which agents are inside the objective (drawn blue; the others red, fig. 18)."""
        ...

    def move_to(self, x: float, y: float) -> None:
        """Put the objective's centre at `(x, y)`; its size and shape stay."""
        ...

    @property
    def centre(self) -> tuple[float, float]: ...

    def outlines(self) -> list[NDArray[np.float64]]:
        """Closed polylines `[K, 2]` (world coordinates, last point = first) to draw."""
        ...


def eq14_fitness(distance: NDArray[np.floating], radius: float) -> NDArray[np.float64]:
    """Instantaneous fitness of thesis eq. 14: `100/d` when `d > R`, else `100`."""
    d = np.asarray(distance, dtype=np.float64)
    safe = np.maximum(d, radius)  # only where d > R is 100/d used; never divides by zero
    return np.where(d > radius, INSIDE_FITNESS / safe, INSIDE_FITNESS)


def _circle_polyline(
    cx: float, cy: float, radius: float, segments: int = 96
) -> NDArray[np.float64]:
    theta = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    return np.column_stack([cx + radius * np.cos(theta), cy + radius * np.sin(theta)])


def _rectangle_polyline(cx: float, cy: float, half_w: float, half_h: float) -> NDArray[np.float64]:
    corners = [(-half_w, -half_h), (half_w, -half_h), (half_w, half_h), (-half_w, half_h)]
    points = [(cx + dx, cy + dy) for dx, dy in corners]
    return np.array([*points, points[0]], dtype=np.float64)


class Circle:
    """The circle objective of thesis §5.2 (fig. 23): radius 100, 60 or 20, fitness by eq. 14."""

    name = "circle"

    def __init__(self, centre: tuple[float, float], radius: float) -> None:
        if not radius > 0:
            raise ValueError(f"circle radius must be > 0, got {radius}")
        self._centre = np.array(centre, dtype=np.float64)
        self.radius = float(radius)

    @property
    def centre(self) -> tuple[float, float]:
        return float(self._centre[0]), float(self._centre[1])

    def distance(self, positions: Positions) -> NDArray[np.float64]:
        """`d` of eq. 14: Euclidean distance from each agent to the circle's centre."""
        delta = np.asarray(positions, dtype=np.float64) - self._centre
        return np.hypot(delta[:, 0], delta[:, 1])

    def fitness(self, positions: Positions) -> NDArray[np.float64]:
        """Eq. 14 with d the distance to the centre and R the radius."""
        return eq14_fitness(self.distance(positions), self.radius)

    def inside(self, positions: Positions) -> NDArray[np.bool_]:
        return self.distance(positions) <= self.radius

    def move_to(self, x: float, y: float) -> None:
        self._centre = np.array([x, y], dtype=np.float64)

    def outlines(self) -> list[NDArray[np.float64]]:
        return [_circle_polyline(*self.centre, self.radius)]

    def __repr__(self) -> str:
        return f"Circle(centre={self.centre}, radius={self.radius})"


class RectangleFrame:
    """The rectangular-frame objective of thesis §4.3, fig. 18.

    Reading of fig. 18 (the thesis shows a picture and no formula): the objective is the band
    between two concentric axis-aligned rectangles; "blue agents are within the frame, red agents
    are outside", so the hollow middle counts as outside. Fitness follows eq. 14 with the frame's
    centre line (a rectangle of half-size `half_width × half_height`) as the core: `d` is the
    distance to that centre line and `R = half_thickness`, so the band is `d ≤ R`, agents in the
    band earn 100 and every other agent, in the middle or beyond, earns `100/d`. The band's outer
    edge is the centre line grown by `half_thickness`, its inner edge the line shrunk by it.
    """

    name = "frame"

    def __init__(
        self,
        centre: tuple[float, float],
        half_width: float,
        half_height: float,
        half_thickness: float,
    ) -> None:
        if not 0 < half_thickness < min(half_width, half_height):
            raise ValueError(
                f"frame half_thickness must be in (0, {min(half_width, half_height)}) so the frame "
                f"has a hollow middle, got {half_thickness}"
            )
        self._centre = np.array(centre, dtype=np.float64)
        self.half_size = np.array([half_width, half_height], dtype=np.float64)
        self.half_thickness = float(half_thickness)

    @property
    def centre(self) -> tuple[float, float]:
        return float(self._centre[0]), float(self._centre[1])

    def distance(self, positions: Positions) -> NDArray[np.float64]:
        """`d` of eq. 14 read for the frame: distance from each agent to the centre line."""
        q = np.abs(np.asarray(positions, dtype=np.float64) - self._centre) - self.half_size
        outside = np.hypot(np.maximum(q[:, 0], 0.0), np.maximum(q[:, 1], 0.0))
        inside = np.minimum(np.maximum(q[:, 0], q[:, 1]), 0.0)  # ≤ 0 inside the rectangle
        return np.abs(outside + inside)  # |signed distance to the rectangle's boundary|

    def fitness(self, positions: Positions) -> NDArray[np.float64]:
        """Eq. 14 with d the distance to the centre line and R half the band's thickness."""
        return eq14_fitness(self.distance(positions), self.half_thickness)

    def inside(self, positions: Positions) -> NDArray[np.bool_]:
        return self.distance(positions) <= self.half_thickness

    def move_to(self, x: float, y: float) -> None:
        self._centre = np.array([x, y], dtype=np.float64)

    def outlines(self) -> list[NDArray[np.float64]]:
        cx, cy = self.centre
        (hw, hh), t = self.half_size, self.half_thickness
        return [
            _rectangle_polyline(cx, cy, hw + t, hh + t),
            _rectangle_polyline(cx, cy, hw - t, hh - t),
        ]

    def __repr__(self) -> str:
        hw, hh = self.half_size
        return (
            f"RectangleFrame(centre={self.centre}, half_size=({hw}, {hh}), "
            f"half_thickness={self.half_thickness})"
        )


def fraction_inside(objective: Objective, positions: ArrayLike) -> float:
    """Share of agents inside the objective, the game's success measure (thesis §6.2, fig. 30)."""
    flags = objective.inside(np.asarray(positions, dtype=np.float64).reshape(-1, 2))
    return float(flags.mean()) if flags.size else 0.0
