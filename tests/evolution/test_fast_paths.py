"""The fast paths give exactly the results of the plain ones: same bits, same decisions.

Compiled genome loop vs the dict-based one (eq. 9 distances, bit for bit), the roulette vs
`Generator.choice`, the lean truth-table evaluator vs `compile_genome`, and whole runs with and
without numba producing byte-identical metrics.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rtneat.config import MutationConfig
from rtneat.errors import InvalidGenomeError
from rtneat.evolution.packed import PackedGenomeLoop
from rtneat.evolution.rtneat import roulette
from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import Run
from rtneat.genome import ACTIVATIONS, InnovationRegistry, compatibility_distance, initial_genome
from rtneat.genome.genes import ConnectionGene, NodeGene, NodeType
from rtneat.genome.genome import Genome, Mode, first_hidden_id
from rtneat.jit import numba_enabled, warm_up
from rtneat.mutation import NEATMutator
from rtneat.network import compile_genome
from rtneat.tasks.kernels import python_table_fitness
from rtneat.tasks.truth_table import TruthTable, parity_one_hot

needs_numba = pytest.mark.skipif(not numba_enabled(), reason="numba not installed")
GROWTH = MutationConfig(
    add_connection_prob=0.5,
    remove_connection_prob=0.2,
    add_node_prob=0.2,
    mutate_state_prob=0.1,
    mutate_weight_prob=0.8,
)


def grown_genomes(
    count: int, rng: np.random.Generator, mode: Mode = "feedforward", mixed: bool = False
) -> list[Genome]:
    registry = InnovationRegistry(next_node=first_hidden_id(3, 2))
    genomes = []
    for _ in range(count):
        activation = str(rng.choice(ACTIVATIONS)) if mixed else "sigmoid"
        genome = initial_genome(
            3,
            2,
            registry,
            rng,
            connected=bool(rng.random() < 0.7),
            activation=activation,
            response=float(rng.choice([1.0, 0.5, 4.9])) if mixed else 1.0,
            mode=mode,
        )
        mutator = NEATMutator(
            GROWTH, registry, hidden_activation=str(rng.choice(ACTIVATIONS)) if mixed else "sigmoid"
        )
        for _ in range(int(rng.integers(0, 30))):
            mutator.mutate(genome, rng)
        genomes.append(genome)
    return genomes


@needs_numba
def test_compiled_distance_is_compatibility_distance_bit_for_bit() -> None:
    """δ(a, b) < t exactly when the dict-based δ is: t = δ and t = next float above δ."""
    warm_up(wait=True)
    rng = np.random.default_rng(1)
    genomes = grown_genomes(60, rng)
    loop = PackedGenomeLoop(1.0, 1.0, 0.4, len(genomes))
    for i in range(200):
        a, b = genomes[i % 60], genomes[int(rng.integers(60))]
        d = compatibility_distance(a, b, 1.0, 1.0, 0.4)
        assert loop.labels([a], [b], d)[0] == 1  # not below δ itself: a new species
        assert loop.labels([a], [b], math.nextafter(d, math.inf))[0] == 0


@needs_numba
def test_compiled_genome_loop_gives_the_sequential_labels() -> None:
    warm_up(wait=True)
    rng = np.random.default_rng(2)
    genomes = grown_genomes(80, rng)
    reps = genomes[:3]
    for threshold in (0.3, 0.8, 1.5, 3.0):
        labels = PackedGenomeLoop(1.0, 1.0, 0.4, 80).labels(genomes, reps, threshold)
        founders: list[Genome] = []
        for g, label in zip(genomes, labels.tolist(), strict=True):
            candidates = [*reps, *founders]
            want = next(
                (
                    i
                    for i, r in enumerate(candidates)
                    if compatibility_distance(g, r, 1.0, 1.0, 0.4) < threshold
                ),
                None,
            )
            if want is None:
                founders.append(g)
                want = len(candidates)
            assert label == want


@needs_numba
def test_gene_arrays_follow_in_place_mutation() -> None:
    """Cached arrays are checked against the genes, so mutating a genome in place is seen."""
    warm_up(wait=True)
    rng = np.random.default_rng(3)
    a, b = grown_genomes(2, rng)
    loop = PackedGenomeLoop(1.0, 1.0, 0.4, 2)
    loop.labels([a, b], [b], 0.5)
    NEATMutator(
        MutationConfig(mutate_weight_prob=1.0, mutate_weight_dev=50.0), InnovationRegistry(99)
    ).mutate(a, rng)
    d = compatibility_distance(a, b, 1.0, 1.0, 0.4)
    assert loop.labels([a, b], [b], math.nextafter(d, math.inf))[0] == 0
    assert loop.labels([a, b], [b], d)[0] == 1


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), size=st.integers(1, 12))
def test_roulette_is_generator_choice(seed: int, size: int) -> None:
    weights = np.random.default_rng(seed).random(size) + 1e-3
    p = weights / weights.sum()
    a, b = np.random.default_rng(seed + 1), np.random.default_rng(seed + 1)
    assert roulette(p, a) == int(b.choice(size, p=p))
    assert a.random() == b.random()  # one draw each


@needs_numba
def test_truth_table_kernel_and_python_paths_agree_bit_for_bit() -> None:
    """Mixed activations, responses, disabled genes, dangling nodes, two outputs."""
    warm_up(wait=True)
    rng = np.random.default_rng(4)
    rows, expected = parity_one_hot(3)
    table = TruthTable.from_rows(rows, [[e[0], 1.0 - e[0]] for e in expected])
    columns, wanted = table.inputs.T.tolist(), table.outputs.tolist()
    for genome in grown_genomes(400, rng, mixed=True):
        kernel = table.genome_fitness(genome)
        assert kernel == python_table_fitness(genome, columns, wanted)


@pytest.mark.parametrize("mode", ["feedforward", "recurrent"])
def test_truth_table_genome_fitness_is_the_phenotypes(mode: Mode) -> None:
    """The same function as `compile_genome`'s network (whose matrix products may sum in
    another order: equal to rounding; recurrent genomes go through it, so exactly)."""
    rng = np.random.default_rng(4)
    rows, expected = parity_one_hot(3)
    table = TruthTable.from_rows(rows, [[e[0], 1.0 - e[0]] for e in expected])
    for genome in grown_genomes(400, rng, mode, mixed=True):
        reference = table.fitness(compile_genome(genome))
        if mode == "recurrent":
            assert table.genome_fitness(genome) == reference
        else:
            assert table.genome_fitness(genome) == pytest.approx(reference, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize(
    ("inputs", "outputs", "message"),
    [
        (2, 1, "the genome has 2 inputs and 1 outputs, the truth table 3 and 1"),
        (3, 2, "the genome has 3 inputs and 2 outputs, the truth table 3 and 1"),
    ],
)
def test_truth_table_refuses_a_genome_of_the_wrong_shape(inputs, outputs, message) -> None:
    rows, expected = parity_one_hot(3)
    table = TruthTable.from_rows(rows, expected)
    rng = np.random.default_rng(0)
    registry = InnovationRegistry(next_node=first_hidden_id(inputs, outputs))
    genome = initial_genome(inputs, outputs, registry, rng, connected=True)
    with pytest.raises(ValueError, match=message):
        python_table_fitness(genome, table.inputs.T.tolist(), table.outputs.tolist())
    if warm_up(wait=True):
        with pytest.raises(ValueError, match=message):
            table.genome_fitness(genome)


@needs_numba
def test_truth_table_kernel_refuses_a_cycle() -> None:
    warm_up(wait=True)
    rows, expected = parity_one_hot(2)
    table = TruthTable.from_rows(rows, expected)
    genome = initial_genome(
        2, 1, InnovationRegistry(next_node=4), np.random.default_rng(0), connected=True
    )
    genome.nodes[4] = NodeGene(4, NodeType.HIDDEN)
    genome.nodes[5] = NodeGene(5, NodeType.HIDDEN)
    genome.connections[10] = ConnectionGene(10, 4, 5, 1.0)
    genome.connections[11] = ConnectionGene(11, 5, 4, 1.0)
    genome.connections[12] = ConnectionGene(12, 5, 3, 1.0)
    with pytest.raises(InvalidGenomeError, match="cycle"):
        table.genome_fitness(genome)


def _metrics(tmp: Path, env: dict[str, str]) -> str:
    out = tmp / env.get("RTNEAT_NO_NUMBA", "0")
    args = ["run", "xor3", "--seed", "3", "--out", str(out), "--quiet"]
    args += ["--set", "run.reproductions=600", "--set", "run.stop_fitness=2"]
    subprocess.run([sys.executable, "-m", "rtneat", *args], check=True, env=env)
    return (out / "metrics.csv").read_text()


@needs_numba
def test_runs_with_and_without_numba_write_identical_metrics(tmp_path: Path) -> None:
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).parents[2] / "src"))
    with_numba = _metrics(tmp_path, {**env, "RTNEAT_NO_NUMBA": "0"})
    without = _metrics(tmp_path, {**env, "RTNEAT_NO_NUMBA": "1"})
    assert with_numba == without


def test_switching_the_genome_loop_off_mid_run_changes_nothing() -> None:
    """The compiled loop may become ready at any replacement: either path, the same run."""
    config = load_experiment("xor3", ["run.stop_fitness=2", "population.size=30"])
    warm_up(wait=True)
    a, b = Run(config, 5, None), Run(config, 5, None)
    for i in range(400):
        if i == 150:
            b.loop.speciation.genome_loop = None
        a.step()
        b.step()
    assert a.metrics == b.metrics
    assert a.loop.genomes == b.loop.genomes
    assert a.loop.species_of.tolist() == b.loop.species_of.tolist()


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), size=st.integers(1, 300), levels=st.integers(1, 6))
def test_ranked_slots_are_the_stable_sort_by_fitness(seed: int, size: int, levels: int) -> None:
    from rtneat.evolution.rtneat import ranked_slots

    rng = np.random.default_rng(seed)
    members = np.sort(rng.choice(1000, size=size, replace=False))
    fitness = rng.integers(0, levels, size=size) / levels  # many ties
    want = sorted(members.tolist(), key=lambda s: -fitness[members.tolist().index(s)])
    assert list(ranked_slots(members, fitness, range(size))) == want
    i, j = rng.integers(size, size=2).tolist()  # two ranks at once, in either order, or equal
    assert ranked_slots(members, fitness, [i, j]) == (want[i], want[j])
