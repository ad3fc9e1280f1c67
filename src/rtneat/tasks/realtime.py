"""Real-time rtNEAT (thesis §2.9, eq. 11): a population whose world decides when fitness is known.

`Population` is what a caller's world drives, one tick at a time (the game's `EvolvingGame` is
one such world):

1. `activate(observations)` evaluates every agent's brain in ONE batched call
   (`PopulationNetwork`, `(size, inputs)` → `(size, outputs)`), and the world acts on it;
2. the world writes each agent's fitness into `fitness` (its natural score; the config's
   `task.fitness_transform` and the rules of `tasks.python` apply);
3. `tick()` ages every agent a tick and makes eq. 11's replacements due at this tick: one every
   n = m/(|P|·I) ticks, several per tick when n < 1, each removing the worst agent among those at
   least m ticks old. After each, the config's schedule mutates its rank ranges. `tick()` returns
   one `Replacement` per brain that changed, in order: the child's slot, then the slots its
   schedule pass mutated. Those brains are already swapped in, and their ages and fitness
   restart at 0 (a mutated brain is judged afresh, protected as a newborn: thesis §6.2.2); the
   world only restarts what it keeps about that agent (an episode, a lifetime mean).

Randomness: `SeedSequence(seed)` spawns independent streams for the initial genomes, evolution,
the schedules and the world (`Streams`): the world's stream is the caller's.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

from rtneat.compile_cache import compile_notice
from rtneat.config import MAX_TASK_WIDTH, Config, TaskConfig, config_from_dict, task_shape
from rtneat.errors import CheckpointError, ConfigError
from rtneat.evolution.core import replace_due, schedule, tick_ages
from rtneat.evolution.generation_state import fit_lineage, new_lineage, with_nursery
from rtneat.evolution.state import (
    build_core,
    core_to_dict,
    grow,
    load_core,
    model_state,
    pass_count,
    registry_state,
    with_model,
    with_registry,
)
from rtneat.genome.genome import Genome as EdgeGenome
from rtneat.genome.genome import first_hidden_id, initial_genome
from rtneat.genome.innovation import Registry, new_registry
from rtneat.genome.store import get_genome, put_genome
from rtneat.io.checkpoint import refused_as_corrupt, validate_saved_population
from rtneat.io.jsonio import (
    Genome,
    genome_from_dict,
    genome_to_dict,
    load_checkpoint,
    save_checkpoint,
)
from rtneat.jit import Compiled
from rtneat.network.population import PopulationNetwork
from rtneat.tasks.generational import breed_generation
from rtneat.tasks.python import check_scores
from rtneat.version import __version__

CHECKPOINT_KIND = "population"


@dataclass(frozen=True)
class Streams:
    """Independent random streams of one real-time run (DESIGN: evolution, world, rendering
    apart): the initial genomes, evolution, the schedules, and the world's."""

    init: np.random.Generator
    evolution: np.random.Generator
    schedule: np.random.Generator
    world: np.random.Generator

    @classmethod
    def from_seed(cls, seed: int) -> Streams:
        init, evolution, schedule, world = np.random.SeedSequence(seed).spawn(4)
        return cls(*(np.random.default_rng(s) for s in (init, evolution, schedule, world)))


@dataclass(frozen=True)
class Replacement:
    """A brain that changed at a tick: a child born into `slot` ("replaced"), or the agent in
    `slot` mutated by the schedule ("schedule"). The caller restarts that agent's episode."""

    slot: int
    reason: Literal["replaced", "schedule"]


def min_lifetime_ticks(config: Config) -> int:
    """m of eq. 11 in ticks: `population.min_lifetime` ticks; in the game, simulated seconds ×
    the tick rate (§5.2)."""
    rate = config.game.tick_rate if config.task.type == "game" else 1
    return round(config.population.min_lifetime * rate)


def replacement_rate(size: int, ineligible_fraction: float, min_lifetime: int) -> Fraction:
    """Replacements per tick, |P|·I/m (the inverse of eq. 11's n = m/(|P|·I)), exact: n may be
    fractional, and summing floats drifts."""
    if min_lifetime <= 0:
        return Fraction(1)
    return Fraction(size) * Fraction(ineligible_fraction) / Fraction(min_lifetime)


_PREPARED: set[tuple[str, ...]] = set()


def prepare_population(config: Config, dtype: DTypeLike = np.float64) -> None:
    """Compile (or load) what a `Population` of `config`'s modes calls, once a process: a tiny
    population ticked past its first replacements, its fitness set from Python as a world sets
    it. When it compiles, one line on stderr says so, and another how long it took."""
    key = (config.network.mode, config.schedule.kind, np.dtype(dtype).str, config.run.algorithm)
    if key in _PREPARED:
        return
    _PREPARED.add(key)
    small = config.replace(
        population=dataclasses.replace(
            config.population, size=4, target_species=1, min_lifetime=1.0
        ),
        task=TaskConfig(type="python", inputs=1, outputs=1),
        run=dataclasses.replace(config.run, algorithm="rtneat"),
    )
    with compile_notice(lambda line: print(line, file=sys.stderr, flush=True)):
        population = Population(small, seed=0, dtype=dtype)
        for _ in range(4):
            population.activate(np.zeros((4, 1)))
            population.fitness[:] = 0.5
            population.tick()
        if config.run.algorithm == "neat":  # a generation of the same kind of core
            core = with_nursery(population.core)
            breed_generation(core, new_lineage(config, core), pass_count(core))


class Population:
    """rtNEAT in real time over NEAT networks; see the module docstring for one tick.

    `inputs` and `outputs` default to the config's task (a python task's counts, a truth
    table's widths); `dtype` is the brains' float type.
    """

    def __init__(
        self,
        config: Config,
        *,
        seed: int = 0,
        inputs: int | None = None,
        outputs: int | None = None,
        dtype: DTypeLike = np.float64,
    ) -> None:
        if config.task.type not in ("python", "truth_table", "gymnasium"):
            raise ConfigError(
                f"task.type: {config.task.type!r}; rtneat.Population evolves networks for your "
                'own world: use task.type = "python" with task.inputs and task.outputs (the '
                "game runs with `rtneat game`)"
            )
        if config.run.algorithm != "rtneat":
            raise ConfigError(
                f"run.algorithm: {config.run.algorithm!r}; rtneat.Population replaces one brain at "
                "a time as ticks pass (rtNEAT): use run.algorithm = 'rtneat' (generations run "
                "through rtneat.evolve, rtneat.run and `rtneat run`)"
            )
        if config.task.type == "gymnasium" and (inputs is None or outputs is None):
            raise ConfigError(
                f"task.type: 'gymnasium' ({config.task.env_id}): the env's spaces give the "
                "networks' shape, and rtneat.Population makes no env: pass inputs= and outputs= "
                "(or run the env with `rtneat run`)"
            )
        shape = task_shape(config.task)
        k = shape[0] if inputs is None else inputs
        m = shape[1] if outputs is None else outputs
        for key, count in (("inputs", k), ("outputs", m)):
            if (
                isinstance(count, bool)
                or not isinstance(count, int | np.integer)
                or not (1 <= count <= MAX_TASK_WIDTH)
            ):
                raise ConfigError(
                    f"{key}: {count!r} is not a count of network {key} in [1, {MAX_TASK_WIDTH}]"
                )
        k, m = int(k), int(m)
        streams = Streams.from_seed(seed)
        registry = new_registry(first_hidden_id(k, m))
        pop, net = config.population, config.network
        genomes = [
            initial_genome(
                k,
                m,
                registry,
                streams.init,
                connected=pop.initial_connections == "full",
                weight_dev=pop.initial_weight_dev,
                activation=net.activation,
                response=net.response,
                mode=net.mode,
            )
            for _ in range(pop.size)
        ]
        self._setup(config, seed, genomes, registry, streams, min_lifetime_ticks(config), dtype)

    @classmethod
    def from_genomes(cls, config: Config, seed: int, genomes: list[EdgeGenome], registry: Registry,
                     streams: Streams, *, min_lifetime: int, dtype: DTypeLike) -> Population:  # fmt: skip
        """A population of `genomes` (a world's own initial brains, as the game's)."""
        population = cls.__new__(cls)
        population._setup(config, seed, genomes, registry, streams, min_lifetime, dtype)
        return population

    def _setup(self, config: Config, seed: int, genomes: list[EdgeGenome], registry: Registry,
               streams: Streams, min_lifetime: int, dtype: DTypeLike) -> None:  # fmt: skip
        if len(genomes) < 2:
            raise ConfigError(f"population.size: {len(genomes)} agents; rtNEAT needs at least 2")
        prepare_population(config, dtype)
        self.config = config
        self.seed = seed
        self.streams = streams
        self.min_lifetime = min_lifetime
        self.core: Any = build_core(
            config, genomes, registry, streams.evolution, streams.schedule,
            min_lifetime=min_lifetime,
        )  # fmt: skip
        self._passes = pass_count(self.core)
        self._rate = replacement_rate(
            len(genomes), config.population.ineligible_fraction, min_lifetime
        )
        self._mode = config.network.mode
        self.brains = PopulationNetwork.from_genomes(genomes, dtype=dtype)
        self.fitness: NDArray[np.float64] = np.zeros(len(genomes))
        self.schedule_mutations = 0
        # Compiled calls typed once: through numba's dispatcher each would re-derive the
        # `Core`'s type (milliseconds); a tick makes three of them.
        self._tick_ages = Compiled(tick_ages)
        self._replace_due = Compiled(replace_due)
        self._schedule = Compiled(schedule)
        # Generational NEAT (`run.algorithm = "neat"`, the game's): every m ticks the whole
        # population is replaced at once (`_generation`), the contrast rtNEAT was made for.
        self.generational = config.run.algorithm == "neat"
        if self.generational:
            self.core = with_nursery(self.core)
            self.lineage = new_lineage(config, self.core)
            self._breed_generation = Compiled(breed_generation)

    # -- what a world uses ------------------------------------------------------------------

    @property
    def size(self) -> int:
        return int(self.fitness.shape[0])

    @property
    def inputs(self) -> int:
        return self.brains.num_inputs

    @property
    def outputs(self) -> int:
        return self.brains.num_outputs

    @property
    def reproductions(self) -> int:
        return int(self.core.agents.reproductions[0])

    @property
    def ticks(self) -> int:
        return int(self.core.agents.ticks[0])

    @property
    def species(self) -> int:
        return int(self.core.species.count[0])

    def activate(self, observations: ArrayLike) -> NDArray[np.floating]:
        """Every agent's brain on its observation: `(size, inputs)` → `(size, outputs)`."""
        return self.brains.activate(np.asarray(observations))

    def tick(self) -> list[Replacement]:
        """One tick: the fitness written so far judged, every agent a tick older, eq. 11's
        replacements due now (and after each, the schedule); the brains that changed."""
        due = self._judge()
        if self.generational:
            return self._generation()
        return self._swap_brains(self._replace(due))

    def _generation(self) -> list[Replacement]:
        """Generational NEAT: at every m-th tick (m = `min_lifetime` ticks, at least 1) the whole
        population is replaced by its offspring at once (`evolution.generation`), judged on the
        fitness written so far; then the schedule once. Every agent changes."""
        if self.ticks % max(1, self.min_lifetime):
            return []
        while not self._breed_generation(self.core, self.lineage, self._passes):
            self._grow()
        self.core.agents.ticks[0] -= self.size  # (a generation counts |P| ticks: here it is one)
        return self._swap_brains(list(range(self.size)), schedule_each=False)

    def genome(self, slot: int) -> Genome:
        """The genome of the agent in `slot` (a copy: changing it changes nothing here), its
        `fitness` the raw fitness the last tick judged it by."""
        if not 0 <= slot < self.size:
            raise IndexError(f"slot {slot} is not in 0..{self.size - 1}")
        genome = Genome.of(get_genome(self.core.pop, slot, self._mode))
        genome.fitness = float(self.core.agents.fitness[slot])
        return genome

    def best(self) -> Genome:
        """The genome of the agent with the highest raw fitness at the last tick (ties: the
        lower slot)."""
        return self.genome(int(np.argmax(self.core.agents.fitness)))

    # -- the loop ---------------------------------------------------------------------------

    def _judge(self) -> int:
        """The fitness written so far judged, every agent a tick older: the replacements eq. 11
        makes due at this tick."""
        agents = self.core.agents
        agents.fitness[:] = check_scores(self.config.task, self.fitness)
        self._tick_ages(self.core)
        tick = int(agents.ticks[0])
        return math.floor(tick * self._rate) - math.floor((tick - 1) * self._rate)

    def _swap_brains(self, replaced: list[int], *, schedule_each: bool = True) -> list[Replacement]:
        """The children's brains swapped in, each followed by its schedule's (a generation's:
        the schedule once, after all); every changed agent's fitness restarts at 0."""
        changes: list[Replacement] = []
        for slot in replaced:
            self.brains.set_row(slot, self.core.pop, slot)
            changes.append(Replacement(slot, "replaced"))
            if schedule_each:
                changes += self._apply_schedule()
        if not schedule_each:
            changes += self._apply_schedule()
        for change in changes:
            self.fitness[change.slot] = 0.0
        return changes

    def _replace(self, due: int) -> list[int]:
        """`due` replacements of eq. 11 (the store grown first when a child might not fit);
        the slots given a child."""
        slots = np.full(due, -1, dtype=np.int64)
        done = 0
        while done < due:  # one compiled call, unless a store must grow between replacements
            done += self._replace_due(self.core, due - done, self._passes, slots[done:])
            if done < due:
                self._grow()
        return [int(slot) for slot in slots if slot >= 0]

    def _grow(self) -> None:
        """The stores grown (a child might not fit), the lineage fitted to them, and every
        compiled call typed again."""
        self.core = grow(self.core)
        calls = [self._tick_ages, self._replace_due, self._schedule]
        if self.generational:
            self.lineage = fit_lineage(self.lineage, self.core)
            calls.append(self._breed_generation)
        for call in calls:
            call.retype()

    def _apply_schedule(self) -> list[Replacement]:
        """Schedule mutations after a replacement (SPEC §5): each changed brain is re-set and
        its age restarts, so `protect_young` and the minimum lifetime protect it as a newborn
        (§6.2.2: "the minimum lifespan is crucial in protecting newborn agents")."""
        if not self._passes:
            return []
        changed = dict.fromkeys(self._schedule(self.core).tolist())
        for slot in changed:
            self.brains.set_row(slot, self.core.pop, slot)
            self.core.agents.age[slot] = 0
        self.schedule_mutations += len(changed)
        return [Replacement(slot, "schedule") for slot in changed]

    # -- saving -----------------------------------------------------------------------------

    def save(self, path: str | Path) -> None:
        """Everything needed to continue bit for bit (`Population.load`), as a checkpoint."""
        save_checkpoint(Path(path), self.state())

    def state(self) -> dict[str, Any]:
        """What `save` writes, as JSON-ready data (to embed in a larger checkpoint)."""
        core = self.core
        return {
            "kind": CHECKPOINT_KIND,
            "rtneat_version": __version__,
            "config": self.config.to_dict(),
            "seed": self.seed,
            "inputs": self.inputs,
            "outputs": self.outputs,
            "dtype": str(self.brains.dtype),
            "min_lifetime": self.min_lifetime,
            "registry": registry_state(core),
            "population": core_to_dict(core, self._encode),
            "schedule_rng": core.schedule_rng.bit_generator.state,
            "schedule": model_state(core),
            "fitness": self.fitness.tolist(),
            "schedule_mutations": self.schedule_mutations,
            "network_state": self._network_state(),
        }

    def _network_state(self) -> list[list[list[float]]] | None:
        """Every recurrent brain's cells (`PopulationNetwork.slot_state`): a recurrent network's
        next step reads the last one. None for feed-forward brains, which keep no state."""
        if self._mode != "recurrent":
            return None
        return [self.brains.slot_state(slot).tolist() for slot in range(self.size)]

    @classmethod
    def load(cls, path: str | Path) -> Population:
        """A population saved by `save`, continuing exactly where it stopped."""
        where = Path(path)
        return cls.from_state(load_checkpoint(where), where)

    @classmethod
    def from_state(cls, data: dict[str, Any], where: str | Path = "population", *,
                   fresh_brains: bool = False) -> Population:  # fmt: skip
        """The population `state()` gave (`where` names its file in errors), checked whole
        first: an inconsistent state is refused with one CheckpointError line. `fresh_brains`
        starts every recurrent brain's state at zero instead (a world whose episodes restart)."""
        if not isinstance(data, dict) or data.get("kind") != CHECKPOINT_KIND:
            raise CheckpointError(
                f"{where}: a run's checkpoint, not a saved Population (continue it with "
                "`rtneat resume`)"
            )
        try:
            validate_saved_population(data, network_state=not fresh_brains)
        except CheckpointError as exc:
            raise CheckpointError(f"{where}: {exc}") from None
        with refused_as_corrupt(where):
            config = config_from_dict(data["config"])
            population = cls.from_genomes(
                config,
                int(data["seed"]),
                [genome_from_dict(g) for g in data["population"]["genomes"]],
                new_registry(first_hidden_id(int(data["inputs"]), int(data["outputs"]))),
                Streams.from_seed(int(data["seed"])),
                min_lifetime=int(data["min_lifetime"]),
                dtype=np.dtype(data["dtype"]),
            )
            if (population.inputs, population.outputs) != (data["inputs"], data["outputs"]):
                raise ValueError(
                    f"genomes of {population.inputs} inputs and {population.outputs} outputs, "
                    f"saved as {data['inputs']} and {data['outputs']}"
                )
            core = with_registry(population.core, data["registry"])
            core = load_core(core, data["population"], population._put)
            core = with_model(core, data["schedule"])
            core.schedule_rng.bit_generator.state = data["schedule_rng"]
            population.core = core
            population.fitness[:] = np.array(data["fitness"], dtype=np.float64)
            population.schedule_mutations = int(data["schedule_mutations"])
            cells_of = [] if fresh_brains else data["network_state"] or []
            if cells_of and data.get("network_backend") is not None:
                raise CheckpointError(
                    f"{where}: its recurrent brains' cells are in the order of an older rtneat "
                    "(it names a network backend): resume it with that version"
                )
            for slot, cells in enumerate(cells_of):
                population.brains.set_slot_state(slot, np.array(cells, dtype=np.float64))
        return population

    def _encode(self, store: Any, row: int) -> dict[str, Any]:
        return genome_to_dict(get_genome(store, row, self._mode))

    def _put(self, store: Any, row: int, data: dict[str, Any]) -> Any:
        return put_genome(store, row, genome_from_dict(data))
