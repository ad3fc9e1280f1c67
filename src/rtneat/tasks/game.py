"""rtNEAT in the real-time game (thesis §4.3, §5.2, §6.2; SPEC §4, §7 Game).

`EvolvingGame` is the `GameSession` a viewer or a headless loop drives. One `step()` is one
simulation tick:

1. every agent's brain is evaluated on `world.observe()` in ONE batched call
   (`PopulationNetwork.activate`, SPEC §8), and `world.step(actions)` moves the bodies;
2. the world's lifetime fitness (mean of eq. 14 over each agent's life) is written into the rtNEAT
   core's `fitness`, and eq. 11's replacements run (`evolution.core.replace`, several per tick when
   n < 1): the removed agent's slot gets the child's brain from its row (`set_row`, O(genome)) and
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

import csv
import dataclasses
import io
import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from rtneat.config import Config
from rtneat.errors import ConfigError, FitnessError
from rtneat.evolution.core import replace_due, schedule, tick_ages
from rtneat.evolution.state import build_core, grow, pass_count
from rtneat.game.render import GifRecorder, hud_text, render_frame
from rtneat.game.session import SessionStats, world_stats
from rtneat.game.world import ACTION_SIZE, OBSERVATION_SIZE, World
from rtneat.genome.genome import Genome, first_hidden_id, initial_genome
from rtneat.genome.innovation import Registry, new_registry
from rtneat.genome.store import get_genome
from rtneat.io.jsonio import atomic_path, write_json, write_text
from rtneat.jit import Compiled, jit_enabled
from rtneat.network.population import PopulationNetwork

METRICS_FIELDS = (
    "tick",
    "reproductions",
    "mean_fitness",
    "best_fitness",
    "fraction_inside",
    "species",
)
CONVERGED_FRACTION = 0.9  # "≥ 90 % of the agents inside": the report's convergence criterion


def min_lifetime_ticks(config: Config) -> int:
    """m of eq. 11 in ticks: `population.min_lifetime` simulated seconds × the tick rate (§5.2)."""
    return round(config.population.min_lifetime * config.game.tick_rate)


def require_game(config: Config) -> None:
    """A clear error when a non-game experiment is given to the game."""
    if config.task.type != "game":
        raise ConfigError(
            f"task.type: {config.task.type!r} is not a game experiment "
            f'(a game config sets task.type = "game"; run this one with `rtneat run`)'
        )


@dataclass(frozen=True)
class GameStreams:
    """Independent random streams of one game run (DESIGN: evolution, world, rendering apart)."""

    init: np.random.Generator
    evolution: np.random.Generator
    schedule: np.random.Generator
    world: np.random.Generator

    @classmethod
    def from_seed(cls, seed: int) -> GameStreams:
        init, evolution, schedule, world = np.random.SeedSequence(seed).spawn(4)
        return cls(*(np.random.default_rng(s) for s in (init, evolution, schedule, world)))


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


def replacement_rate(size: int, ineligible_fraction: float, min_lifetime: int) -> Fraction:
    """Replacements per tick, |P|·I/m (the inverse of eq. 11's n = m/(|P|·I)), exact: n may be
    fractional, and summing floats drifts."""
    if min_lifetime <= 0:
        return Fraction(1)
    return Fraction(size) * Fraction(ineligible_fraction) / Fraction(min_lifetime)


def brain_dtype() -> np.dtype:
    """The game's brains: float32 on the compiled kernel (plain float32 arithmetic and
    `sigmoid32`, measured faster: bench/run.py), float64 on the numpy backend of RTNEAT_NO_JIT
    runs, whose float32 is no faster. A run is deterministic either way; a seed's run differs
    between the two."""
    return np.dtype(np.float32 if jit_enabled() else np.float64)


class EvolvingGame:
    """A `GameSession`: rtNEAT evolving every agent's brain while the world runs (§4.3, §5.2)."""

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
        streams = GameStreams.from_seed(self.seed)
        registry = new_registry(first_hidden_id(OBSERVATION_SIZE, ACTION_SIZE))
        initial = initial_genomes(self.config, self.num_agents, registry, streams.init)
        self.core = build_core(
            self.config,
            initial,
            registry,
            streams.evolution,
            streams.schedule,
            min_lifetime=self.min_lifetime,
        )
        self._passes = pass_count(self.core)
        self._rate = replacement_rate(
            self.num_agents, self.config.population.ineligible_fraction, self.min_lifetime
        )
        self._mode = self.config.network.mode
        self.brains = PopulationNetwork.from_genomes(initial, dtype=brain_dtype())
        self._world.reset(seed=streams.world)
        self.schedule_mutations = 0
        # Compiled calls typed once: through numba's dispatcher each would re-derive the
        # `Core`'s type (milliseconds); a tick makes three of them.
        self._tick_ages = Compiled(tick_ages)
        self._replace_due = Compiled(replace_due)
        self._schedule = Compiled(schedule)

    @property
    def reproductions(self) -> int:
        return int(self.core.agents.reproductions[0])

    @property
    def species(self) -> int:
        return int(self.core.species.count[0])

    def genome(self, slot: int) -> Genome:
        return get_genome(self.core.pop, slot, self._mode)

    def step(self) -> list[int]:
        """One tick: brains (one batched call), world, fitness, then eq. 11's replacements
        (several per tick when n < 1) and, after each, the schedule; the slots replaced."""
        world = self._world
        world.step(self.brains.activate(world.observe()))
        replaced = self._replace(self._judge())
        self._swap_brains(replaced)
        return replaced

    def stats(self) -> SessionStats:
        return world_stats(self._world, self.reproductions, self.species)

    # -- evolution in the world -------------------------------------------------------------

    def _judge(self) -> int:
        """The world's lifetime fitness into the core, ages a tick on; how many replacements
        eq. 11 makes due this tick."""
        agents = self.core.agents
        agents.fitness[:] = self._world.lifetime_fitness()
        check_fitness(agents.fitness)
        self._tick_ages(self.core)
        tick = int(agents.ticks[0])
        return math.floor(tick * self._rate) - math.floor((tick - 1) * self._rate)

    def _replace(self, due: int) -> list[int]:
        """`due` replacements of eq. 11 (the store grown first when a child might not fit);
        the slots given a child."""
        slots = np.full(due, -1, dtype=np.int64)
        done = 0
        while done < due:  # one compiled call, unless a store must grow between replacements
            done += self._replace_due(self.core, due - done, self._passes, slots[done:])
            if done < due:
                self.core = grow(self.core)
                for call in (self._tick_ages, self._replace_due, self._schedule):
                    call.retype()
        return [int(slot) for slot in slots if slot >= 0]

    def _swap_brains(self, replaced: list[int]) -> None:
        """Each child's brain into its slot, then after each the schedule."""
        for slot in replaced:
            self._swap_brain(slot)
            self._apply_schedule()

    def _swap_brain(self, slot: int) -> None:
        """rtNEAT step 6 (§2.9, §4.3): the child's network in the freed slot; the body stays.

        The core breeds slot i's genome into row i of its store, so the brain comes from there."""
        self.brains.set_row(slot, self.core.pop, slot)
        self._world.respawn_brain(slot)

    def _apply_schedule(self) -> None:
        """Schedule mutations after a replacement (SPEC §5): each changed brain is re-set and its
        life restarts, body in place, exactly as a brain swap (§2.9 step 6).

        Its lifetime fitness was earned by the old brain, so the new one is judged afresh, and its
        age restarts so that `protect_young` and the minimum lifetime protect it as a newborn:
        the lesson of §6.2.2 ("the minimum lifespan is crucial in protecting newborn agents").
        """
        if not self._passes:
            return
        changed = dict.fromkeys(self._schedule(self.core).tolist())
        for slot in changed:
            self._swap_brain(slot)
            self.core.agents.age[slot] = 0  # the loop's ages stay the world's
        self.schedule_mutations += len(changed)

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
        try:
            for _ in range(ticks):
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


def check_fitness(fitness: np.ndarray) -> None:
    """A clear error naming the first agent whose fitness is not a finite number ≥ 0."""
    bad = ~(np.isfinite(fitness) & (fitness >= 0.0))
    if bad.any():
        slot = int(np.flatnonzero(bad)[0])
        raise FitnessError(f"agent {slot}: fitness {fitness[slot]!r} is not a finite number ≥ 0")
