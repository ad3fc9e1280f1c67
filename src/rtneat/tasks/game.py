"""rtNEAT in the real-time game (thesis §4.3, §5.2, §6.2; SPEC §4, §7 Game).

`EvolvingGame` is the `GameSession` a viewer or a headless loop drives. One `step()` is one
simulation tick:

1. every agent's brain is evaluated on `world.observe()` in ONE batched call
   (`PopulationNetwork.activate`, SPEC §8), and `world.step(actions)` moves the bodies;
2. the world's lifetime fitness (mean of eq. 14 over each agent's life) is written into the
   real-time `Population`'s `fitness` (`tasks.realtime`), and its `tick()` runs eq. 11's
   replacements (several per tick when n < 1): the removed agent's slot gets the child's brain
   from its row (`set_row`, O(genome)) and `world.respawn_brain(slot)` restarts its age and
   fitness while the body stays where it is (§2.9 step 6, §4.3 "NEATAgent");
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

import csv
import dataclasses
import io
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from rtneat.config import Config
from rtneat.errors import ConfigError
from rtneat.game.render import GifRecorder, hud_text, render_frame
from rtneat.game.session import SessionStats, world_stats
from rtneat.game.world import ACTION_SIZE, OBSERVATION_SIZE, World
from rtneat.genome.genome import Genome, first_hidden_id, initial_genome
from rtneat.genome.innovation import Registry, new_registry
from rtneat.genome.store import get_genome
from rtneat.interrupts import interrupt_between_steps
from rtneat.io.jsonio import atomic_path, write_json, write_text
from rtneat.network.population import PopulationNetwork
from rtneat.tasks.realtime import Population, Streams, min_lifetime_ticks

METRICS_FIELDS = (
    "tick",
    "reproductions",
    "mean_fitness",
    "best_fitness",
    "fraction_inside",
    "species",
)
CONVERGED_FRACTION = 0.9  # "≥ 90 % of the agents inside": the report's convergence criterion


def require_game(config: Config) -> None:
    """A clear error when a non-game experiment is given to the game."""
    if config.task.type != "game":
        raise ConfigError(
            f"task.type: {config.task.type!r} is not a game experiment "
            f'(a game config sets task.type = "game"; run this one with `rtneat run`)'
        )


GameStreams = Streams  # the game's four streams: initial genomes, evolution, schedules, world


def initial_genomes(config: Config, size: int, registry: Registry,
                    rng: np.random.Generator) -> list[Genome]:  # fmt: skip
    """The game's NEAT genomes: 2 inputs + bias, 2 identity outputs (the world applies tanh).

    Hidden nodes take `network.activation` (sigmoid in the thesis). The outputs are identity
    because the world maps them through tanh to a signed velocity (§2.1, §5.2); a sigmoid output
    would only ever move agents up and to the right.
    """
    pop, net = config.population, config.network
    return [
        initial_genome(
            OBSERVATION_SIZE,
            ACTION_SIZE,
            registry,
            rng,
            connected=pop.initial_connections == "full",
            weight_dev=pop.initial_weight_dev,
            weight_distribution=pop.initial_weight_distribution,
            weight_bound=config.mutation.weight_bound,
            activation="identity",
            response=1.0,
            mode=net.mode,
        )
        for _ in range(size)
    ]


# The game's brains: plain float32 arithmetic and `sigmoid32`, measured faster than float64
# (bench/run.py), the same bits compiled or not.
BRAIN_DTYPE = np.dtype(np.float32)


class EvolvingGame:
    """A `GameSession`: rtNEAT evolving every agent's brain while the world runs (§4.3, §5.2).

    The evolution is a real-time `Population` (`tasks.realtime`); this class is its world."""

    def __init__(
        self,
        config: Config,
        *,
        seed: int,
        num_agents: int | None = None,
    ) -> None:
        require_game(config)
        self.config = config
        self.seed = seed
        self.num_agents = num_agents or config.population.size
        if self.num_agents < 2:
            raise ConfigError(f"population.size: {self.num_agents} agents; rtNEAT needs at least 2")
        self.min_lifetime = min_lifetime_ticks(config)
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
        streams = Streams.from_seed(self.seed)
        registry = new_registry(first_hidden_id(OBSERVATION_SIZE, ACTION_SIZE))
        initial = initial_genomes(self.config, self.num_agents, registry, streams.init)
        self.population = Population.from_genomes(
            self.config,
            self.seed,
            initial,
            registry,
            streams,
            min_lifetime=self.min_lifetime,
            dtype=BRAIN_DTYPE,
        )
        self._world.reset(seed=streams.world)

    @property
    def core(self) -> Any:
        return self.population.core

    @property
    def brains(self) -> PopulationNetwork:
        return self.population.brains

    @property
    def schedule_mutations(self) -> int:
        return self.population.schedule_mutations

    @property
    def reproductions(self) -> int:
        return self.population.reproductions

    @property
    def species(self) -> int:
        return self.population.species

    def genome(self, slot: int) -> Genome:
        """The genome in `slot` as the core's store holds it (its fitness: the last time it
        was a parent's, as the reference game's)."""
        return get_genome(self.core.pop, slot, self.config.network.mode)

    def step(self) -> list[int]:
        """One tick: brains (one batched call), world, fitness, then eq. 11's replacements
        (several per tick when n < 1) and, after each, the schedule; the slots replaced.

        Every brain that changed restarts its life with its body in place, as a brain swap
        does (§2.9 step 6, §4.3 "NEATAgent"): its lifetime fitness was earned by the old brain.
        Unprotected (`protect_young = false`), agents are mutated again before their new brain
        has lived 3.0 s: they "twitch" and never get judged (§6.2.2)."""
        world, population = self._world, self.population
        world.step(population.activate(world.observe()))
        population.fitness[:] = world.lifetime_fitness()
        changes = population.tick()
        for change in changes:
            world.respawn_brain(change.slot)
        return [change.slot for change in changes if change.reason == "replaced"]

    def stats(self) -> SessionStats:
        return world_stats(self._world, self.reproductions, self.species)

    def move_objective(self, x: float, y: float) -> None:
        """Put the objective's centre at `(x, y)` (the viewer's click; the NERO idea, SPEC §8)."""
        self._world.objective.move_to(x, y)


# -- headless runs ----------------------------------------------------------------------------


@dataclass(frozen=True)
class GameSummary:
    """What `summary.json` holds for one headless game run."""

    experiment: str
    seed: int
    agents: int
    ticks: int
    simulated_s: float
    reproductions: int
    fraction_inside: float
    first_tick_90: int | None
    ticks_per_s: float | None
    species: int
    best_fitness: float
    mean_fitness: float


def warm_up_game(config: Config) -> None:
    """Compile (or load) what a game of `config` calls: four agents ticked past their first
    replacements (the same types as any game of this config's modes)."""
    small = config.replace(
        population=dataclasses.replace(config.population, size=4, target_species=1),
    )
    game = EvolvingGame(small, seed=0)
    for _ in range(2 * min_lifetime_ticks(small) + 4):
        game.step()


def metrics_row(game: EvolvingGame) -> dict[str, Any]:
    stats = game.stats()
    return {
        "tick": stats.tick,
        "reproductions": stats.reproductions,
        "mean_fitness": stats.mean_fitness,
        "best_fitness": stats.best_fitness,
        "fraction_inside": stats.fraction_inside,
        "species": stats.species,
    }


def metrics_csv(rows: Sequence[dict[str, Any]]) -> str:
    """Metrics as CSV text; floats by repr so equal runs give byte-identical files."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(METRICS_FIELDS)
    for row in rows:
        writer.writerow([repr(v) if isinstance(v, float) else str(v) for v in row.values()])
    return buffer.getvalue()


class TickReporter(Protocol):
    """What a headless run reports progress to (the CLI's progress bar)."""

    def start(self, total: int) -> None: ...

    def update(self, tick: int, fraction_inside: float) -> None: ...

    def finish(self) -> None: ...


class SilentTickReporter:
    def start(self, total: int) -> None:
        pass

    def update(self, tick: int, fraction_inside: float) -> None:
        pass

    def finish(self) -> None:
        pass


@dataclass
class HeadlessRun:
    """A game advanced without a screen, recording a metrics row every simulated second."""

    game: EvolvingGame
    stop_at_90: bool = False
    gif: GifRecorder | None = None

    def __post_init__(self) -> None:
        self.rows: list[dict[str, Any]] = [metrics_row(self.game)]
        self.first_tick_90: int | None = None
        self.wall_s = 0.0

    def advance(self, ticks: int, reporter: TickReporter | None = None) -> None:
        """Run `ticks` ticks (fewer with `stop_at_90`, once ≥ 90 % of agents are inside)."""
        reporter = reporter or SilentTickReporter()
        game, world = self.game, self.game.world
        every = world.tick_rate
        reporter.start(ticks)
        started = time.perf_counter()
        with interrupt_between_steps() as interrupted:
            try:
                for _ in range(ticks):
                    if interrupted():  # Ctrl-C lands between ticks, never inside compiled code
                        raise KeyboardInterrupt
                    game.step()
                    if self.first_tick_90 is None and world.fraction_inside() >= CONVERGED_FRACTION:
                        self.first_tick_90 = world.tick
                    if world.tick % every == 0:
                        self.rows.append(metrics_row(game))
                        reporter.update(world.tick, self.rows[-1]["fraction_inside"])
                    if self.gif is not None:
                        self.gif.capture(world, hud=self.hud())
                    if self.stop_at_90 and self.first_tick_90 is not None:
                        break
            finally:
                self.wall_s += time.perf_counter() - started
                reporter.finish()

    def hud(self) -> str:
        return hud_text(self.game.world, self.game.reproductions, self.game.species)

    def summary(self) -> GameSummary:
        stats = self.game.stats()
        return GameSummary(
            experiment=self.game.config.experiment.name,
            seed=self.game.seed,
            agents=self.game.num_agents,
            ticks=stats.tick,
            simulated_s=stats.simulated_time,
            reproductions=stats.reproductions,
            fraction_inside=stats.fraction_inside,
            first_tick_90=self.first_tick_90,
            ticks_per_s=round(stats.tick / self.wall_s, 1) if self.wall_s > 0 else None,
            species=stats.species,
            best_fitness=stats.best_fitness,
            mean_fitness=stats.mean_fitness,
        )

    def write_outputs(self, out_dir: Path) -> GameSummary:
        """`config.toml`, `metrics.csv`, `summary.json` and `final.png` (the last frame)."""
        out_dir.mkdir(parents=True, exist_ok=True)
        config = self.game.config
        if self.game.num_agents != config.population.size:
            config = config.replace(
                population=dataclasses.replace(config.population, size=self.game.num_agents)
            )
        write_text(out_dir / "config.toml", config.to_toml())
        write_text(out_dir / "metrics.csv", metrics_csv(self.rows))
        with atomic_path(out_dir / "final.png") as png:
            render_frame(self.game.world, hud=self.hud()).save(png)
        summary = self.summary()
        write_json(out_dir / "summary.json", asdict(summary))
        return summary


def run_headless(
    config: Config,
    *,
    seed: int,
    ticks: int,
    out_dir: Path | None = None,
    num_agents: int | None = None,
    reporter: TickReporter | None = None,
    gif: GifRecorder | None = None,
    stop_at_90: bool = False,
) -> HeadlessRun:
    """Run a game experiment for `ticks` ticks without a screen; write its files to `out_dir`."""
    if ticks < 0:
        raise ConfigError(f"--ticks: {ticks} must be ≥ 0")
    run = HeadlessRun(EvolvingGame(config, seed=seed, num_agents=num_agents), stop_at_90, gif)
    try:
        run.advance(ticks, reporter)
    except KeyboardInterrupt:  # what was simulated is kept, as `rtneat run` keeps its work
        # (the metrics rows are whole; the summary and frame show the world as it stopped)
        _write(run, out_dir, gif)
        raise
    _write(run, out_dir, gif)
    return run


def _write(run: HeadlessRun, out_dir: Path | None, gif: GifRecorder | None) -> None:
    if gif is not None and gif.frames:
        gif.save()
    if out_dir is not None:
        run.write_outputs(out_dir)
