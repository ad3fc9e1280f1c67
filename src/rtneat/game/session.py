"""What a viewer drives: a game session protocol, and a session of fixed random brains.

A viewer (or a headless runner, or a GIF recorder loop) owns no evolution logic; it calls
`session.step()` once per simulation tick, `session.restart()` on request, reads `session.world`
to draw and `session.stats()` for the HUD. The rtNEAT game session (evolution/experiments) fills in
`step()` as: evaluate every agent's brain on `world.observe()`, `world.step(actions)`, hand
`world.lifetime_fitness()` and `world.ages` to the rtNEAT loop, and on a replacement put the
child's network in the freed slot and call `world.respawn_brain(slot)` (thesis §2.9 step 6, §4.3).

`RandomBrainSession` does the same with a few fixed random networks and random brain swaps, so the
game, the renderer and the viewer can be developed and tested without the evolution loop.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from rtneat.config import GameConfig
from rtneat.game.world import ACTION_SIZE, OBSERVATION_SIZE, World
from rtneat.genome import initial_genome, new_registry
from rtneat.network import Network


@dataclass(frozen=True)
class SessionStats:
    """What the HUD shows; `species` and `reproductions` come from the evolution loop."""

    tick: int
    simulated_time: float
    reproductions: int
    species: int
    fraction_inside: float
    best_fitness: float
    mean_fitness: float


@runtime_checkable
class GameSession(Protocol):
    """A running game: one `step()` is one simulation tick (brains, world, evolution)."""

    @property
    def world(self) -> World:
        """The world being simulated (the viewer draws it and moves its objective)."""
        ...

    def step(self) -> object:
        """Advance one tick: evaluate brains, `world.step`, then one rtNEAT `tick()`/`replace()`.

        What it returns (EvolvingGame: the tick's replacements) is the session's own; drivers ignore it.
        """
        ...

    def restart(self) -> None:
        """Start over from the session's seed (new population, bodies back in the spawn cluster)."""
        ...

    def stats(self) -> SessionStats:
        """Counters for the HUD, cheap enough to call every frame."""
        ...


def world_stats(world: World, reproductions: int = 0, species: int = 0) -> SessionStats:
    """`SessionStats` from a world's arrays plus the evolution loop's two counters."""
    fitness = world.lifetime_fitness()
    return SessionStats(
        tick=world.tick,
        simulated_time=world.simulated_time,
        reproductions=reproductions,
        species=species,
        fraction_inside=world.fraction_inside(),
        best_fitness=float(fitness.max()),
        mean_fitness=float(fitness.mean()),
    )


def evaluate_shared(
    networks: Sequence[Network], brain_of: NDArray[np.intp], observations: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Actions `[N, 2]` when agent `i` runs `networks[brain_of[i]]`: one batch per network used."""
    actions = np.zeros((len(observations), ACTION_SIZE))
    for brain in np.unique(brain_of):
        rows = np.flatnonzero(brain_of == brain)
        actions[rows] = networks[brain].activate(observations[rows])
    return actions


def evaluate_per_agent(
    networks: Sequence[Network], observations: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Actions `[N, 2]` with one network per agent, a Python loop (small N; the batched
    whole-population evaluator of SPEC §8 replaces it)."""
    return np.vstack([net.activate(observations[i : i + 1]) for i, net in enumerate(networks)])


def random_game_networks(
    count: int, rng: np.random.Generator, weight_dev: float = 1.5
) -> list[Network]:
    """`count` fully connected 2-input (+ bias), 2-output random networks for the game.

    Outputs use the identity activation: the world applies the tanh itself (thesis §2.1, §5.2),
    and a sigmoid output would only ever move agents up and to the right.
    """
    registry = new_registry(OBSERVATION_SIZE + 1 + ACTION_SIZE)
    genomes = [
        initial_genome(
            OBSERVATION_SIZE,
            ACTION_SIZE,
            registry,
            rng,
            connected=True,
            weight_dev=weight_dev,
            activation="identity",
        )
        for _ in range(count)
    ]
    return [Network.from_genome(g) for g in genomes]


class RandomBrainSession:
    """A `GameSession` of fixed random networks; every `swap_every` ticks one random agent gets
    another random brain through `world.respawn_brain` (a stand-in for a replacement)."""

    def __init__(
        self,
        num_agents: int,
        *,
        seed: int,
        num_brains: int = 8,
        swap_every: int = 0,
        weight_dev: float = 1.5,
        game: GameConfig | None = None,
    ) -> None:
        self.seed = seed
        self.weight_dev = weight_dev
        self.num_brains = num_brains
        self.swap_every = swap_every
        self._world = World.from_config(game or GameConfig(), num_agents)
        self.restart()

    @property
    def world(self) -> World:
        return self._world

    def restart(self) -> None:
        """Same seed, same run: brains, spawn and swaps replay exactly (the objective stays)."""
        brains_rng, world_rng, self._swap_rng = (
            np.random.default_rng(s) for s in np.random.SeedSequence(self.seed).spawn(3)
        )
        self.networks = random_game_networks(self.num_brains, brains_rng, self.weight_dev)
        self.brain_of = brains_rng.integers(self.num_brains, size=self._world.num_agents)
        self._world.reset(seed=world_rng)
        self.reproductions = 0

    def step(self) -> None:
        world = self._world
        world.step(evaluate_shared(self.networks, self.brain_of, world.observe()))
        if self.swap_every and world.tick % self.swap_every == 0:
            slot = int(self._swap_rng.integers(world.num_agents))
            self.brain_of[slot] = self._swap_rng.integers(self.num_brains)
            world.respawn_brain(slot)
            self.reproductions += 1

    def stats(self) -> SessionStats:
        species = len(np.unique(self.brain_of))  # distinct brains stand in for species
        return world_stats(self._world, self.reproductions, species)
