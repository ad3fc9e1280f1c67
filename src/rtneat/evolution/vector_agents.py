"""The thesis's 2D vector agents (§4.1, figs. 15–16): the rtNEAT loop without networks.

An agent is a point; crossover blends two points toward the fitter, mutation jumps by a
Gaussian step whose size shrinks as fitness grows (explore when poor, exploit when good: fig.
16), and compatibility is Euclidean distance. The loop itself, its selection and its speciation
are the core's (`evolution.core`, `evolution.speciation`): this module only gives the genome
kind's operations, registered for `VectorStore` and `VectorCore`.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from rtneat.evolution.core import Agents, LoopParams, breed, genome_size, has_room, run_schedule
from rtneat.evolution.speciation import (
    SpeciesState,
    copy_genome,
    prepare_rep,
    release_rep,
    rep_distance,
)
from rtneat.jit import jit
from rtneat.structs import Struct, struct


@struct
class VectorStore(Struct):
    """Points, one per row: `position[r]` (x, y) and `fitness[r]` (NaN: none)."""

    position: np.ndarray
    fitness: np.ndarray


def new_vector_store(rows: int) -> VectorStore:
    return VectorStore(np.zeros((rows, 2)), np.full(rows, np.nan))


class Jump(NamedTuple):
    """The jump's σ falls linearly from `jump_max` at fitness 0 to `jump_min` at fitness 1;
    crossover moves `blend` of the way to the fitter parent."""

    jump_max: float
    jump_min: float
    blend: float


@struct
class VectorCore(Struct):
    """A population of vector agents, as `evolution.core.Core` is one of networks."""

    pop: VectorStore
    species: SpeciesState
    agents: Agents
    dense: np.ndarray
    params: LoopParams
    jump: Jump
    rng: Any
    schedule_rng: Any


@copy_genome.register(VectorStore)
@jit(inline=True)
def copy_point(source: VectorStore, row: int, target: VectorStore, to: int) -> None:
    target.position[to, 0] = source.position[row, 0]
    target.position[to, 1] = source.position[row, 1]
    target.fitness[to] = source.fitness[row]


@prepare_rep.register(VectorStore)
@jit(inline=True)
def _no_preparation(reps: VectorStore, k: int, dense: Any) -> None:
    return None


release_rep.register(VectorStore)(_no_preparation)


@rep_distance.register(VectorStore)
@jit(inline=True)
def euclidean(pop: VectorStore, slot: int, reps: VectorStore, k: int, dense: Any,
              params: Any) -> float:  # fmt: skip
    """‖a − b‖, as sqrt(dx² + dy²)."""
    dx = pop.position[slot, 0] - reps.position[k, 0]
    dy = pop.position[slot, 1] - reps.position[k, 1]
    return math.sqrt(dx * dx + dy * dy)


@jit(inline=True)
def _known(fitness: float) -> float:
    return 0.0 if np.isnan(fitness) else fitness


@breed.register(VectorCore)
@jit
def _breed_point(core: VectorCore, parents: Any, slot: int) -> None:
    """Blend toward the fitter of two parents (the child inherits their mean fitness, which
    sets its jump) or copy one; then jump by N(0, σ(f)) in each coordinate."""
    pop, jump = core.pop, core.jump
    if parents.shape[0] == 2:
        a, b = parents[0], parents[1]
        fa, fb = _known(pop.fitness[a]), _known(pop.fitness[b])
        fitter, other = (b, a) if fb > fa else (a, b)
        rest = 1 - jump.blend
        for d in range(2):
            pop.position[slot, d] = (
                jump.blend * pop.position[fitter, d] + rest * pop.position[other, d]
            )
        pop.fitness[slot] = (fa + fb) / 2
    else:
        copy_point(pop, parents[0], pop, slot)
    f = min(max(_known(pop.fitness[slot]), 0.0), 1.0)
    sigma = jump.jump_max + (jump.jump_min - jump.jump_max) * f
    step = core.rng.normal(0.0, sigma, 2)
    pop.position[slot, 0] = pop.position[slot, 0] + step[0]
    pop.position[slot, 1] = pop.position[slot, 1] + step[1]


@has_room.register(VectorCore)
@jit(inline=True)
def _fixed_size(core: VectorCore, passes: int) -> bool:
    """Points never grow; only species ids need room."""
    return core.species.next_id[0] + core.agents.fitness.shape[0] < core.species.pos.shape[0]


@run_schedule.register(VectorCore)
@jit(inline=True)
def _no_schedule(core: VectorCore) -> Any:
    return np.empty(0, dtype=np.int64)


@genome_size.register(VectorStore)
@jit(inline=True)
def _no_size(pop: VectorStore, row: int) -> Any:
    return -1, -1


def point_to_dict(store: VectorStore, row: int) -> dict[str, Any]:
    fitness = float(store.fitness[row])
    return {
        "position": store.position[row].tolist(),
        "fitness": None if np.isnan(fitness) else fitness,
    }


def put_point(store: VectorStore, row: int, data: dict[str, Any]) -> VectorStore:
    position = [float(v) for v in data["position"]]
    if len(position) != 2 or not all(math.isfinite(v) for v in position):
        raise ValueError(f"a vector agent is two finite numbers, not {data['position']!r}")
    store.position[row] = position
    fitness = data.get("fitness")
    store.fitness[row] = np.nan if fitness is None else float(fitness)
    return store
