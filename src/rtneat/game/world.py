"""The headless game world: agent bodies as a struct of arrays (thesis §4.3, §5.2; SPEC §7).

Coordinates are pixels with the origin at the bottom-left and y pointing up (Arcade's convention),
so the world can be drawn without flipping. One tick is `dt = 1 / tick_rate` simulated seconds
(60 ticks per second in the thesis), whatever the frame rate of a viewer.

Contract (agent-batched, Gymnasium-like; `check_world` in `rtneat.game.check` verifies it):

- `reset(*, seed) -> obs[N, 2]`: bodies spawn uniformly in a disc at the bottom-left (§5.2).
- `step(actions[N, 2]) -> (obs[N, 2], reward[N], info)`: actions are raw network outputs; the
  velocity is `tanh(action) · max_speed` pixels per second per axis (the tanh of §2.1: velocities
  need signs), so a diagonal can reach √2·max_speed. Bodies move by `velocity · dt` and are
  clamped to the walls, the velocity component into a wall zeroed (they slide along it; §4.3
  "GameEntity ... bounded by the game bound"). The reward is the objective's instantaneous
  fitness (eq. 14) at the new positions.
- Observations are the normalised position mapped to [-1, 1]: `(2x/width - 1, 2y/height - 1)`.
  The thesis says "a normalized 2d vector of their position"; centring it on 0 makes the
  observation symmetric, and the bias node (SPEC §1) absorbs the offset any other choice needs.
  The bias is the network's own bias node, so observations are exactly 2 values.
- `respawn_brain(slot)`: rtNEAT's brain swap (§4.3 "NEATAgent", §2.9 step 6): the body stays where
  it is; the agent's age and lifetime fitness restart.

An agent's fitness is the mean of its instantaneous fitness over the ticks of its current life
(SPEC §7): a running sum, divided by its age in ticks (one fitness sample per tick lived).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

from rtneat.config import GameConfig, validate_world
from rtneat.errors import ConfigError
from rtneat.game.objectives import Circle, Objective, RectangleFrame, fraction_inside

OBSERVATION_SIZE = 2
ACTION_SIZE = 2


def spawn_cluster(
    rng: np.random.Generator, num_agents: int, centre: tuple[float, float], radius: float
) -> NDArray[np.float64]:
    """Positions drawn uniformly in a disc: the bottom-left spawn cluster of thesis §5.2."""
    r = radius * np.sqrt(rng.random(num_agents))
    theta = rng.uniform(0.0, 2.0 * np.pi, num_agents)
    return np.column_stack([centre[0] + r * np.cos(theta), centre[1] + r * np.sin(theta)])


def objective_from_config(game: GameConfig) -> Objective:
    """The objective a `[game]` config section describes (thesis §5.2 circle or fig. 18 frame)."""
    centre = (game.centre_x, game.centre_y)
    if game.objective == "circle":
        return Circle(centre, game.radius)
    try:
        return RectangleFrame(
            centre, game.frame_half_width, game.frame_half_height, game.frame_half_thickness
        )
    except ValueError as exc:
        raise ConfigError(f"game.frame_half_thickness: {exc}") from None


class World:
    """N agent bodies in a walled `width × height` world around one objective (thesis §4.3)."""

    def __init__(
        self,
        num_agents: int,
        objective: Objective | None = None,
        *,
        width: float = 800.0,
        height: float = 600.0,
        max_speed: float = 150.0,
        tick_rate: int = 60,
        spawn_centre: tuple[float, float] = (50.0, 50.0),
        spawn_radius: float = 40.0,
        dtype: DTypeLike = np.float64,
    ) -> None:
        if num_agents < 1:
            raise ValueError(f"a world needs at least one agent, got {num_agents}")
        if not (width > 0 and height > 0 and max_speed > 0 and tick_rate >= 1):
            raise ValueError("width, height and max_speed must be > 0 and tick_rate ≥ 1")
        self.num_agents = int(num_agents)
        self.objective: Objective = objective or Circle((460.0, 360.0), 100.0)
        self.size = np.array([width, height], dtype=np.float64)
        self.max_speed = float(max_speed)
        self.tick_rate = int(tick_rate)
        self.spawn_centre = (float(spawn_centre[0]), float(spawn_centre[1]))
        self.spawn_radius = float(spawn_radius)
        self.dtype = np.dtype(dtype)
        self.positions = np.zeros((num_agents, 2), dtype=self.dtype)
        self.velocities = np.zeros((num_agents, 2), dtype=self.dtype)
        self.ages = np.zeros(num_agents, dtype=np.int64)  # ticks since birth (or brain swap)
        self.fitness_sum = np.zeros(num_agents, dtype=np.float64)  # Σ instantaneous fitness
        self.last_reward = np.zeros(num_agents, dtype=np.float64)
        self.tick = 0
        self._is_reset = False

    @classmethod
    def from_config(cls, game: GameConfig, num_agents: int, **kwargs: Any) -> World:
        """A world for a `[game]` config section; positions outside the world name their key."""
        validate_world(game)
        return cls(
            num_agents,
            objective_from_config(game),
            width=game.width,
            height=game.height,
            max_speed=game.max_speed,
            tick_rate=game.tick_rate,
            spawn_centre=(game.spawn_x, game.spawn_y),
            spawn_radius=game.spawn_radius,
            **kwargs,
        )

    # -- time ---------------------------------------------------------------------------------

    @property
    def dt(self) -> float:
        """Simulated seconds per tick (1/60 in the thesis, §5.2)."""
        return 1.0 / self.tick_rate

    @property
    def simulated_time(self) -> float:
        """Simulated seconds since the last reset."""
        return self.tick / self.tick_rate

    @property
    def width(self) -> float:
        return float(self.size[0])

    @property
    def height(self) -> float:
        return float(self.size[1])

    # -- the agent-batched API ----------------------------------------------------------------

    def reset(self, *, seed: int | np.random.Generator) -> NDArray[np.float64]:
        """Spawn every body in the bottom-left cluster, zero ages and fitness; obs `[N, 2]`.

        An int seed builds `default_rng(seed)`; a Generator is used as given (one of the run's
        spawned streams). The objective stays where it is (a user may have moved it).
        """
        rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        spawned = spawn_cluster(rng, self.num_agents, self.spawn_centre, self.spawn_radius)
        self.positions[:] = np.clip(spawned, 0.0, self.size)
        self.velocities[:] = 0.0
        self.ages[:] = 0
        self.fitness_sum[:] = 0.0
        self.last_reward[:] = 0.0
        self.tick = 0
        self._is_reset = True
        return self.observe()

    def observe(self) -> NDArray[np.float64]:
        """Normalised positions in [-1, 1]: `2·pos/size − 1` (thesis §5.2 normalised position)."""
        return self.positions * (2.0 / self.size) - 1.0

    def step(
        self, actions: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], dict[str, Any]]:
        """One tick: velocity `tanh(actions)·max_speed`, move, slide on walls, reward (eq. 14)."""
        if not self._is_reset:
            raise RuntimeError("call reset(seed=...) before step()")
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_agents, ACTION_SIZE):
            raise ValueError(f"expected actions of shape ({self.num_agents}, 2), got {a.shape}")
        if not np.isfinite(a).all():
            bad = int(np.flatnonzero(~np.isfinite(a).all(axis=1))[0])
            raise ValueError(f"agent {bad}: non-finite action {a[bad].tolist()}")
        self.velocities[:] = np.tanh(a) * self.max_speed
        self._move()
        self.ages += 1
        self.tick += 1
        reward = self.objective.fitness(self.positions)
        self.fitness_sum += reward
        self.last_reward[:] = reward
        return self.observe(), reward, {"tick": self.tick}

    def _move(self) -> None:
        """Integrate one tick and keep bodies inside the walls, sliding along them."""
        self.positions += self.velocities * self.dt
        low, high = self.positions < 0.0, self.positions > self.size
        if low.any() or high.any():
            np.clip(self.positions, 0.0, self.size, out=self.positions)
            self.velocities[low & (self.velocities < 0)] = 0.0
            self.velocities[high & (self.velocities > 0)] = 0.0

    def respawn_brain(self, slot: int) -> None:
        """rtNEAT brain swap (thesis §2.9 step 6, §4.3): body stays, age and fitness restart."""
        if not 0 <= slot < self.num_agents:
            raise IndexError(f"slot {slot} is not an agent (0..{self.num_agents - 1})")
        self.ages[slot] = 0
        self.fitness_sum[slot] = 0.0

    # -- read-outs ----------------------------------------------------------------------------

    def lifetime_fitness(self) -> NDArray[np.float64]:
        """Each agent's fitness: mean instantaneous fitness over its current life (SPEC §7).

        An agent that has not lived a tick yet (just reset or brain-swapped) has fitness 0.
        """
        return self.fitness_sum / np.maximum(self.ages, 1)

    def inside(self) -> NDArray[np.bool_]:
        """Which agents are inside the objective now (blue in the thesis's figures)."""
        return self.objective.inside(self.positions)

    def fraction_inside(self) -> float:
        """Share of agents inside the objective now."""
        return fraction_inside(self.objective, self.positions)

    def __repr__(self) -> str:
        return (
            f"World({self.num_agents} agents, {self.width:g}×{self.height:g}, "
            f"tick {self.tick}, {self.objective!r})"
        )
