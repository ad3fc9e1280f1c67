"""The rtNEAT loop: removal of the worst eligible agent, eq. 11, eq. 12, speciation dynamics."""

from __future__ import annotations

import numpy as np
import pytest

from rtneat.config import PopulationConfig, SpeciationConfig
from rtneat.errors import FitnessError
from rtneat.evolution import RtNeat, replacement_interval
from rtneat.evolution.species import adjusted_fitness
from rtneat.evolution.vector_agents import VectorAgent, VectorOps


def vector_loop(n: int = 10, *, min_lifetime: float = 0, threshold: float = 5.0, seed: int = 0):
    rng = np.random.default_rng(seed)
    agents = [VectorAgent(np.array([float(i) * 10, 0.0])) for i in range(n)]
    pop = PopulationConfig(size=n, target_species=3)
    spec = SpeciationConfig(threshold=threshold, threshold_floor=0.5, respeciate_every=0)
    return RtNeat(agents, VectorOps(1.0, 0.1), pop, spec, rng, min_lifetime=min_lifetime)


def test_replacement_interval_is_eq_11():
    assert replacement_interval(180, 50, 0.25) == pytest.approx(14.4)
    assert replacement_interval(180, 10_000, 0.25) == pytest.approx(0.072)


def test_tick_replaces_on_the_eq_11_schedule_even_when_n_is_fractional():
    loop = vector_loop(10, min_lifetime=4)  # n = 4 / (10 · 0.25) = 1.6 ticks
    for slot in range(10):
        loop.set_fitness(slot, 1.0)
    loop.age[:] = 4  # everyone starts old enough, so no due replacement is skipped
    total = sum(len(loop.tick()) for _ in range(160))
    assert total == 100  # 160 / 1.6


def test_fitness_sharing_divides_by_species_size():
    assert adjusted_fitness(np.array([1.0, 2.0]), np.array([2, 4])).tolist() == [0.5, 0.5]


def test_replace_removes_the_lowest_adjusted_fitness_among_eligible_agents():
    loop = vector_loop(10, min_lifetime=3)  # points 10 apart, threshold 5: ten species of one
    for slot in range(10):
        loop.set_fitness(slot, 1.0 + slot)
    loop.age[:] = 5
    loop.age[0] = 0  # the worst agent is too young to be judged
    replacement = loop.replace()
    assert replacement is not None and replacement.slot == 1
    assert loop.age[1] == 0 and loop.fitness[1] == 0.0


def test_no_replacement_while_nobody_is_old_enough():
    loop = vector_loop(5, min_lifetime=10)
    assert loop.replace() is None


def test_parent_species_are_drawn_in_proportion_to_their_average_fitness():
    # Two species (far apart points); species B's mean fitness is 3x species A's.
    rng = np.random.default_rng(3)
    agents = [VectorAgent(np.array([0.0, 0.0])) for _ in range(4)] + [
        VectorAgent(np.array([100.0, 0.0])) for _ in range(4)
    ]
    pop = PopulationConfig(size=8, target_species=2)
    spec = SpeciationConfig(threshold=5.0, respeciate_every=0)
    loop = RtNeat(agents, VectorOps(0.0001, 0.0001), pop, spec, rng, min_lifetime=0)
    loop.fitness[:] = [1, 1, 1, 1, 3, 3, 3, 3]
    species_a = int(loop.species_of[0])
    draws = [loop._choose_parent_species() for _ in range(4000)]
    share_a = np.mean([d == species_a for d in draws])
    assert share_a == pytest.approx(0.25, abs=0.025)  # Pr = 1 / (1 + 3); binomial sd ≈ 0.007


def test_the_child_takes_the_freed_slot_and_joins_a_species():
    loop = vector_loop(6, min_lifetime=0)
    for slot in range(6):
        loop.set_fitness(slot, float(slot + 1))
    r = loop.replace()
    assert r.slot == 0
    assert loop.species_of[0] == r.child_species
    assert 0 in loop.speciation.species[r.child_species].members
    assert sum(len(s.members) for s in loop.speciation.species.values()) == 6


def test_dynamic_threshold_moves_toward_the_target_and_respects_the_floor():
    loop = vector_loop(10, threshold=5.0)  # ten species, target 3: the threshold must rise
    loop.speciation.adjust_threshold()
    assert loop.speciation.threshold > 5.0
    loop.speciation.species = dict(list(loop.speciation.species.items())[:1])
    for _ in range(1000):
        loop.speciation.adjust_threshold()
    assert loop.speciation.threshold == loop.speciation.config.threshold_floor


def test_respeciation_regroups_the_whole_population():
    loop = vector_loop(10, threshold=5.0)
    assert len(loop.speciation.species) == 10
    loop.speciation.threshold = 1000.0
    loop.speciation.respeciate(loop.genomes, loop.ops.distance, loop.ops.copy, loop.rng)
    assert len(loop.speciation.species) == 1
    assert set(loop.species_of.tolist()) == set(loop.speciation.species)


@pytest.mark.parametrize("value", [-0.1, float("nan"), float("inf")])
def test_a_negative_or_non_finite_fitness_is_refused_naming_the_agent(value):
    loop = vector_loop(4)
    with pytest.raises(FitnessError, match=r"agent 2: fitness"):
        loop.set_fitness(2, value)
    loop.fitness[3] = value
    with pytest.raises(FitnessError, match="agent 3"):
        loop.check_fitness()


def test_vector_agents_evolve_toward_the_circle():
    from rtneat.experiments.registry import load_experiment
    from rtneat.experiments.runner import run_experiment

    run = run_experiment(load_experiment("vector-agents"), seed=4)
    assert run.solved
    assert run.metrics[-1]["mean_fitness"] > run.metrics[0]["mean_fitness"]
