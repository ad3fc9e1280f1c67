"""rtNEAT on a truth table, compiled end to end: replace, score the child, track the best.

`evolve` runs many replacements of `evolution.compiled.replace` in one call, each child scored
by `table_fitness` straight from its row, then the schedule's passes and their re-scoring, so a
run pays no Python per replacement. Bit for bit the run through `Genome` objects
(`experiments.runner.Run.step`), so `Run` switches to it when the run allows it (NEAT mutators
only, feed-forward) and the compiled loops are ready.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rtneat.evolution.compiled import (
    BEST,
    MODEL_SIZE,
    NEXT_ID,
    REPRODUCTIONS,
    SPECIES,
    THRESHOLD,
    LoopState,
    numpy_sum,
    replace,
    schedule,
)
from rtneat.genome.row_kernels import copy_row
from rtneat.genome.rows import (
    CONN_COUNT,
    DST,
    ENABLED,
    FITNESS,
    INN,
    NODE_ACT,
    NODE_COUNT,
    NODE_ID,
    NODE_RESP,
    NODE_TYPE,
    SRC,
    WEIGHT,
)
from rtneat.jit import njit
from rtneat.tasks.kernels import table_fitness

if table_fitness.compiled is None:  # imported by the compile thread after the kernels
    table_fitness.compile()
_table_fitness: Any = table_fitness.compiled

# What `evolve` returns: why it stopped.
DONE = 0  # the reproduction count reached `until`, or the best fitness reached `stop`
NO_BIRTH = 1  # a tick passed with nobody old enough to replace
NEED_ROOM = 2  # a child might not fit the rows: widen the stores and call again
INVALID = 3  # a child could not be scored (wrong shape or cyclic: a bug upstream)


@njit
def row_fitness(pop: Any, row: int, inputs: Any, expected: Any) -> float:
    """`table_fitness` of the genome in `row` (the flat `genome_table` layout, built here)."""
    n, m = pop.conn_count[row], pop.node_count[row]
    table = np.empty(5 * n + 4 * m)
    genes = table[: 5 * n].reshape(n, 5)
    genes[:, 0] = pop.inn[row, :n]
    genes[:, 1] = pop.src[row, :n]
    genes[:, 2] = pop.dst[row, :n]
    genes[:, 3] = pop.weight[row, :n]
    genes[:, 4] = pop.enabled[row, :n]
    nodes = table[5 * n :].reshape(m, 4)
    nodes[:, 0] = pop.node_id[row, :m]
    nodes[:, 1] = pop.node_type[row, :m]
    nodes[:, 2] = pop.node_act[row, :m]
    nodes[:, 3] = pop.node_resp[row, :m]
    return _table_fitness(table, n, inputs, expected)


@njit
def _room(pop: Any, size: int, counters: Any, dense: Any, species_pos: Any, ints: Any,
          passes: int, model_size: int) -> bool:  # fmt: skip
    """Whether one replacement surely fits: any child of two slots, mutated once and by every
    schedule pass (a NEAT mutation adds at most 3 genes and a node, `mutation.kernels`; an EDA
    one at most the model's genes, from `model_size` genomes), fits the rows; every slot's
    mutations fit `dense`; a re-speciation's founders fit `species_pos`."""
    genes = np.max(pop.conn_count[:size])
    nodes = np.max(pop.node_count[:size])
    return (
        2 * genes + 3 * (1 + passes) + model_size * genes <= pop.inn.shape[1]
        and 2 * nodes + 1 + passes <= pop.node_id.shape[1]
        and counters[1] + 3 * (size + 1) < dense.shape[0]
        and ints[NEXT_ID] + size < species_pos.shape[0]
    )


@njit
def _score(pop: Any, slot: int, fitness: Any, floats: Any, inputs: Any, expected: Any) -> bool:
    """Score the slot's genome (`Run.step`'s set_fitness); False if it cannot be scored."""
    value = row_fitness(pop, slot, inputs, expected)
    if value < 0.0:
        return False
    fitness[slot] = value
    pop.fitness[slot] = value
    return True


@njit
def _track_best(pop: Any, slot: int, fitness: Any, floats: Any) -> None:
    """`Run._track_best`: a copy of the genome in row |P| when it beats the best so far."""
    if fitness[slot] > floats[BEST]:
        floats[BEST] = fitness[slot]
        copy_row(pop, slot, pop, fitness.shape[0])


@njit
def _record(pop: Any, fitness: Any, ints: Any, floats: Any, metrics: Any, count: Any) -> None:
    """`Run._record`'s row, in `METRICS_FIELDS` order, appended to `metrics`."""
    best = np.argmax(fitness)
    row = metrics[count[0]]
    row[0] = ints[REPRODUCTIONS]
    row[1] = fitness[best]
    row[2] = numpy_sum(fitness) / fitness.shape[0]  # np.mean
    row[3] = ints[SPECIES]
    row[4] = floats[THRESHOLD]
    row[5] = pop.node_count[best]
    row[6] = np.count_nonzero(pop.enabled[best, : pop.conn_count[best]])
    count[0] += 1


@njit
def evolve(pop: Any, reps: Any, species_ids: Any, species_pos: Any, species_of: Any,
           fitness: Any, age: Any, ints: Any, floats: Any, params: Any, connections: Any,
           splits: Any, counters: Any, dense: Any, mutation: Any, rng: Any, bounds: Any,
           pass_kind: Any, pass_params: Any, model: Any, schedule_rng: Any, inputs: Any, expected: Any, until: int,
           stop: float, metrics_every: int, metrics: Any, metrics_count: Any) -> int:  # fmt: skip
    """Replace and score until `until` reproductions or a best fitness ≥ `stop` (or a reason
    to stop early, see the codes). The best genome so far is copied to row |P| of `pop`; every
    `metrics_every`-th reproduction appends a metrics row (`metrics` has room for them all)."""
    size = species_of.shape[0]
    while ints[REPRODUCTIONS] < until and not floats[BEST] >= stop:
        if not _room(pop, size, counters, dense, species_pos, ints, bounds.shape[0],
                     int(params[MODEL_SIZE])):  # fmt: skip
            return NEED_ROOM
        slot = replace(pop, reps, species_ids, species_pos, species_of, fitness, age, ints,
                       floats, params, connections, splits, counters, dense, mutation,
                       rng)  # fmt: skip
        if slot < 0:
            return NO_BIRTH
        if not _score(pop, slot, fitness, floats, inputs, expected):
            return INVALID
        _track_best(pop, slot, fitness, floats)
        if bounds.shape[0]:  # the schedule's mutations, re-scored (`Run.step`)
            changed = schedule(pop, species_pos, species_of, fitness, age, params, bounds,
                               pass_kind, pass_params, model, connections, splits, counters,
                               schedule_rng)  # fmt: skip
            scored = np.zeros(size, dtype=np.bool_)
            for s in changed:
                if not scored[s]:
                    scored[s] = True
                    if not _score(pop, s, fitness, floats, inputs, expected):
                        return INVALID
            for s in changed:
                _track_best(pop, s, fitness, floats)
        if ints[REPRODUCTIONS] % metrics_every == 0:
            _record(pop, fitness, ints, floats, metrics, metrics_count)
    return DONE


def run_compiled(
    loop_state: LoopState,
    inputs: Any,
    expected: Any,
    until: int,
    stop: float,
    metrics_every: int,
) -> tuple[int, list[list[float]]]:
    """`evolve` on a `CompiledLoop.state()`: why it stopped, and the metrics rows it wrote."""
    done = int(loop_state.ints[REPRODUCTIONS])
    metrics = np.empty((max(0, until - done) // metrics_every + 1, 7))
    count = np.zeros(1, dtype=np.int64)
    status = evolve(*loop_state, inputs, expected, until, stop, metrics_every, metrics, count)
    return int(status), metrics[: count[0]].tolist()


def warm() -> None:
    """Compile (or load from cache) every compiled loop, on a tiny XOR population."""
    from rtneat.config import MutationConfig, PopulationConfig, SpeciationConfig
    from rtneat.evolution.compiled import CompiledLoop
    from rtneat.evolution.protocol import NeatOps
    from rtneat.evolution.rtneat import RtNeat
    from rtneat.genome.genome import initial_genome
    from rtneat.genome.innovation import InnovationRegistry
    from rtneat.mutation.neat import NEATMutator

    rng = np.random.default_rng(0)
    registry = InnovationRegistry(next_node=4)
    genomes = [initial_genome(2, 1, registry, rng, connected=True) for _ in range(6)]
    mutation, speciation = MutationConfig(), SpeciationConfig()
    ops = NeatOps(speciation, NEATMutator(mutation, registry), mutation.weight_blend_factor)
    loop = RtNeat(genomes, ops, PopulationConfig(size=6), speciation, rng, min_lifetime=0.0)
    compiled = CompiledLoop(loop, registry, mutation, "sigmoid", 1.0, None, -1.0, None, rng)
    inputs = np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0]])
    expected = np.array([[0.0], [1.0], [1.0], [0.0]])
    while run_compiled(compiled.state(), inputs, expected, 40, 2.0, 10)[0] == NEED_ROOM:
        compiled.grow()
    compiled.store()
