"""Generational NEAT's state beside the core: the nursery rows, the `Lineage`, its JSON form.

The edge of `evolution.generation` as `evolution.state` is the core's: `with_nursery` gives the
store the rows children are bred into, `new_lineage` and `fit_lineage` size the per-species
records to the species ids the core has room for, and `lineage_to_dict` / `load_lineage` carry
the records of the living species through checkpoints.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rtneat.config import Config
from rtneat.evolution.core import Core
from rtneat.evolution.generation import Lineage, NeatParams


def neat_params(config: Config) -> NeatParams:
    n = config.neat
    return NeatParams(int(n.elitism_min_size), int(n.stagnation), float(n.interspecies_mating_rate))


def with_nursery(core: Core) -> Core:
    """`core` whose store has the nursery: rows |P|+1 … 2|P| after the best genome's row."""
    size = core.agents.fitness.shape[0]
    pop = core.pop
    rows = 2 * size + 1
    if pop.rows >= rows:
        return core
    taller = {}
    for name in pop._fields:
        array = getattr(pop, name)
        grown = np.zeros((rows, *array.shape[1:]), dtype=array.dtype)
        grown[: array.shape[0]] = array
        taller[name] = grown
    return core._replace(pop=pop._replace(**taller))


def new_lineage(config: Config, core: Core) -> Lineage:
    """No species seen yet, room for every species id the core can found."""
    ids = core.species.pos.shape[0]
    return Lineage(
        np.full(ids, -1.0),
        np.zeros(ids, dtype=np.int64),
        neat_params(config),
        np.zeros(1, dtype=np.int64),
    )


def fit_lineage(lineage: Lineage, core: Core) -> Lineage:
    """`lineage` with room for the core's species ids (they grow with `evolution.state.grow`)."""
    ids = core.species.pos.shape[0]
    have = lineage.best.shape[0]
    if have >= ids:
        return lineage
    best = np.full(ids, -1.0)
    best[:have] = lineage.best
    improved = np.zeros(ids, dtype=np.int64)
    improved[:have] = lineage.improved
    return lineage._replace(best=best, improved=improved)


def lineage_to_dict(lineage: Lineage, core: Core) -> dict[str, Any]:
    """The records of the living species, in their order (extinct ones are never read again)."""
    species = core.species
    living = species.ids[: int(species.count[0])].tolist()
    return {
        "species": [
            {"id": sid, "best": float(lineage.best[sid]), "improved": int(lineage.improved[sid])}
            for sid in living
        ]
    }


def load_lineage(lineage: Lineage, core: Core, data: dict[str, Any]) -> Lineage:
    """`lineage` (sized for `core`) holding `lineage_to_dict`'s records."""
    lineage = fit_lineage(lineage, core)
    lineage.best[:] = -1.0
    lineage.improved[:] = 0
    lineage.pending[0] = 0
    for item in data["species"]:
        sid = int(item["id"])
        if not 0 <= sid < lineage.best.shape[0]:
            raise ValueError(f"lineage: species id {sid} is not a species of the population")
        lineage.best[sid] = float(item["best"])
        lineage.improved[sid] = int(item["improved"])
    return lineage
