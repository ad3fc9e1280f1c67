"""The real-time 2D game of thesis §4.3 / §5.2: a headless world, objectives, frames and a viewer.

`world`, `objectives`, `check`, `render` and `session` never import Arcade; only `viewer` does.
"""

from rtneat.game.check import WorldCheckError, check_world
from rtneat.game.objectives import Circle, Objective, RectangleFrame, fraction_inside
from rtneat.game.world import World, objective_from_config

__all__ = [
    "Circle",
    "Objective",
    "RectangleFrame",
    "World",
    "WorldCheckError",
    "check_world",
    "fraction_inside",
    "objective_from_config",
]
