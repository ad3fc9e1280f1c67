"""The reference game: rtNEAT over `Genome` dicts in the real-time game (the oracle of
`rtneat.tasks.game`; thesis §4.3, §5.2, §6.2).

`EvolvingGame` is the `GameSession` a viewer or a headless loop drives. One `step()` is one
simulation tick:

1. every agent's brain is evaluated on `world.observe()` in ONE batched call
   (`PopulationNetwork.activate`, SPEC §8), and `world.step(actions)` moves the bodies;
2. the world's lifetime fitness (mean of eq. 14 over each agent's life) is written into the rtNEAT
   loop's `fitness`, and `RtNeat.tick()` performs eq. 11's replacements (several per tick when
   n < 1): the removed agent's slot gets the child's brain (`set_genome`, O(genome)) and
   `world.respawn_brain(slot)` restarts its age and fitness while the body stays where it is
   (§2.9 step 6, §4.3 "NEATAgent");
3. after each replacement the schedule hooks (SPEC §5) mutate rank ranges; each slot they change
   gets its new brain and, like a brain swap, restarts its age and lifetime fitness with the body
   in place. Unprotected (`protect_young = false`), agents are mutated again before their new
   brain has lived 3.0 s: they "twitch" and never get judged (§6.2.2).

The loop's ages and the world's ages count the same ticks (both start at 0, both advance once a
tick, both restart at a replacement), so `min_lifetime` means 3.0 simulated seconds in both.

Randomness: `SeedSequence(seed)` spawns independent streams for the initial genomes, evolution,
the schedules and the world's spawn cluster. Rendering draws no random numbers, so recording a
GIF or opening a window never changes a run: the same seed gives the same metrics.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from reference.innovation import InnovationRegistry
from reference.neat import NEATMutator
from reference.protocol import NeatOps
from reference.rtneat import Replacement, ReplacementHook, RtNeat
from reference.schedules import make_schedule
from rtneat.config import Config
from rtneat.errors import ConfigError
from rtneat.game.session import SessionStats, world_stats
from rtneat.game.world import ACTION_SIZE, OBSERVATION_SIZE, World
from rtneat.genome.genome import Genome, first_hidden_id, initial_genome
from rtneat.network.population import PopulationNetwork
from rtneat.tasks.game import GameStreams, min_lifetime_ticks, require_game

HookFactory = Callable[[Config, InnovationRegistry], Sequence[ReplacementHook]]

METRICS_FIELDS = (
    "tick",
    "reproductions",
    "mean_fitness",
    "best_fitness",
    "fraction_inside",
    "species",
)
CONVERGED_FRACTION = 0.9  # "≥ 90 % of the agents inside": the report's convergence criterion


class GameGenomes:
    """The game's NEAT genomes: 2 inputs + bias, 2 identity outputs (the world applies tanh).

    Hidden nodes take `network.activation` (sigmoid in the thesis). The outputs are identity
    because the world maps them through tanh to a signed velocity (§2.1, §5.2); a sigmoid output
    would only ever move agents up and to the right.
    """

    def __init__(self, config: Config) -> None:
        self.config = config
        net = config.network
        self.registry = InnovationRegistry(next_node=first_hidden_id(OBSERVATION_SIZE, ACTION_SIZE))
        self.mutator = NEATMutator(config.mutation, self.registry, net.activation, net.response)
        self.ops = NeatOps(config.speciation, self.mutator, config.mutation.weight_blend_factor)

    def initial(self, size: int, rng: np.random.Generator) -> list[Genome]:
        pop, net = self.config.population, self.config.network
        return [
            initial_genome(
                OBSERVATION_SIZE,
                ACTION_SIZE,
                self.registry,
                rng,
                connected=pop.initial_connections == "full",
                weight_dev=pop.initial_weight_dev,
                weight_distribution=pop.initial_weight_distribution,
                weight_bound=self.config.mutation.weight_bound,
                activation="identity",
                response=1.0,
                mode=net.mode,
            )
            for _ in range(size)
        ]


def schedule_hooks(config: Config, registry: InnovationRegistry) -> list[ReplacementHook]:
    """The mutation schedule `config.schedule` asks for (SPEC §5), sharing the run's registry.

    `protect_young` reads the loop's ages, which are the world's, so agents younger than 3.0
    simulated seconds (newborn or freshly mutated) are spared unless it is switched off (§6.2.2).
    """
    schedule = make_schedule(config, registry)
    return [] if schedule is None else [schedule]


# The game's brains: plain float32 arithmetic and `sigmoid32`, measured faster than float64
# (bench/run.py), the same bits compiled or not.
BRAIN_DTYPE = np.dtype(np.float32)


class EvolvingGame:
    """A `GameSession`: rtNEAT evolving every agent's brain while the world runs (§4.3, §5.2)."""

    def __init__(
        self,
        config: Config,
        *,
        seed: int,
        num_agents: int | None = None,
        hooks: HookFactory = schedule_hooks,
    ) -> None:
        require_game(config)
        self.config = config
        self.seed = seed
        self.num_agents = num_agents or config.population.size
        if self.num_agents < 2:
            raise ConfigError(f"population.size: {self.num_agents} agents; rtNEAT needs at least 2")
        self.min_lifetime = min_lifetime_ticks(config)
        self._hook_factory = hooks
        self._world = World.from_config(config.game, self.num_agents)
        self.restart()

    # -- the GameSession protocol -----------------------------------------------------------

    @property
    def world(self) -> World:
        return self._world

    def restart(self) -> None:
        """Start over from the seed: new genomes, bodies back in the spawn cluster.

        The objective stays where it is (a user may have moved it with the mouse).
        """
        streams = GameStreams.from_seed(self.seed)
        self.genomes = GameGenomes(self.config)
        initial = self.genomes.initial(self.num_agents, streams.init)
        self.loop: RtNeat[Genome] = RtNeat(
            initial,
            self.genomes.ops,
            self.config.population,
            self.config.speciation,
            streams.evolution,
            min_lifetime=self.min_lifetime,
        )
        self.hooks = list(self._hook_factory(self.config, self.genomes.registry))
        self.schedule_rng = streams.schedule
        self.brains = PopulationNetwork.from_genomes(initial, dtype=BRAIN_DTYPE)
        self._world.reset(seed=streams.world)
        self.schedule_mutations = 0

    def step(self) -> list[Replacement]:
        """One tick: brains (one batched call), world, fitness, replacements, schedules."""
        world = self._world
        world.step(self.brains.activate(world.observe()))
        self.loop.fitness[:] = world.lifetime_fitness()
        self.loop.check_fitness()
        replacements = self.loop.tick()
        for replacement in replacements:
            self._swap_brain(replacement.slot)
            self._apply_hooks()
        return replacements

    def stats(self) -> SessionStats:
        return world_stats(self._world, self.loop.reproductions, len(self.loop.speciation.species))

    # -- evolution in the world -------------------------------------------------------------

    def _swap_brain(self, slot: int) -> None:
        """rtNEAT step 6 (§2.9, §4.3): the child's network in the freed slot; the body stays."""
        self.brains.set_genome(slot, self.loop.genomes[slot])
        self._world.respawn_brain(slot)

    def _apply_hooks(self) -> None:
        """Schedule mutations after a replacement (SPEC §5): each changed brain is re-set and its
        life restarts, body in place, exactly as a brain swap (§2.9 step 6).

        Its lifetime fitness was earned by the old brain, so the new one is judged afresh, and its
        age restarts so that `protect_young` and the minimum lifetime protect it as a newborn:
        the lesson of §6.2.2 ("the minimum lifespan is crucial in protecting newborn agents").
        """
        for hook in self.hooks:
            changed = dict.fromkeys(hook(self.loop, self.schedule_rng))
            for slot in changed:
                self.brains.set_genome(slot, self.loop.genomes[slot])
                self._world.respawn_brain(slot)
                self.loop.age[slot] = 0  # the loop's ages stay the world's
            self.schedule_mutations += len(changed)

    def move_objective(self, x: float, y: float) -> None:
        """Put the objective's centre at `(x, y)` (the viewer's click; the NERO idea, SPEC §8)."""
        self._world.objective.move_to(x, y)
