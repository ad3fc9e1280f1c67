"""Whole generational runs of the shipped core (`rtneat.experiments.runner.GenerationalRun`)
are the dict-based reference's (`reference.generational`) bit for bit: metrics, genomes,
species, registry, the lineage records and every Generator's state; also across a checkpoint
and resume.
Stagnation and interspecies mating are exercised where the cases say so."""

from __future__ import annotations

from pathlib import Path

import pytest

from reference.generational import GenerationalRun as ReferenceRun
from rtneat.config import Config
from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import GenerationalRun

SEEDS = (1, 2)

# id: (experiment, overrides, births). The reference takes about 0.1 ms a birth; no run reaches its
# stop fitness within its budget.
CASES: dict[str, tuple[str, list[str], int]] = {
    "xor3": ("xor3", [], 1500),
    "xor3-tuned": ("xor3-tuned", ["run.stop_fitness=1.5"], 2000),
    # Small species, stagnation after 3 generations, many children of two species.
    "xor2-empty-stagnant-interspecies": (
        "xor2-empty",
        [
            "neat.stagnation=3",
            "neat.elitism_min_size=2",
            "neat.interspecies_mating_rate=0.3",
            "population.target_species=6",
        ],
        1500,
    ),
    "xor3-combined-2": ("xor3-combined-2", [], 800),
    "xor3-eda-10-30-incremental": ("xor3-eda-10-30", ["eda.reset=false"], 800),
    # An odd |P| (the budget is not a whole number of generations), recurrent genomes.
    "xor3-recurrent-13": (
        "xor3",
        ["network.mode=recurrent", "population.size=13", "speciation.threshold=0.3"],
        1000,
    ),
}
STAGNANT = "xor2-empty-stagnant-interspecies"


def config_of(experiment: str, overrides: list[str], births: int) -> Config:
    return load_experiment(
        experiment, ["run.algorithm=neat", f"run.reproductions={births}", *overrides]
    )


def assert_same_run(core: GenerationalRun, reference: ReferenceRun, run_state) -> None:
    assert core.reproductions == reference.loop.reproductions
    assert core.metrics == reference.metrics
    assert core.genomes == [reference.problem.encode(g) for g in reference.loop.genomes]
    assert core.best_genome == reference.problem.encode(reference.best_genome)
    assert run_state(core) == run_state(reference)


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_generational_run_of_the_core_is_the_reference_run_bit_for_bit(case, run_state):
    config = config_of(*CASES[case])
    budget = config.run.reproductions
    size = config.population.size
    for seed in SEEDS:
        reference = ReferenceRun(config, seed, None)
        reference.advance(budget)
        core = GenerationalRun(config, seed, None)
        core.advance(budget)
        assert core.reproductions == budget // size * size and not core.solved
        assert [row["generation"] for row in core.metrics] == list(range(budget // size + 1))
        assert_same_run(core, reference, run_state)
        if case == STAGNANT:  # the paths under test were taken
            assert reference.loop.stagnant > 0 and reference.loop.interspecies > 0


def test_a_generational_run_resumed_from_its_checkpoint_is_the_straight_reference_run(
    tmp_path: Path, run_state
) -> None:
    overrides = ["run.checkpoint_every=200", *CASES[STAGNANT][1]]
    config = config_of("xor2-empty", overrides, 800)
    straight = ReferenceRun(config, 4, None)
    straight.advance(800)
    partial = GenerationalRun(config, 4, tmp_path)
    partial.write_config()
    partial.advance(300)
    partial.write_checkpoint()
    resumed = GenerationalRun.from_checkpoint(tmp_path / "checkpoint.json")
    assert run_state(resumed) == run_state(partial)
    resumed.advance(800)
    assert_same_run(resumed, straight, run_state)


def test_stores_that_grow_between_a_generation_and_its_schedule_lose_nothing(run_state):
    """Genomes outgrow the rows several times over, once at least while a generation's
    schedule was still due (it runs first when the loop resumes): each keeps the run exact."""
    config = config_of(
        "xor3-explore-40",
        [
            "mutation.add_connection_prob=0.9",
            "mutation.add_node_prob=0.5",
            "explore_mutation.add_node_prob=0.5",
            "explore_mutation.add_connection_prob=0.9",
            "run.stop_fitness=2.0",
        ],  # fmt: skip
        600,
    )
    reference = ReferenceRun(config, 3, None)
    reference.advance(600)
    core = GenerationalRun(config, 3, None)
    widths, pending = [core.core.pop.gene_capacity], []
    grow = core.problem.grow

    def counted(state):
        pending.append(int(core.lineage.pending[0]))
        grown = grow(state)
        widths.append(grown.pop.gene_capacity)
        return grown

    core.problem.grow = counted
    core.advance(600)
    assert len(set(widths)) >= 3 and 1 in pending, (widths, pending)
    assert_same_run(core, reference, run_state)
