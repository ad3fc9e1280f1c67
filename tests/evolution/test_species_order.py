"""The tick's species order (`evolution.species_order`) answers every replacement's questions as
a pass over the whole population would, and as the steady state's passes (`*_scan`) do: the
worst eligible agent (eq. 10, ties to the lower slot), each species' fitness summed in slot
order (eq. 12) and each rank of its parent pool, while replacements within one tick remove
agents and add unscored children."""

from __future__ import annotations

import numpy as np
import pytest

from rtneat.evolution.core import (
    _bisect,
    choose_parents,
    choose_parents_scan,
    parent_species,
    parent_species_scan,
    replace,
    tick_ages,
    worst_eligible,
    worst_eligible_scan,
)
from rtneat.evolution.species_order import (
    MERGE_SORT_BELOW,
    best_first,
    member_at,
    species_sum,
)
from rtneat.evolution.state import build_vector_core
from rtneat.experiments.registry import load_experiment


def clustered_core(size: int, seed: int, min_lifetime: int):
    """Vector agents in four clusters far apart (four species or more), no re-speciation."""
    overrides = [
        f"population.size={size}",
        f"population.min_lifetime={min_lifetime}",
        f"run.reproductions={size}",
        "speciation.threshold=3.0",
        "speciation.respeciate_every=0",
        f"speciation.threshold_every={10 * size}",
    ]
    config = load_experiment("vector-agents", overrides)
    rng = np.random.default_rng(seed)
    centres = np.array([[0.0, 0.0], [50.0, 0.0], [0.0, 50.0], [50.0, 50.0]])
    positions = centres[rng.integers(0, 4, size)] + rng.normal(0.0, 0.5, (size, 2))
    return build_vector_core(config, positions, rng, np.random.default_rng(seed + 1))


def expected_worst(core) -> int:
    of, fitness = core.species.of, core.agents.fitness
    sizes = np.bincount(of, minlength=of.max() + 1)[of]
    adjusted = np.where(core.agents.age >= core.params.min_lifetime, fitness / sizes, np.inf)
    return int(np.argmin(adjusted)) if np.isfinite(adjusted).any() else -1


def expected_sum(core, sid: int) -> float:
    total = 0.0
    for slot in np.flatnonzero(core.species.of == sid).tolist():
        total += float(core.agents.fitness[slot])
    return total


def expected_pool(core, sid: int) -> list[int]:
    members = np.flatnonzero(core.species.of == sid)
    return members[np.argsort(-core.agents.fitness[members], kind="stable")].tolist()


def expected_parent_species(core, rng) -> int:
    """Eq. 12 as the reference draws it: means of the exact sums, `roulette` over them."""
    species = core.species
    ids = species.ids[: species.count[0]].tolist()
    means = np.array([expected_sum(core, sid) / species.members[sid] for sid in ids])
    total = means.sum() if len(means) < 8 else np.add.reduce(means)
    if not total > 0:
        return ids[rng.integers(0, len(ids))]
    cdf = np.cumsum(means / total)
    return ids[int(np.searchsorted(cdf / cdf[-1], rng.random(), side="right"))]


def check_answers(core) -> None:
    species, fitness = core.species, core.agents.fitness
    for seed in range(5):
        drawn = parent_species(species, fitness, np.random.default_rng(seed))
        assert drawn == expected_parent_species(core, np.random.default_rng(seed))
        assert parent_species_scan(species, fitness, np.random.default_rng(seed)) == drawn
        sid = int(species.ids[seed % int(species.count[0])])
        params = core.params
        ordered = choose_parents(sid, species, fitness, params, np.random.default_rng(seed))
        scanned = choose_parents_scan(sid, species, fitness, params, np.random.default_rng(seed))
        assert scanned.tolist() == ordered.tolist()
    for k in range(int(species.count[0])):
        sid = int(species.ids[k])
        assert species_sum(species, fitness, sid) == expected_sum(core, sid)
        pool = [member_at(species, fitness, sid, r) for r in range(int(species.members[sid]))]
        assert pool == expected_pool(core, sid)


@pytest.mark.parametrize("size", [40, MERGE_SORT_BELOW + 88])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_order_answers_as_a_pass_over_the_population_through_a_tick(size, seed) -> None:
    core = clustered_core(size, seed, min_lifetime=3)
    rng = np.random.default_rng(seed + 10)
    for _ in range(3):  # ticks
        fitness = np.round(rng.random(size) * 3, 1)  # many ties, some zeros
        fitness[rng.random(size) < 0.1] = 0.0
        core.agents.fitness[:] = fitness
        core.agents.age[:] = rng.integers(0, 6, size)
        tick_ages(core)
        for _ in range(size // 4):  # replacements within the tick
            want = expected_worst(core)
            assert worst_eligible(core.agents, core.species, core.params) == want
            assert worst_eligible_scan(core.agents, core.species, core.params) == want
            check_answers(core)
            if want < 0:
                break
            assert replace(core) == want
        check_answers(core)


def test_equal_quotients_of_different_fitness_go_to_the_lower_slot() -> None:
    """f and the next float above it can give the same f / |S|: the lower slot is removed,
    though its fitness is the higher."""
    core = clustered_core(40, 4, min_lifetime=0)
    sid = int(core.species.of[0])
    members = np.flatnonzero(core.species.of == sid)
    n = len(members)
    candidates = np.random.default_rng(0).random(1000)
    low = next(x for x in candidates if x / n == np.nextafter(x, 2.0) / n)
    fitness = np.full(40, 5.0)
    fitness[members[-1]] = low
    fitness[members[0]] = np.nextafter(low, 2.0)
    core.agents.fitness[:] = fitness
    tick_ages(core)
    assert worst_eligible(core.agents, core.species, core.params) == members[0]
    assert worst_eligible_scan(core.agents, core.species, core.params) == members[0]
    assert expected_worst(core) == members[0]


def test_a_draw_near_a_boundary_is_left_to_the_exact_sums() -> None:
    means = np.array([1.0, 1.0, 2.0])  # boundaries 0.25, 0.5, 1.0
    assert _bisect(means, 4.0, 0.5, -1.0) == 2  # bisect_right: on a boundary goes right
    assert _bisect(means, 4.0, 0.5 + 1e-9, 1e-6) == -1
    assert _bisect(means, 4.0, 0.6, 1e-6) == 2


@pytest.mark.parametrize("size", [7, MERGE_SORT_BELOW, 3 * MERGE_SORT_BELOW + 5])
def test_best_first_is_a_stable_sort_of_minus_fitness(size) -> None:
    rng = np.random.default_rng(size)
    fitness = rng.random(size) * 100.0
    fitness[rng.random(size) < 0.3] = 100.0
    fitness[rng.random(size) < 0.2] = 0.0
    fitness[rng.random(size) < 0.05] = -0.0
    fitness[rng.random(size) < 0.05] = 5e-324
    want = np.argsort(-fitness, kind="stable")
    assert best_first(fitness).tolist() == want.tolist()
