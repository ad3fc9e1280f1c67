"""Mutation schedules (SPEC §5, thesis §5.1.2-5.1.5): rank ranges, protect_young, configs, runs.

The schedule runs on the core (`evolution.core.schedule`): these tests set fitness and ages on a
run's core, call it, and read which slots it changed, in order, and what became of them.
"""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers import TABLE_2, TABLE_3
from reference.eda import EDAMutator
from rtneat.config import (
    Config,
    MutationConfig,
    RunConfig,
    config_from_dict,
)
from rtneat.errors import ConfigError
from rtneat.evolution.core import NO_PASS, rank_by_adjusted_fitness, schedule
from rtneat.evolution.schedules import range_positions, rank_order, worst_positions
from rtneat.evolution.state import genome_at, pass_count
from rtneat.experiments.problems import make_problem
from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import Run, seed_streams
from rtneat.genome.store import ACTIVATION_CODES
from rtneat.mutation.eda import model_to_dict
from rtneat.mutation.neat import mutation_params
from rtneat.tasks.truth_table import TruthTable

SCHEDULE_EXPERIMENTS = {
    "xor3-explore-10": ("explore", 0.1, None),
    "xor3-explore-20": ("explore", 0.2, None),
    "xor3-explore-40": ("explore", 0.4, None),
    "xor3-exploit-0-10": ("exploit", None, [0.0, 0.1]),
    "xor3-exploit-10-30": ("exploit", None, [0.1, 0.3]),
    "xor3-exploit-20-60": ("exploit", None, [0.2, 0.6]),
    "xor3-combined-1": ("combined", 0.1, [0.0, 0.1]),
    "xor3-combined-2": ("combined", 0.2, [0.1, 0.3]),
    "xor3-combined-3": ("combined", 0.4, [0.2, 0.6]),
    "xor3-eda-0-10": ("eda", None, [0.0, 0.1]),
    "xor3-eda-10-30": ("eda", None, [0.1, 0.3]),
    "xor3-eda-20-60": ("eda", None, [0.2, 0.6]),
    "xor3-eda-gated-0-10": ("eda", None, [0.0, 0.1]),
    "xor3-eda-gated-10-30": ("eda", None, [0.1, 0.3]),
    "xor3-eda-gated-20-60": ("eda", None, [0.2, 0.6]),
}


# -- the rank-range rule -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("size", "a", "b", "first", "last"),
    [
        (50, 0.0, 0.1, 1, 5),
        (50, 0.1, 0.3, 6, 15),
        (50, 0.2, 0.6, 11, 30),
        (20, 0.1, 0.3, 3, 6),
        (33, 0.1, 0.3, 4, 9),  # floor(3.3)+1 .. floor(9.9)
        (7, 0.2, 0.6, 2, 4),  # floor(1.4)+1 .. floor(4.2)
        (100, 0.29, 0.3, 30, 30),  # 0.29 read as the decimal 29/100, not 28.99…
        (10, 0.0, 1.0, 1, 10),
    ],
)
def test_range_positions_are_ranks_floor_a_p_plus_1_to_floor_b_p(size, a, b, first, last):
    assert list(range_positions(size, a, b)) == list(range(first - 1, last))


@pytest.mark.parametrize(("size", "a", "b"), [(50, 0.3, 0.3), (7, 0.0, 0.1), (4, 0.1, 0.2)])
def test_range_too_narrow_for_the_population_is_empty(size, a, b):
    assert list(range_positions(size, a, b)) == []


@pytest.mark.parametrize(
    ("size", "x", "first"),
    [(50, 0.1, 46), (50, 0.2, 41), (50, 0.4, 31), (33, 0.2, 28), (7, 0.4, 6), (7, 0.1, 8)],
)
def test_worst_fraction_is_the_last_floor_x_p_ranks(size, x, first):
    assert list(worst_positions(size, x)) == list(range(first - 1, size))


def test_neighbouring_ranges_tile_the_population_at_every_size():
    for size in range(2, 120):
        cuts = [0.0, 0.1, 0.3, 0.6, 1.0]
        covered = [p for a, b in itertools.pairwise(cuts) for p in range_positions(size, a, b)]
        assert covered == list(range(size))


def test_ties_in_adjusted_fitness_go_to_the_lower_slot():
    adjusted = np.array([0.5, 0.9, 0.5, 0.9, 0.1, 0.5])
    assert rank_order(adjusted).tolist() == [1, 3, 0, 2, 5, 4]


# -- the schedule on a population ----------------------------------------------------------------


def xor3_core(size: int = 50, seed: int = 1, **schedule):
    """The core of an xor3 run of `size` agents in one species (so f' orders as f), with a
    schedule whose NEAT mutators always change the genomes they are given (every weight is
    mutated), so the slots it returns are the slots it selected."""
    data = load_experiment("xor3").to_dict()
    data["population"]["size"] = size
    data["speciation"]["threshold"] = 1e6
    data["schedule"].update(schedule)
    for section in ("explore_mutation", "exploit_mutation"):
        data[section]["mutate_weight_prob"] = 1.0
    config = config_from_dict(data)
    init, evolution, schedule_rng = seed_streams(seed)
    return make_problem(config).build(init, evolution, schedule_rng)


def set_ranking(core, rng: np.random.Generator) -> list[int]:
    """Give every agent a distinct fitness, all of age ≥ m; return the slots best first."""
    size = core.agents.fitness.shape[0]
    by_rank = [int(s) for s in rng.permutation(size)]
    for rank, slot in enumerate(by_rank):
        core.agents.fitness[slot] = 1.0 - rank / (2 * size)
    core.agents.age[:] = 100
    return by_rank


def genomes(core) -> list:
    return [genome_at(core, slot) for slot in range(core.agents.fitness.shape[0])]


def test_exploit_range_10_30_mutates_ranks_6_to_15_of_50():
    core = xor3_core(50, kind="exploit", exploit_range=[0.1, 0.3])
    by_rank = set_ranking(core, np.random.default_rng(0))
    before = genomes(core)
    changed = schedule(core).tolist()
    assert changed == by_rank[5:15]
    after = genomes(core)
    assert [s for s in range(50) if after[s] != before[s]] == sorted(by_rank[5:15])


def test_the_core_ranks_by_adjusted_fitness_ties_to_the_lower_slot():
    """`rank_by_adjusted_fitness` is `rank_order` of f' = f / |species| (eq. 10)."""
    core = xor3_core(30, seed=2)
    rng = np.random.default_rng(3)
    species = core.species
    assert species.count[0] == 1
    species.ids[1], species.pos[1], species.count[0] = 1, 1, 2  # a second species, of 12
    second = rng.permutation(30)[:12]
    species.of[second] = 1
    species.members[:2] = 18, 12
    fitness = np.round(rng.random(30), 1) * 12  # many ties, within and across species
    core.agents.fitness[:] = fitness
    sizes = np.where(species.of == 1, 12, 18)
    assert rank_by_adjusted_fitness(core).tolist() == rank_order(fitness / sizes).tolist()


@pytest.mark.parametrize("size", [50, 33, 12])
@pytest.mark.parametrize("kind", ["explore", "exploit", "combined", "eda"])
@pytest.mark.parametrize("pairing", [(0.1, [0.0, 0.1]), (0.2, [0.1, 0.3]), (0.4, [0.2, 0.6])])
def test_every_kind_selects_exactly_its_ranks(size, kind, pairing):
    x, (a, b) = pairing
    core = xor3_core(size, kind=kind, explore_fraction=x, exploit_range=[a, b])
    by_rank = set_ranking(core, np.random.default_rng(size))
    changed = schedule(core).tolist()
    explored = by_rank[size - int(round(x * 100)) * size // 100 :]
    exploited = by_rank[int(round(a * 100)) * size // 100 : int(round(b * 100)) * size // 100]
    expected = {
        "explore": explored,
        "exploit": exploited,
        "combined": exploited + explored,  # exploitation runs first
        "eda": exploited,
    }[kind]
    assert changed == expected


def test_protect_young_skips_young_agents_and_the_range_shrinks():
    core = xor3_core(50, kind="exploit", exploit_range=[0.1, 0.3])
    by_rank = set_ranking(core, np.random.default_rng(3))
    young = [by_rank[6], by_rank[9], by_rank[15]]  # ranks 7 and 10 inside [10%, 30%], 16 outside
    core.agents.age[young] = 0
    assert schedule(core).tolist() == [s for s in by_rank[5:15] if s not in young]


def test_protect_young_uses_the_minimum_lifetime():
    core = xor3_core(50, kind="explore", explore_fraction=0.2)
    by_rank = set_ranking(core, np.random.default_rng(5))
    m = core.params.min_lifetime
    core.agents.age[by_rank[-1]] = int(m) - 1  # one tick short: protected
    core.agents.age[by_rank[-2]] = int(m)  # exactly m: old enough
    assert schedule(core).tolist() == by_rank[40:49]


def test_protect_young_off_mutates_young_agents_too():
    core = xor3_core(50, kind="explore", explore_fraction=0.2, protect_young=False)
    by_rank = set_ranking(core, np.random.default_rng(7))
    core.agents.age[:] = 0
    assert schedule(core).tolist() == by_rank[40:]


def test_eda_schedule_builds_its_model_from_the_top_20_percent():
    """The model is the reference EDA mutator's, built from the 10 best of 50 (young ones too)."""
    core = xor3_core(50, kind="eda", exploit_range=[0.2, 0.6])
    by_rank = set_ranking(core, np.random.default_rng(9))
    core.agents.age[by_rank[3]] = 0
    top = genomes(core)
    expected = EDAMutator(power=0.5).build_model(top[s] for s in by_rank[:10])
    schedule(core)
    assert model_to_dict(core.model) == expected.to_dict()
    assert core.model.genomes[0] == 10


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([0.0, 0.05, 0.3, 0.7, 1.0]))
def test_a_gated_eda_pass_mutates_only_agents_of_its_range_in_rank_order(seed, gate):
    """`eda.gate`: the slots changed are a subsequence of the range's, in rank order, each
    once; every other genome is left exactly; gate 0 changes none, and gate 1 changes what the
    ungated pass changes, identically (it draws nothing for the gate)."""
    cores = []
    for g in (gate, 1.0):
        core = xor3_core(50, seed=1 + seed % 7, kind="eda", exploit_range=[0.2, 0.6])
        core = core._replace(passes=core.passes._replace(eda_gate=np.full(2, g)))
        by_rank = set_ranking(core, np.random.default_rng(seed))
        core.schedule_rng.bit_generator.state = np.random.default_rng(seed).bit_generator.state
        cores.append(core)
    before = genomes(cores[0])
    changed = schedule(cores[0]).tolist()
    ungated = schedule(cores[1]).tolist()
    in_range = by_rank[10:30]
    assert len(set(changed)) == len(changed)
    assert changed == [s for s in in_range if s in changed]
    after = genomes(cores[0])
    assert all(after[s] == before[s] for s in range(50) if s not in changed)
    if gate == 0.0:
        assert changed == []
    if gate == 1.0:
        assert changed == ungated and after == genomes(cores[1])


def test_the_gated_eda_experiments_are_the_thesiss_eda_ones_with_table_3s_probability():
    for rank_range in ("0-10", "10-30", "20-60"):
        gated, plain = (
            load_experiment(f"xor3-eda-gated-{rank_range}"),
            load_experiment(f"xor3-eda-{rank_range}"),
        )
        assert plain.eda.gate == 1.0 and gated.eda.gate == TABLE_3.mutate_weight_prob == 0.05
        same = dataclasses.replace(gated, experiment=plain.experiment, eda=plain.eda)
        assert same == plain


def test_incremental_eda_schedule_accumulates_its_model_across_replacements():
    data = load_experiment("xor3-eda-10-30").to_dict()
    data["eda"]["reset"] = False
    init, evolution, schedule_rng = seed_streams(1)
    core = make_problem(config_from_dict(data)).build(init, evolution, schedule_rng)
    core.agents.age[:] = 100
    for _ in range(3):
        schedule(core)
    assert core.model.genomes[0] == 30


def test_schedule_mutates_with_its_own_parameters_and_the_runs_registry():
    """Exploit with table 3's parameters, explore with table 2's; new nodes are the run's."""
    config = load_experiment("xor3-combined-2")
    data = config.to_dict()
    data["explore_mutation"]["add_node_prob"] = 1.0
    init, evolution, schedule_rng = seed_streams(1)
    core = make_problem(config_from_dict(data)).build(init, evolution, schedule_rng)
    net = config.network
    code = ACTIVATION_CODES[net.activation]
    exploit, _ = core.passes.mutation
    assert exploit == mutation_params(TABLE_3, code, net.response, False)
    explore_config = dataclasses.replace(TABLE_2, add_node_prob=1.0)
    assert core.passes.mutation[1] == mutation_params(explore_config, code, net.response, False)
    core.agents.age[:] = 100
    first_new = int(core.registry.next_node[0])
    before = genomes(core)
    changed = schedule(core).tolist()
    after = genomes(core)
    new_nodes = {n for s in changed for n in after[s].nodes if n not in before[s].nodes}
    assert new_nodes and min(new_nodes) >= first_new
    assert max(new_nodes) < core.registry.next_node[0]


def test_no_schedule_by_default():
    core = xor3_core(50)
    assert pass_count(core) == 0 and (core.passes.kind == NO_PASS).all()
    before = genomes(core)
    assert schedule(core).tolist() == [] and genomes(core) == before


def test_mutated_agents_are_rescored_after_each_replacement():
    config = load_experiment("xor3-combined-3")
    run = Run(config.replace(run=RunConfig(reproductions=60)), 2, None)
    run.advance(60)
    table = TruthTable.from_rows(config.task.inputs, config.task.outputs)
    for slot in range(run.size):
        assert run.core.agents.fitness[slot] == table.genome_fitness(genome_at(run.core, slot))


# -- config --------------------------------------------------------------------------------------


def test_exploit_mutation_defaults_are_table_3_and_explore_defaults_the_mutators():
    config = Config()
    assert config.explore_mutation == config.mutation == MutationConfig()
    assert load_experiment("xor3-explore-20").explore_mutation == TABLE_2
    table3 = ("add_node_prob", "add_connection_prob", "remove_connection_prob",
              "mutate_weight_prob", "perturb_weight_dev", "perturb_weight_prob")  # fmt: skip
    for key in table3:
        assert getattr(config.exploit_mutation, key) == getattr(TABLE_3, key), key
    assert config.schedule.kind == "none" and config.schedule.protect_young is True
    assert (config.eda.model_fraction, config.eda.reset) == (0.2, True)


@pytest.mark.parametrize(
    ("section", "key", "value", "shown"),
    [
        ("schedule", "kind", "sometimes", "'sometimes'"),
        ("schedule", "kind", 3, "3"),
        ("schedule", "explore_fraction", 1.5, "1.5"),
        ("schedule", "explore_fraction", -0.1, "-0.1"),
        ("schedule", "explore_fraction", "a", "'a'"),
        ("schedule", "exploit_range", [0.3, 0.1], "[0.3, 0.1]"),
        ("schedule", "exploit_range", [0.1], "[0.1]"),
        ("schedule", "exploit_range", [0.1, 0.2, 0.3], "[0.1, 0.2, 0.3]"),
        ("schedule", "exploit_range", [-0.1, 0.2], "[-0.1, 0.2]"),
        ("schedule", "exploit_range", [0.1, 1.2], "[0.1, 1.2]"),
        ("schedule", "exploit_range", 0.2, "0.2"),
        ("schedule", "protect_young", "yes", "'yes'"),
        ("schedule", "protect_young", 1, "1"),
        ("schedule", "rate", 0.1, "unknown key"),
        ("explore_mutation", "add_node_prob", 1.7, "1.7"),
        ("explore_mutation", "mutate_weight_dev", -1.0, "-1.0"),
        ("explore_mutation", "nope", 1, "unknown key"),
        ("exploit_mutation", "mutate_weight_prob", -1, "-1"),
        ("exploit_mutation", "perturb_weight_dev", "big", "'big'"),
        ("exploit_mutation", "nope", 1, "unknown key"),
        ("eda", "power", 1.5, "1.5"),
        ("eda", "power", -0.1, "-0.1"),
        ("eda", "model_fraction", 0.0, "0.0"),
        ("eda", "model_fraction", 1.5, "1.5"),
        ("eda", "reset", 1, "1"),
        ("eda", "structure", "no", "'no'"),
        ("eda", "nope", 1, "unknown key"),
    ],
)
def test_bad_schedule_values_name_their_key_and_value(section, key, value, shown):
    data = load_experiment("xor3").to_dict()
    data[section][key] = value
    with pytest.raises(ConfigError) as info:
        config_from_dict(data)
    message = str(info.value)
    assert message.startswith(f"{section}.{key}") and shown in message


def test_bad_range_element_names_its_index():
    data = load_experiment("xor3").to_dict()
    data["schedule"]["exploit_range"] = ["a", 0.2]
    with pytest.raises(ConfigError, match=r"^schedule\.exploit_range\[0\]: 'a'"):
        config_from_dict(data)


def test_combined_ranges_that_would_overlap_are_rejected():
    data = load_experiment("xor3").to_dict()
    data["schedule"].update(kind="combined", explore_fraction=0.5, exploit_range=[0.2, 0.6])
    with pytest.raises(ConfigError, match=r"^schedule\.explore_fraction: 0\.5 overlaps"):
        config_from_dict(data)


def test_a_schedule_needs_a_neat_task():
    data = load_experiment("vector-agents").to_dict()
    data["schedule"]["kind"] = "explore"
    with pytest.raises(ConfigError, match=r"^schedule\.kind: 'explore'"):
        config_from_dict(data)


# -- shipped experiments -------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(SCHEDULE_EXPERIMENTS))
def test_shipped_schedule_experiment_is_the_xor3_baseline_plus_its_schedule(name):
    kind, x, rank_range = SCHEDULE_EXPERIMENTS[name]
    config = load_experiment(name)
    baseline = load_experiment("xor3")
    assert config.experiment.name == name and config.experiment.description
    assert config.run == dataclasses.replace(baseline.run, reproductions=5000)
    for section in ("population", "speciation", "mutation", "network", "task"):
        assert getattr(config, section) == getattr(baseline, section)
    assert config.schedule.kind == kind and config.schedule.protect_young
    if x is not None:
        assert config.schedule.explore_fraction == x
    if rank_range is not None:
        assert config.schedule.exploit_range == rank_range
    if kind in ("exploit", "combined"):
        assert config.exploit_mutation == TABLE_3
    if kind == "eda":
        assert config.eda.model_fraction == 0.2


@pytest.mark.parametrize("name", ["xor3-explore-40", "xor3-combined-3"])
def test_40_percent_exploration_uses_table_7(name):
    explore = load_experiment(name).explore_mutation
    table7 = dict(
        add_node_prob=0.01,
        add_connection_prob=0.1,
        remove_connection_prob=0.06,
        mutate_weight_prob=0.6,
        mutate_weight_dev=5.0,
    )
    assert explore == dataclasses.replace(TABLE_2, **table7)


def short(name: str, reproductions: int = 80, **eda) -> Config:
    config = load_experiment(name)
    config = config.replace(run=RunConfig(reproductions=reproductions, checkpoint_every=40))
    if eda:
        config = config.replace(eda=dataclasses.replace(config.eda, **eda))
    return config


@pytest.mark.parametrize("name", sorted(SCHEDULE_EXPERIMENTS))
def test_short_run_of_each_experiment_completes_and_is_deterministic(name):
    first, second = Run(short(name), 3, None), Run(short(name), 3, None)
    first.advance(80)
    second.advance(80)
    assert first.reproductions == 80 or first.solved
    assert first.metrics == second.metrics
    assert first.best_genome == second.best_genome


@pytest.mark.parametrize(
    ("name", "eda"), [("xor3-combined-2", {}), ("xor3-eda-10-30", {"reset": False})]
)
def test_resume_from_a_checkpoint_continues_bit_for_bit(tmp_path: Path, name, eda, run_state):
    config = short(name, 120, **eda)
    straight = Run(config, 4, None)
    straight.advance(120)
    first = Run(config, 4, tmp_path)
    first.advance(60)
    first.write_checkpoint()
    resumed = Run.from_checkpoint(tmp_path / "checkpoint.json")
    resumed.advance(120)
    assert run_state(resumed) == run_state(straight)
    if eda:
        assert straight.checkpoint_state()["schedule"]["eda_model"]["genomes"] > 0
