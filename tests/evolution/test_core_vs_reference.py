"""Whole runs of the shipped core (`rtneat.experiments.runner.Run`) are the dict-based reference
runs (`reference.run.Run`, tests/reference) bit for bit: metrics, genomes, species, registry,
EDA model and every Generator's state, for each kind of run the project ships; also across a
checkpoint and resume, and while the rows grow many times over."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from reference.run import Run as ReferenceRun
from rtneat.config import Config
from rtneat.evolution.core import numpy_sum
from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import Run

SEEDS = (1, 2)

# The reference takes 1-2 ms a replacement (more with a schedule, which mutates and rescores 10
# to 20 genomes after each), so budgets are sized to keep this file near a minute and a half.
CHEAP, SCHEDULED, HEAVY = 1200, 800, 600

# id: (experiment, overrides, reproductions). No run reaches its stop fitness within its budget.
CASES: dict[str, tuple[str, list[str], int]] = {
    "xor3": ("xor3", [], CHEAP),
    "xor2-empty": ("xor2-empty", [], CHEAP),
    "xor3-combined-2": ("xor3-combined-2", [], SCHEDULED),
    "xor3-explore-40-unprotected": ("xor3-explore-40", ["schedule.protect_young=false"], HEAVY),
    "xor3-exploit-0-10": ("xor3-exploit-0-10", [], CHEAP),
    "xor3-eda-10-30": ("xor3-eda-10-30", [], SCHEDULED),
    "xor3-eda-20-60-incremental-half-power": (
        "xor3-eda-20-60",
        ["eda.reset=false", "eda.power=0.5"],
        HEAVY,
    ),
    "xor3-eda-0-10-weights-only": ("xor3-eda-0-10", ["eda.structure=false"], SCHEDULED),
    "xor3-eda-gated-20-60": ("xor3-eda-gated-20-60", [], SCHEDULED),
    "xor3-eda-0-10-gated-half": ("xor3-eda-0-10", ["eda.gate=0.5"], SCHEDULED),
    # rtneat's tuned defaults saturate sigmoids until a fitness of exactly 1.0 is reached, often
    # within the budget: a stop fitness above 1 keeps the whole run.
    "xor3-tuned": ("xor3-tuned", ["run.stop_fitness=1.5"], CHEAP),
    "xor2-tuned": ("xor2-tuned", ["run.stop_fitness=1.5"], CHEAP),
    "xor2-connected-odd": (
        "xor2-connected",
        [
            "mutation.remove_node_prob=0.3",
            "mutation.remove_node_threshold=2",
            "mutation.mutate_state_prob=0.2",
            "mutation.add_node_prob=0.2",
            "population.survival_threshold=1.0",
            "population.crossover_prob=1.0",
            "population.size=12",
            "population.min_lifetime=11",
            "speciation.respeciate_every=3",
        ],
        CHEAP,
    ),
    "xor3-recurrent": ("xor3", ["network.mode=recurrent"], CHEAP),
    # rtneat's own operators: every gene's weight mutated, weights clamped, uniform initial ones.
    "xor3-each-gene-bounded-uniform": (
        "xor3",
        [
            "mutation.weight_mutation=each",
            "mutation.weight_gene_prob=0.5",
            "mutation.weight_bound=2.0",
            "mutation.perturb_weight_dev=0.8",
            "population.initial_weight_distribution=uniform",
            "network.response=4.9",
            "run.stop_fitness=1.5",
        ],
        CHEAP,
    ),
    "xor2-empty-recurrent-combined": (
        "xor2-empty",
        ["network.mode=recurrent", "schedule.kind=combined"],
        SCHEDULED,
    ),
    "xor3-eda-10-30-recurrent": ("xor3-eda-10-30", ["network.mode=recurrent"], SCHEDULED),
    # A fitness of 1 means a point exactly on the circle: the run never stops early.
    "vector-agents": ("vector-agents", ["run.stop_fitness=1.0"], CHEAP),
}


def reference_genomes(run: ReferenceRun) -> list[dict[str, Any]]:
    return [run.problem.encode(genome) for genome in run.loop.genomes]


def assert_same_run(core: Run, reference: ReferenceRun, run_state: Callable[[Any], str]) -> None:
    """Equal bit for bit; the metrics and genomes first, whose differences read best."""
    assert core.reproductions == reference.loop.reproductions
    assert core.metrics == reference.metrics
    assert core.genomes == reference_genomes(reference)
    assert core.best_genome == reference.problem.encode(reference.best_genome)
    assert run_state(core) == run_state(reference)


def config_of(experiment: str, overrides: list[str], reproductions: int) -> Config:
    return load_experiment(experiment, [f"run.reproductions={reproductions}", *overrides])


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_run_of_the_core_is_the_reference_run_bit_for_bit(case: str, run_state) -> None:
    config = config_of(*CASES[case])
    budget = config.run.reproductions
    for seed in SEEDS:
        reference = ReferenceRun(config, seed, None)
        reference.advance(budget)
        core = Run(config, seed, None)
        core.advance(budget)
        assert core.reproductions == budget and not core.solved
        assert_same_run(core, reference, run_state)


@pytest.mark.parametrize(
    ("experiment", "overrides"),
    [
        # The EDA model that lives across replacements goes into the checkpoint and comes back.
        ("xor3-eda-10-30", ["eda.reset=false"]),
        ("vector-agents", ["run.stop_fitness=1.0"]),
    ],
)
def test_a_run_resumed_from_its_checkpoint_is_the_straight_reference_run(
    tmp_path: Path, experiment: str, overrides: list[str], run_state
) -> None:
    config = config_of(experiment, ["run.checkpoint_every=300", *overrides], 700)
    straight = ReferenceRun(config, 4, None)
    straight.advance(700)
    partial = Run(config, 4, tmp_path)
    partial.write_config()
    partial.advance(300)
    partial.write_checkpoint()
    resumed = Run.from_checkpoint(tmp_path / "checkpoint.json")
    assert run_state(resumed) == run_state(partial)
    resumed.advance(700)
    assert_same_run(resumed, straight, run_state)
    if experiment.startswith("xor3-eda"):
        assert straight.checkpoint_state()["schedule"]["eda_model"]["genomes"] > 300


def test_rows_that_grow_many_times_lose_nothing(run_state) -> None:
    """Genomes outgrow the first row width several times over (32 genes to over 128): each
    widening keeps the run exact."""
    config = config_of(
        "xor3",
        ["mutation.add_connection_prob=0.9", "mutation.add_node_prob=0.5", "run.stop_fitness=2.0"],
        600,
    )
    reference = ReferenceRun(config, 3, None)
    reference.advance(600)
    core = Run(config, 3, None)
    widths = [core.core.pop.gene_capacity]
    grow = core.problem.grow

    def counted(state: Any) -> Any:
        grown = grow(state)
        widths.append(grown.pop.gene_capacity)
        return grown

    core.problem.grow = counted  # type: ignore[method-assign]
    core.advance(600)
    assert len(set(widths)) >= 3 and widths[-1] >= 4 * widths[0], widths
    assert_same_run(core, reference, run_state)


def test_compiled_sum_is_numpys_pairwise_sum() -> None:
    """Eq. 12's total and the mean fitness sum as numpy does, so metrics match to the bit."""
    rng = np.random.default_rng(4)
    for n in [*range(1, 40), 127, 128, 129, 255, 256, 300, 1000]:
        values = rng.random(n) * 10.0 ** rng.integers(-3, 4, size=n)
        assert numpy_sum(values) == np.sum(values)
