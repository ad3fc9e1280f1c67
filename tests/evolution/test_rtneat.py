"""The rtNEAT loop on the core: removal of the worst eligible agent, eq. 11, eq. 12, parents from
the top of a species, speciation dynamics; driven through the compiled functions directly."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from rtneat.config import TaskConfig
from rtneat.errors import FitnessError
from rtneat.evolution.core import (
    choose_parents,
    parent_species,
    rank_by_adjusted_fitness,
    replace,
    worst_eligible,
)
from rtneat.evolution.speciation import adjust_threshold, respeciate
from rtneat.evolution.species_order import MERGE_SORT_BELOW, ensure_order, forget_order
from rtneat.evolution.state import build_vector_core
from rtneat.experiments.registry import load_experiment
from rtneat.tasks.game import EvolvingGame
from rtneat.tasks.python import check_scores
from rtneat.tasks.realtime import replacement_rate


def vector_core(positions, *, min_lifetime: float = 0, threshold: float = 5.0, seed: int = 0,
                **population):  # fmt: skip
    """Vector agents at `positions` (points farther apart than δt are species of their own),
    no periodic re-speciation, δt moving every replacement toward 3 species."""
    overrides = [
        f"population.size={len(positions)}",
        f"population.min_lifetime={min_lifetime}",
        # These cores are driven by hand, a few replacements each: a budget of |P| lets m
        # exceed |P| (the config refuses that for whole runs, which would idle).
        f"run.reproductions={len(positions)}",
        "population.target_species=3",
        f"speciation.threshold={threshold}",
        "speciation.respeciate_every=0",
        "speciation.threshold_every=1",
        *(f"population.{key}={value}" for key, value in population.items()),
    ]
    config = load_experiment("vector-agents", overrides)
    rng = np.random.default_rng(seed)
    positions = np.array(positions, dtype=np.float64)
    return build_vector_core(config, positions, rng, np.random.default_rng(seed + 1))


def with_fitness(core, fitness) -> np.ndarray:
    """`fitness` written as a task writes it, the tick's species order built from it."""
    core.agents.fitness[:] = fitness
    forget_order(core.species.order)
    ensure_order(core.species, core.agents, core.params.min_lifetime)
    return core.agents.fitness


def in_a_row(n: int) -> list[list[float]]:
    return [[10.0 * i, 0.0] for i in range(n)]


def species_sizes(core) -> dict[int, int]:
    ids, counts = np.unique(core.species.of, return_counts=True)
    return dict(zip(ids.tolist(), counts.tolist(), strict=True))


def test_replacement_interval_is_eq_11() -> None:
    """n = m / (|P|·I) ticks between replacements; the game takes its inverse, exact."""
    assert 1 / replacement_rate(50, 0.25, 180) == Fraction(72, 5)  # 14.4
    assert 1 / replacement_rate(10_000, 0.25, 180) == Fraction(9, 125)  # 0.072


def test_the_game_replaces_on_the_eq_11_schedule_even_when_n_is_fractional() -> None:
    """100 agents: n = 180 / (100 · 0.25) = 7.2 ticks, so the 360 ticks after everyone is old
    enough hold exactly 50 replacements, 7 or 8 ticks apart: none lost to rounding."""
    game = EvolvingGame(load_experiment("game-circle-100"), seed=1, num_agents=100)
    for _ in range(180):
        game.step()
    first = game.reproductions
    counts = [len(game.step()) for _ in range(360)]
    assert game.reproductions - first == sum(counts) == 50
    assert set(counts) == {0, 1}  # n > 1: never two in one tick
    gaps = np.diff(np.flatnonzero(counts))
    assert set(gaps.tolist()) == {7, 8}  # 7.2 on average


def test_fitness_sharing_divides_by_species_size() -> None:
    """f' = f / |S| (eq. 10): a lone agent of fitness 1 outranks four sharing fitness 2 each."""
    core = vector_core([[0.0, 0.0]] * 4 + [[100.0, 0.0]])
    core.agents.fitness[:] = [2.0, 2.0, 2.0, 2.0, 1.0]
    assert rank_by_adjusted_fitness(core).tolist() == [4, 0, 1, 2, 3]  # 1/1 > 2/4; ties by slot


def test_replace_removes_the_lowest_adjusted_fitness_among_eligible_agents() -> None:
    core = vector_core(in_a_row(10), min_lifetime=3)  # ten species of one
    core.agents.fitness[:] = 1.0 + np.arange(10)
    core.agents.age[:] = 5
    core.agents.age[0] = 2  # the worst agent is one tick too young to be judged
    assert worst_eligible(core.agents, core.species, core.params) == 1
    assert replace(core) == 1
    assert core.agents.age[1] == 0 and core.agents.fitness[1] == 0.0
    assert core.agents.reproductions[0] == 1


def test_an_agent_is_eligible_from_exactly_min_lifetime_ticks() -> None:
    core = vector_core(in_a_row(6), min_lifetime=12)
    core.agents.fitness[:] = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    core.agents.age[:] = [11, 11, 12, 11, 40, 11]
    assert worst_eligible(core.agents, core.species, core.params) == 2


def test_no_replacement_while_nobody_is_old_enough() -> None:
    core = vector_core(in_a_row(5), min_lifetime=10)
    core.agents.age[:] = 9
    assert replace(core) == -1
    assert core.agents.reproductions[0] == 0


def test_parent_species_are_drawn_in_proportion_to_their_average_fitness() -> None:
    """Eq. 12: two species, B's mean fitness 3× A's (sizes differ: means, not sums, count)."""
    core = vector_core([[0.0, 0.0]] * 2 + [[100.0, 0.0]] * 6)
    fitness = with_fitness(core, [1.0, 1.0, 3.0, 3.0, 3.0, 3.0, 3.0, 3.0])
    a, b = int(core.species.of[0]), int(core.species.of[2])
    assert a != b and core.species.count[0] == 2
    rng = np.random.default_rng(3)
    draws = np.array([parent_species(core.species, fitness, rng) for _ in range(4000)])
    assert set(draws.tolist()) == {a, b}
    share_a = np.mean(draws == a)
    assert share_a == pytest.approx(0.25, abs=0.03)  # Pr = 1 / (1 + 3); binomial sd ≈ 0.007


def test_a_species_without_fitness_is_drawn_uniformly() -> None:
    core = vector_core(in_a_row(4))
    rng = np.random.default_rng(5)
    fitness = with_fitness(core, np.zeros(4))
    draws = [parent_species(core.species, fitness, rng) for _ in range(4000)]
    shares = np.bincount(draws, minlength=4) / 4000
    np.testing.assert_allclose(shares, 0.25, atol=0.03)  # sd ≈ 0.007 each


@pytest.mark.parametrize("members", [10, MERGE_SORT_BELOW + 36])  # merge and radix sorted
def test_parents_come_from_the_top_survival_fraction_of_their_species(members) -> None:
    """`survival_threshold` 0.4: only the best ceil(0.4·|S|) by raw fitness breed, each as
    often; two parents are distinct. Ties in fitness go to the lower slot."""
    core = vector_core([[0.0, 0.0]] * members, survival_threshold=0.4, crossover_prob=0.5)
    rng = np.random.default_rng(7)
    fitness = with_fitness(core, np.round(rng.random(members), 1))  # many ties
    sid = int(core.species.of[0])
    keep = math.ceil(0.4 * members)
    top = np.argsort(-fitness, kind="stable")[:keep]
    drawn = [choose_parents(sid, core.species, fitness, core.params, rng) for _ in range(3000)]
    pairs = [p for p in drawn if len(p) == 2]
    assert all(p[0] != p[1] for p in pairs)
    assert len(pairs) / len(drawn) == pytest.approx(0.5, abs=0.04)  # crossover_prob
    firsts = [int(p[0]) for p in drawn]
    assert set(firsts) == set(top.tolist())
    shares = np.bincount(firsts, minlength=members)[top] / len(drawn)
    np.testing.assert_allclose(shares, 1 / keep, atol=0.035)  # sd ≤ 0.009


@pytest.mark.parametrize("size", [20, 2 * MERGE_SORT_BELOW])
def test_parents_are_the_stably_sorted_pool(size) -> None:
    """The pool is the members sorted by raw fitness, best first and ties to the lower slot
    (merge sorted in small populations, radix sorted in large ones): the same slots."""
    core = vector_core([[0.0, 0.0]] * size, survival_threshold=1.0, crossover_prob=1.0)
    values = np.round(np.random.default_rng(8).random(size), 1)
    values[::7] = 0.0
    values[1::9] = -0.0  # equal to 0.0
    fitness = with_fitness(core, values)
    pool = np.argsort(-fitness, kind="stable")
    rng, twin = np.random.default_rng(9), np.random.default_rng(9)
    for _ in range(200):
        got = choose_parents(int(core.species.of[0]), core.species, fitness, core.params, rng)
        i = twin.integers(0, size)  # choose_parents' draws, replayed
        twin.random()
        j = twin.integers(0, size - 1)
        assert got.tolist() == [pool[i], pool[j if j < i else j + 1]]


def test_the_child_takes_the_freed_slot_and_joins_a_species() -> None:
    core = vector_core(in_a_row(6))
    core.agents.fitness[:] = 1.0 + np.arange(6)
    assert replace(core) == 0
    species = core.species
    assert species.of[0] >= 0 and species.pos[species.of[0]] >= 0
    assert sum(species_sizes(core).values()) == 6
    alive = set(species.ids[: species.count[0]].tolist())
    assert set(species_sizes(core)) == alive  # no empty species kept, no member without one


def test_dynamic_threshold_moves_toward_the_target_and_respects_the_floor() -> None:
    core = vector_core(in_a_row(10), threshold=5.0)  # ten species, target 3: δt must rise
    params, species = core.params, core.species
    adjust_threshold(species, params.target_species, params.threshold_floor, params.threshold_step)
    assert species.threshold[0] == 5.0 + params.threshold_step
    species.count[0] = 1  # too few species: δt falls, down to the floor and no further
    for _ in range(1000):
        adjust_threshold(
            species, params.target_species, params.threshold_floor, params.threshold_step
        )
    assert species.threshold[0] == params.threshold_floor
    species.count[0] = 3  # on target: δt stays
    adjust_threshold(species, params.target_species, params.threshold_floor, params.threshold_step)
    assert species.threshold[0] == params.threshold_floor


def test_respeciation_regroups_the_whole_population() -> None:
    core = vector_core(in_a_row(10), threshold=5.0)
    assert core.species.count[0] == 10
    core.species.threshold[0] = 1000.0
    respeciate(core.pop, core.species, core.params, core.dense, core.rng)
    assert core.species.count[0] == 1
    assert set(core.species.of.tolist()) == {int(core.species.ids[0])}


@pytest.mark.parametrize("value", [-0.1, float("nan"), float("inf")])
def test_a_negative_or_non_finite_fitness_is_refused_naming_the_agent(value) -> None:
    fitness = np.array([0.0, 0.5, value, 1.0])
    with pytest.raises(FitnessError, match=r"slot 2: fitness"):
        check_scores(TaskConfig(), fitness)
    check_scores(TaskConfig(), np.array([0.0, 0.5, 1.0]))


def test_vector_agents_evolve_toward_the_circle() -> None:
    from rtneat.experiments.runner import run_experiment

    run = run_experiment(load_experiment("vector-agents"), seed=4)
    assert run.solved
    assert run.metrics[-1]["mean_fitness"] > run.metrics[0]["mean_fitness"]
