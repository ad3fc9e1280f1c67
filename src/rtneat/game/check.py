"""`check_world`: a conformance checker for game worlds, in the spirit of Gymnasium's `check_env`.

It exercises the agent-batched contract documented in `rtneat.game.world` on a world (and its
objective) and raises `WorldCheckError` naming the first broken rule. It resets and steps the world
it is given, so run it on a world you are about to reset anyway.
"""

from __future__ import annotations

import numpy as np

from rtneat.game.objectives import INSIDE_FITNESS, Objective
from rtneat.game.world import ACTION_SIZE, OBSERVATION_SIZE, World


class WorldCheckError(AssertionError):
    """A world or objective breaks the game contract; the message says which rule."""


def _require(condition: bool, message: str) -> None:
    if not condition:
        raise WorldCheckError(message)


def check_objective(objective: Objective, width: float, height: float) -> None:
    """Fitness `[N]` finite, ≥ 0, 100 exactly inside (eq. 14); `move_to` moves the centre."""
    rng = np.random.default_rng(0)
    points = rng.uniform(0.0, 1.0, (256, 2)) * np.array([width, height])
    points = np.vstack([points, np.array([objective.centre])])
    fitness = np.asarray(objective.fitness(points))
    inside = np.asarray(objective.inside(points))
    _require(fitness.shape == (len(points),), "fitness must have shape [N]")
    _require(inside.shape == (len(points),) and inside.dtype == np.bool_, "inside must be bool[N]")
    _require(bool(np.isfinite(fitness).all() and (fitness >= 0).all()), "fitness finite, ≥ 0")
    _require(bool(np.all(fitness[inside] == INSIDE_FITNESS)), "fitness inside must be 100 (eq. 14)")
    _require(bool(np.all(fitness[~inside] < INSIDE_FITNESS)), "fitness outside must be below 100")
    outlines = objective.outlines()
    _require(len(outlines) > 0, "an objective needs at least one outline to draw")
    for line in outlines:
        _require(line.ndim == 2 and line.shape[1] == 2 and len(line) >= 3, "outline [K≥3, 2]")
        _require(bool(np.allclose(line[0], line[-1])), "outlines must be closed (last = first)")
    old = objective.centre
    objective.move_to(old[0] + 1.0, old[1] - 1.0)
    moved = objective.centre
    objective.move_to(*old)
    _require(np.allclose(moved, (old[0] + 1.0, old[1] - 1.0)), "move_to must move the centre")


def check_world(world: World, *, seed: int = 0, ticks: int = 30) -> None:
    """Check the reset/step/respawn_brain contract; raises `WorldCheckError` on the first breach."""
    n = world.num_agents
    check_objective(world.objective, world.width, world.height)
    obs = world.reset(seed=seed)
    _require(obs.shape == (n, OBSERVATION_SIZE), f"reset obs shape {obs.shape}, want ({n}, 2)")
    _require(bool(np.all(np.abs(obs) <= 1.0)), "observations must lie in [-1, 1]")
    _require(bool(np.array_equal(world.reset(seed=seed), obs)), "reset(seed) must be deterministic")
    _require(world.tick == 0 and not world.ages.any(), "reset must zero the tick and ages")
    rng = np.random.default_rng(seed)
    for _ in range(ticks):
        actions = rng.normal(0.0, 50.0, (n, ACTION_SIZE))  # large: drives bodies into the walls
        obs, reward, info = world.step(actions)
        _require(obs.shape == (n, OBSERVATION_SIZE), f"step obs shape {obs.shape}")
        _require(reward.shape == (n,), f"reward shape {reward.shape}, want ({n},)")
        _require(bool(np.isfinite(reward).all() and (reward >= 0).all()), "reward finite ≥ 0")
        _require(isinstance(info, dict), "info must be a dict")
        _require(bool(np.all(np.abs(obs) <= 1.0)), "bodies must stay inside the walls")
        speed = np.linalg.norm(world.velocities, axis=1)
        _require(bool(np.all(speed <= world.max_speed * np.sqrt(2) + 1e-9)), "speed over max")
    _require(world.tick == ticks and bool(np.all(world.ages == ticks)), "ages count ticks")
    mean = world.lifetime_fitness()
    _require(mean.shape == (n,) and bool(np.isfinite(mean).all()), "lifetime fitness [N] finite")
    before = world.positions.copy()
    world.respawn_brain(0)
    _require(bool(np.array_equal(world.positions, before)), "respawn_brain must keep the body")
    _require(world.ages[0] == 0 and world.lifetime_fitness()[0] == 0.0, "respawn_brain resets")
    world.reset(seed=seed)
