"""A population's `Core` from a config and genomes, its growth, and its JSON form.

This is the edge of the compiled core: `build_core` puts `Genome` objects into rows once, the
core then works on rows only, and `core_to_dict` / `load_core` give checkpoints. Capacity is
reserved ahead by `grow`, which the drivers call whenever `has_room` says a replacement might
not fit; every bound it uses is a named growth constant of an operator.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from rtneat.config import Config
from rtneat.evolution.core import (
    EDA_PASS,
    MAX_PASSES,
    NEAT_PASS,
    NO_PASS,
    Agents,
    Core,
    LoopParams,
    SchedulePasses,
    new_bounds,
    speciate_all,
)
from rtneat.evolution.schedules import range_positions, rank_cut, worst_positions
from rtneat.evolution.speciation import SpeciesState
from rtneat.evolution.species_order import new_order, widen_order
from rtneat.evolution.vector_agents import Jump, VectorCore, new_vector_store
from rtneat.genome.genome import Genome
from rtneat.genome.innovation import Registry, registry_from_dict, registry_to_dict
from rtneat.genome.store import (
    ACTIVATION_CODES,
    get_genome,
    new_store,
    put_genome,
    reserve,
)
from rtneat.mutation.eda import grow_model, model_from_dict, model_to_dict, new_model
from rtneat.mutation.neat import MAX_NEW_GENES, MAX_NEW_NODES, MutationParams, mutation_params


def loop_params(config: Config, size: int, min_lifetime: float) -> LoopParams:
    s, p = config.speciation, config.population
    return LoopParams(
        float(min_lifetime),
        float(p.survival_threshold),
        float(p.crossover_prob),
        float(s.c1),
        float(s.c2),
        float(s.c3),
        float(s.threshold_floor),
        float(s.threshold_step),
        float(p.target_species),
        int(s.every(s.threshold_every, size)),
        int(s.every(s.respeciate_every, size)),
        float(config.mutation.weight_blend_factor),
        config.network.mode == "recurrent",
    )


def offspring_mutation(config: Config) -> MutationParams:
    """The child's mutator (`[mutation]`, thesis table 2)."""
    return _mutation(config, config.mutation)


def _mutation(config: Config, section: Any) -> MutationParams:
    net = config.network
    code = ACTIVATION_CODES[net.activation]
    return mutation_params(section, code, net.response, net.mode == "recurrent")


def schedule_passes(config: Config, size: int) -> SchedulePasses:
    """The schedule `config.schedule` asks for (SPEC §5) as rank positions and mutators:
    explore mutates the worst x, exploit the range [a, b] from the top, combined both (exploit
    first), eda the range with the EDA mutator, its model from the top `model_fraction`."""
    s = config.schedule
    a, b = s.exploit_range
    exploit = range_positions(size, a, b)
    explore = worst_positions(size, s.explore_fraction)
    by_kind: dict[str, list[tuple[int, range, Any]]] = {
        "none": [],
        "explore": [(NEAT_PASS, explore, config.explore_mutation)],
        "exploit": [(NEAT_PASS, exploit, config.exploit_mutation)],
        "combined": [
            (NEAT_PASS, exploit, config.exploit_mutation),
            (NEAT_PASS, explore, config.explore_mutation),
        ],
        "eda": [(EDA_PASS, exploit, config.mutation)],
    }
    passes = by_kind[s.kind]
    kind = np.full(MAX_PASSES, NO_PASS, dtype=np.int64)
    start = np.zeros(MAX_PASSES, dtype=np.int64)
    stop = np.zeros(MAX_PASSES, dtype=np.int64)
    mutation = [offspring_mutation(config)] * MAX_PASSES
    for p, (k, positions, section) in enumerate(passes):
        kind[p], start[p], stop[p] = k, positions.start, positions.stop
        mutation[p] = _mutation(config, section)
    return SchedulePasses(
        kind,
        start,
        stop,
        (mutation[0], mutation[1]),
        np.full(MAX_PASSES, float(config.eda.power)),
        np.full(MAX_PASSES, bool(config.eda.structure)),
        np.full(MAX_PASSES, float(config.eda.gate)),
        bool(s.protect_young),
        max(1, rank_cut(config.eda.model_fraction, size)) if s.kind == "eda" else 0,
        bool(config.eda.reset),
    )


def build_core(
    config: Config,
    genomes: Sequence[Genome],
    registry: Registry,
    rng: np.random.Generator,
    schedule_rng: np.random.Generator,
    *,
    min_lifetime: float,
) -> Core:
    """A population of `genomes` (fitness 0, age 0), speciated in slot order."""
    size = len(genomes)
    if size < 2:
        raise ValueError("rtNEAT needs at least two agents")
    pop = new_store(size + 1)
    for slot, genome in enumerate(genomes):
        pop = put_genome(pop, slot, genome)
    reps = new_store(size + 2, pop.gene_capacity, pop.node_capacity)
    species = new_species(reps, size, config.speciation.threshold)
    agents = new_agents(size)
    capacity = max(64, 2 * int(registry.next_innovation[0]) + 3 * (size + 1))
    core = Core(
        pop,
        species,
        agents,
        registry,
        np.full(capacity, np.nan),
        new_model(capacity),
        loop_params(config, size, min_lifetime),
        offspring_mutation(config),
        schedule_passes(config, size),
        rng,
        schedule_rng,
        new_bounds(),
    )
    core = grow(core)
    speciate_all(core)
    return core


def pass_count(core: Any) -> int:
    if not isinstance(core, Core):
        return 0
    return int(np.count_nonzero(core.passes.kind != NO_PASS))


def grow_species(core: Any) -> Any:
    """Room for a re-speciation's founders among the species' positions (ids grow)."""
    size = core.agents.fitness.shape[0]
    species = core.species
    if int(species.next_id[0]) + size >= species.pos.shape[0]:
        ids = 2 * (int(species.next_id[0]) + size)
        pos = np.full(ids, -1, dtype=np.int64)
        pos[: species.pos.shape[0]] = species.pos
        members = np.zeros(ids, dtype=np.int64)
        members[: species.members.shape[0]] = species.members
        order = widen_order(species.order, ids)
        core = core._replace(species=species._replace(pos=pos, members=members, order=order))
    return core


def new_species(reps: Any, size: int, threshold: float) -> SpeciesState:
    """No species yet, room for |P| + 2 (representatives in `reps`)."""
    ids = 2 * size + 2
    return SpeciesState(
        reps,
        np.zeros(size + 2, dtype=np.int64),
        np.full(ids, -1, dtype=np.int64),
        np.full(size, -1, dtype=np.int64),
        np.zeros(1, dtype=np.int64),
        np.zeros(1, dtype=np.int64),
        np.array([threshold], dtype=np.float64),
        np.zeros(ids, dtype=np.int64),
        new_order(size, ids),
    )


def new_agents(size: int) -> Agents:
    return Agents(
        np.zeros(size), np.zeros(size, dtype=np.int64), np.zeros(1, np.int64), np.zeros(1, np.int64)
    )


def grow(core: Core) -> Core:
    """The core with room for any replacement of its current population (see `has_room`), at
    least doubling what grew so growing is rare."""
    size = core.agents.fitness.shape[0]
    passes = pass_count(core)
    needed = int(core.registry.next_innovation[0]) + MAX_NEW_GENES * (size + 1)
    if needed >= core.dense.shape[0]:
        core = core._replace(
            dense=np.full(2 * needed, np.nan), model=grow_model(core.model, 2 * needed)
        )
    core = grow_species(core)
    pop, species = core.pop, core.species
    genes = int(pop.conn_count[:size].max())
    nodes = int(pop.node_count[:size].max())
    room = 2 * genes + MAX_NEW_GENES * (1 + passes) + core.passes.model_size * genes
    node_room = 2 * nodes + MAX_NEW_NODES * (1 + passes)
    gene_capacity = max(room, pop.gene_capacity, species.reps.gene_capacity)
    node_capacity = max(node_room, pop.node_capacity, species.reps.node_capacity)
    if gene_capacity > pop.gene_capacity or node_capacity > pop.node_capacity:
        gene_capacity, node_capacity = 2 * gene_capacity, 2 * node_capacity
    pop = reserve(pop, gene_capacity, node_capacity)
    species = species._replace(reps=reserve(species.reps, gene_capacity, node_capacity))
    core.bounds.tick[0] = -1  # rows may have been written: measure them again
    return core._replace(pop=pop, species=species)


# -- the JSON form (checkpoints) ------------------------------------------------------------


RowToDict = Callable[[Any, int], dict[str, Any]]
DictToRow = Callable[[Any, int, dict[str, Any]], Any]


def core_to_dict(core: Any, encode: RowToDict) -> dict[str, Any]:
    """Everything needed to continue exactly: genomes (`encode(store, row)`), fitness, ages,
    counters, species, the evolution Generator's state (the registry, the EDA model and the
    schedule's Generator are given by `registry_state`, `model_state` and the caller)."""
    size = core.agents.fitness.shape[0]
    species = core.species
    return {
        "genomes": [encode(core.pop, slot) for slot in range(size)],
        "fitness": core.agents.fitness.tolist(),
        "age": core.agents.age.tolist(),
        "ticks": int(core.agents.ticks[0]),
        "reproductions": int(core.agents.reproductions[0]),
        "speciation": {
            "threshold": float(species.threshold[0]),
            "next_id": int(species.next_id[0]),
            "species": [
                {
                    "id": int(species.ids[k]),
                    "representative": encode(species.reps, k),
                    "members": np.flatnonzero(species.of == species.ids[k]).tolist(),
                }
                for k in range(int(species.count[0]))
            ],
        },
        "rng": core.rng.bit_generator.state,
    }


def load_core(core: Any, data: dict[str, Any], put: DictToRow) -> Any:
    """`core` (built from the same config) with the state of `core_to_dict`'s `data`; each
    genome written by `put(store, row, genome_dict)`, which returns the (widened) store."""
    size = core.agents.fitness.shape[0]
    genomes = data["genomes"]
    if len(genomes) != size:
        raise ValueError(f"checkpoint holds {len(genomes)} agents, the config {size}")
    pop = core.pop
    for slot, genome in enumerate(genomes):
        pop = put(pop, slot, genome)
    core.agents.fitness[:] = np.array(data["fitness"], dtype=np.float64)
    core.agents.age[:] = np.array(data["age"], dtype=np.int64)
    core.agents.ticks[0] = int(data["ticks"])
    core.agents.reproductions[0] = int(data["reproductions"])
    # The rows' own fitness stays each genome's (`put` wrote it): a replacement sets its
    # parents' from the agents' before crossover reads it, so only the saved genomes show it,
    # and a resumed run saves them as the run it continues would.
    spec = data["speciation"]
    listed = spec["species"]
    species = core.species
    reps = species.reps
    ids = np.zeros(max(species.ids.shape[0], len(listed) + 2), dtype=np.int64)
    next_id = int(spec["next_id"])
    pos = np.full(max(species.pos.shape[0], 2 * (next_id + size) + 2), -1, dtype=np.int64)
    of = species.of
    of[:] = -1
    for k, item in enumerate(listed):
        reps = put(reps, k, item["representative"])
        ids[k] = int(item["id"])
        pos[ids[k]] = k
        of[np.array(item["members"], dtype=np.int64)] = ids[k]
    members = np.zeros(pos.shape[0], dtype=np.int64)
    np.add.at(members, of[of >= 0], 1)
    species = SpeciesState(
        reps,
        ids,
        pos,
        of,
        np.array([len(listed)], dtype=np.int64),
        np.array([next_id], dtype=np.int64),
        np.array([float(spec["threshold"])], dtype=np.float64),
        members,
        new_order(size, pos.shape[0]),
    )
    core.rng.bit_generator.state = data["rng"]
    core = core._replace(pop=pop, species=species)
    return grow(core) if isinstance(core, Core) else grow_species(core)


def with_registry(core: Core, data: dict[str, Any]) -> Core:
    """`core` with the registry of `registry_to_dict`'s `data`."""
    return grow(core._replace(registry=registry_from_dict(data)))


def registry_state(core: Core) -> dict[str, Any]:
    return registry_to_dict(core.registry)


def model_state(core: Any) -> dict[str, Any]:
    """The EDA model, when it lives across replacements (`eda.reset = false`); else empty."""
    if not isinstance(core, Core):
        return {}
    passes = core.passes
    incremental = bool(np.any(passes.kind == EDA_PASS)) and not passes.model_reset
    return {"eda_model": model_to_dict(core.model)} if incremental else {}


def with_model(core: Any, data: dict[str, Any]) -> Any:
    if "eda_model" not in data or not isinstance(core, Core):
        return core
    return grow(core._replace(model=model_from_dict(data["eda_model"], core.dense.shape[0])))


def genome_at(core: Core, row: int) -> Genome:
    return get_genome(core.pop, row, "recurrent" if core.params.recurrent else "feedforward")


def put_best(core: Any, genome: dict[str, Any], put: DictToRow) -> Any:
    """`core` with `genome` in row |P|, where drivers keep the best genome of a run."""
    core = core._replace(pop=put(core.pop, core.agents.fitness.shape[0], genome))
    return grow(core) if isinstance(core, Core) else core


def build_vector_core(
    config: Config,
    positions: np.ndarray,
    rng: np.random.Generator,
    schedule_rng: np.random.Generator,
) -> VectorCore:
    """A population of the thesis's vector agents (§4.1) at `positions`, speciated in order."""
    size = positions.shape[0]
    if size < 2:
        raise ValueError("rtNEAT needs at least two agents")
    pop = new_vector_store(size + 1)
    pop.position[:size] = positions
    t = config.task
    core = VectorCore(
        pop,
        new_species(new_vector_store(size + 2), size, config.speciation.threshold),
        new_agents(size),
        np.zeros(1),
        loop_params(config, size, config.population.min_lifetime),
        Jump(float(t.jump_max), float(t.jump_min), 0.5),
        rng,
        schedule_rng,
    )
    speciate_all(core)
    return core


def check_core(core: Any, check_row: Callable[[Any, int], None]) -> None:
    """Debug mode (`RTNEAT_DEBUG=1`): every row valid (`check_row(store, row)` raises if not:
    `validate_genome` for networks) and the species consistent: each slot in exactly one
    living species, positions and ids agreeing, representatives valid. Raises AssertionError
    (or the row check's error) naming what broke."""
    size = core.agents.fitness.shape[0]
    for slot in range(size):
        check_row(core.pop, slot)
    species = core.species
    count = int(species.count[0])
    ids = species.ids[:count]
    assert len(set(ids.tolist())) == count, f"species ids repeat: {ids.tolist()}"
    for k, sid in enumerate(ids.tolist()):
        assert species.pos[sid] == k, f"species {sid} is at {k}, pos says {species.pos[sid]}"
        check_row(species.reps, k)
    living = set(ids.tolist())
    for slot, sid in enumerate(species.of.tolist()):
        assert sid in living, f"slot {slot} is in species {sid}, which is not alive"
    counts = np.bincount(species.of, minlength=species.members.shape[0])
    assert np.array_equal(species.members, counts), "species member counts are off"
    assert int(species.next_id[0]) > max(ids.tolist(), default=-1), "next species id reused"
    assert np.all(core.agents.age >= 0), "a negative age"
    fitness = core.agents.fitness
    assert np.all(np.isfinite(fitness) & (fitness >= 0)), "a fitness not finite or negative"
