"""The replacement compiled end to end (`evolution.compiled`, `tasks.compiled`) is the Python
loop bit for bit: genome rows, row crossover and distance, whole runs, switching path mid-run."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import Run
from rtneat.genome.crossover import crossover
from rtneat.genome.distance import compatibility_distance
from rtneat.genome.rows import GenomeRows
from rtneat.jit import loops_ready, warm_up

pytest.importorskip("numba", reason="the compiled loop needs the optional rtneat[fast] extra")

from test_fast_paths import grown_genomes  # noqa: E402  (same directory)


@pytest.fixture(scope="module", autouse=True)
def compiled() -> None:
    warm_up(wait=True)
    assert loops_ready()


def test_genome_rows_give_back_the_genomes_put_in() -> None:
    genomes = grown_genomes(40, np.random.default_rng(1))
    store = GenomeRows(len(genomes), genes=2, nodes=2)  # grows as needed
    for row, genome in enumerate(genomes):
        genome.fitness = None if row % 3 else float(row)
        store.put(row, genome)
    for row, genome in enumerate(genomes):
        got = store.get(row)
        assert got == genome
        assert list(got.connections) == list(genome.connections)  # dict order too
        assert list(got.nodes) == list(genome.nodes)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), equal=st.booleans())
def test_row_crossover_and_distance_are_the_genome_versions(seed: int, equal: bool) -> None:
    from rtneat.genome import row_kernels

    rng = np.random.default_rng(seed)
    genomes = grown_genomes(12, rng)
    store = GenomeRows(len(genomes) + 1)
    store.reserve(  # the compiled loop's promise: room for any child
        2 * max(len(g.connections) for g in genomes), 2 * max(len(g.nodes) for g in genomes)
    )
    for row, genome in enumerate(genomes):
        genome.fitness = 0.5 if equal else float(rng.random())
        store.put(row, genome)
    rows = store.arrays()
    dense = np.full(1 + max(max(g.connections, default=0) for g in genomes), np.nan)
    child_row = len(genomes)
    for a in range(len(genomes)):
        b = (a + 1 + int(rng.integers(len(genomes) - 1))) % len(genomes)
        row_kernels.crossover_row(rows, a, b, child_row, 0.7)
        child = crossover(genomes[a], genomes[b], 0.7)
        got = store.get(child_row)
        assert got == child and list(got.connections) == list(child.connections)
        assert list(got.nodes) == list(child.nodes)
        row_kernels.scatter_weights(rows, b, dense)
        d = row_kernels.dense_distance(rows, a, rows, b, dense, 1.0, 1.0, 0.4)
        row_kernels.clear_weights(rows, b, dense)
        assert d == compatibility_distance(genomes[a], genomes[b], 1.0, 1.0, 0.4)
    assert np.isnan(dense).all()


def test_compiled_sum_is_numpys_pairwise_sum() -> None:
    from rtneat.evolution.compiled import numpy_sum

    rng = np.random.default_rng(4)
    for n in [*range(1, 40), 127, 128, 129, 255, 256, 300, 1000]:
        values = rng.random(n) * 10.0 ** rng.integers(-3, 4, size=n)
        assert numpy_sum(values) == np.sum(values)


def state(run: Run) -> str:
    data: dict[str, Any] = run.checkpoint_state()
    del data["wall_s"]
    return json.dumps(data, sort_keys=True)


def python_only(run: Run) -> Run:
    run.can_compile = lambda: False  # type: ignore[method-assign]
    return run


@pytest.mark.parametrize(
    ("experiment", "overrides"),
    [
        ("xor3", []),
        ("xor2-empty", []),
        ("xor3-combined-2", []),
        ("xor3-explore-40", ["schedule.protect_young=false"]),
        ("xor3-exploit-0-10", []),
        ("xor3-eda-10-30", []),
        ("xor3-eda-20-60", ["eda.reset=false", "eda.power=0.5"]),
        ("xor3-eda-0-10", ["eda.structure=false"]),
        ("xor3-tuned", []),
        (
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
        ),
    ],
)
def test_a_compiled_run_is_the_python_run_bit_for_bit(
    experiment: str, overrides: list[str]
) -> None:
    config = load_experiment(experiment, ["run.reproductions=1500", *overrides])
    for seed in (1, 2):
        plain = python_only(Run(config, seed, None))
        plain.advance(config.run.reproductions)
        fast = Run(config, seed, None)
        fast.advance(config.run.reproductions)
        assert fast.compiled is not None
        assert state(fast) == state(plain)
        assert fast.best_genome == plain.best_genome
        assert fast.loop.genomes == plain.loop.genomes


def test_only_what_the_compiled_loop_knows_runs_there() -> None:
    """Recurrent networks and extra hooks stay on the Python path."""
    assert Run(load_experiment("xor3-combined-1"), 1, None).can_compile()
    assert Run(load_experiment("xor3-eda-10-30"), 1, None).can_compile()
    assert not Run(load_experiment("xor3", ["network.mode=recurrent"]), 1, None).can_compile()
    hooked = Run(load_experiment("xor3"), 1, None)
    hooked.hooks.append(lambda loop, rng: [])
    assert not hooked.can_compile()


def test_changing_path_between_replacements_changes_nothing() -> None:
    config = load_experiment("xor3-combined-2", ["run.stop_fitness=2.0"])
    plain = python_only(Run(config, 5, None))
    plain.advance(900)
    mixed = Run(config, 5, None)
    for budget, python in ((200, False), (450, True), (700, False), (900, True)):
        mixed.can_compile = (lambda: False) if python else (lambda: True)  # type: ignore[method-assign]
        mixed.advance(budget)
    assert state(mixed) == state(plain)


def test_rows_grow_with_the_genomes() -> None:
    """Genomes outgrow the first row width many times over; nothing is lost on the way."""
    config = load_experiment(
        "xor3",
        ["mutation.add_connection_prob=0.9", "mutation.add_node_prob=0.5", "run.stop_fitness=2.0"],
    )
    plain = python_only(Run(config, 3, None))
    plain.advance(600)
    fast = Run(config, 3, None)
    fast.advance(600)
    assert fast.compiled is not None and fast.compiled.pop.gene_capacity > 32
    assert state(fast) == state(plain)
    assert math.isfinite(fast.best_fitness)


def test_a_compiled_run_resumes_its_incremental_eda_model_bit_for_bit(tmp_path) -> None:
    """The EDA model that lives across replacements goes into checkpoints and comes back."""
    config = load_experiment(
        "xor3-eda-10-30", ["eda.reset=false", "run.stop_fitness=2.0", "run.checkpoint_every=300"]
    )
    straight = python_only(Run(config, 4, None))
    straight.advance(700)
    partial = Run(config, 4, tmp_path)
    partial.write_config()
    partial.advance(300)
    assert partial.compiled is not None
    partial.write_checkpoint()
    resumed = Run.from_checkpoint(tmp_path / "checkpoint.json")
    resumed.advance(700)
    assert resumed.compiled is not None
    assert state(resumed) == state(straight)
