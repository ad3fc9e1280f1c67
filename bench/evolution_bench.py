"""Evolution benchmarks: rtNEAT replacement cost against |P|, and XOR3 against neat-python.

- Replacement cost: one `Run.step()` (replacement + scoring the child) of XOR3 at |P| = 50 and
  |P| = 5,000, after warming up; re-speciation every K replacements with K = 5 at |P| = 50 (the
  config) and K scaled with |P| (same re-speciations per agent turnover) at 5,000.
- XOR3 marginal cost: the slope of wall time between a 1,000- and a 6,000-reproduction run
  (|P| = 50, stop fitness unreachable), against neat-python 2.0's own generational NEAT on XOR3
  (pop 50), slope between 20 and 120 generations, per evaluation.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from typing import Any

from rtneat.config import Config
from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import Run, run_experiment
from rtneat.jit import warm_up
from rtneat.tasks.truth_table import parity_one_hot

NEAT_XOR3_CONFIG = """
[NEAT]
fitness_criterion     = max
fitness_threshold     = 2.0
pop_size              = 50
reset_on_extinction   = False
no_fitness_termination = True

[DefaultGenome]
activation_default      = sigmoid
activation_mutate_rate  = 0.0
activation_options      = sigmoid
aggregation_default     = sum
aggregation_mutate_rate = 0.0
aggregation_options     = sum
bias_init_mean          = 0.0
bias_init_stdev         = 1.0
bias_max_value          = 30.0
bias_min_value          = -30.0
bias_mutate_power       = 0.5
bias_mutate_rate        = 0.7
bias_replace_rate       = 0.1
compatibility_disjoint_coefficient = 1.0
compatibility_weight_coefficient   = 0.5
conn_add_prob           = 0.5
conn_delete_prob        = 0.5
enabled_default         = True
enabled_mutate_rate     = 0.01
feed_forward            = True
initial_connection      = full
node_add_prob           = 0.2
node_delete_prob        = 0.2
num_hidden              = 0
num_inputs              = 3
num_outputs             = 1
response_init_mean      = 1.0
response_init_stdev     = 0.0
response_max_value      = 30.0
response_min_value      = -30.0
response_mutate_power   = 0.0
response_mutate_rate    = 0.0
response_replace_rate   = 0.0
weight_init_mean        = 0.0
weight_init_stdev       = 1.0
weight_max_value        = 30
weight_min_value        = -30
weight_mutate_power     = 0.5
weight_mutate_rate      = 0.8
weight_replace_rate     = 0.1

[DefaultSpeciesSet]
compatibility_threshold = 3.0

[DefaultStagnation]
species_fitness_func = max
max_stagnation       = 20
species_elitism      = 2

[DefaultReproduction]
elitism            = 2
survival_threshold = 0.2
"""


def _xor3_config(size: int, reproductions: int, respeciate_every: int | None = None) -> Config:
    overrides = [
        "run.stop_fitness=2",
        f"run.reproductions={reproductions}",
        f"population.size={size}",
        f"population.min_lifetime={12.0 * size / 50}",  # eq. 11 with n = 1, as xor3.toml
    ]
    if respeciate_every is not None:
        overrides.append(f"speciation.respeciate_every={respeciate_every}")
    return load_experiment("xor3", overrides)


def replacement_seconds(
    size: int, replacements: int, respeciate_every: int, seed: int = 1
) -> float:
    """Mean seconds of one `Run.step()` (replace + score: the Python path, which schedules and
    the game use) at |P| = size, after a warm-up."""
    run = Run(_xor3_config(size, 10**9, respeciate_every), seed, None)
    warm = max(respeciate_every, 50)
    for _ in range(warm):
        run.step()
    start = time.perf_counter()
    for _ in range(replacements):
        run.step()
    return (time.perf_counter() - start) / replacements


def compiled_replacement_seconds(
    size: int, replacements: int, respeciate_every: int, seed: int = 1
) -> float:
    """Mean seconds of one replacement (with scoring) in the compiled loop at |P| = size.

    `Run.advance` ends by converting the population back to `Genome` objects; that conversion
    is timed on its own and left out.
    """
    run = Run(_xor3_config(size, 10**9, respeciate_every), seed, None)
    warm = max(respeciate_every, 50)
    run.advance(warm)
    assert run.compiled is not None, "the compiled loop is not ready (warm_up(wait=True))"
    start = time.perf_counter()
    run.advance(warm + replacements)
    took = time.perf_counter() - start
    start = time.perf_counter()
    run.sync()
    return (took - (time.perf_counter() - start)) / replacements


def xor3_run_seconds(reproductions: int, seed: int) -> float:
    config = _xor3_config(50, reproductions)
    start = time.perf_counter()
    run_experiment(config, seed)
    return time.perf_counter() - start


def xor3_marginal_seconds(repeats: int, seeds: tuple[int, ...] = (1, 2, 3)) -> float:
    """Median over seeds of the best-of slope (6,000 − 1,000 reproductions) / 5,000."""
    slopes = []
    for seed in seeds:
        short = min(xor3_run_seconds(1_000, seed) for _ in range(repeats))
        long = min(xor3_run_seconds(6_000, seed) for _ in range(repeats))
        slopes.append((long - short) / 5_000)
    return sorted(slopes)[len(slopes) // 2]


def neat_python_marginal_seconds(repeats: int, seeds: tuple[int, ...] = (1, 2, 3)) -> float | None:
    """neat-python 2.0 on XOR3 (pop 50): slope between 20 and 120 generations, per evaluation."""
    try:
        import neat
    except ImportError:  # the `bench` extra
        return None
    rows, expected = parity_one_hot(3)
    table = [(tuple(r), e[0]) for r, e in zip(rows, expected, strict=True)]

    def eval_genomes(genomes: Any, config: Any) -> None:
        for _, genome in genomes:
            net = neat.nn.FeedForwardNetwork.create(genome, config)
            total = 0.0
            for inputs, want in table:
                out = net.activate(inputs)[0]
                total += math.exp(-((want - out) ** 2))
            genome.fitness = total / len(table)

    with tempfile.NamedTemporaryFile("w", suffix=".ini", delete=False) as f:
        f.write(NEAT_XOR3_CONFIG)
        path = f.name
    try:

        def seconds(generations: int, seed: int) -> float:
            config = neat.Config(
                neat.DefaultGenome,
                neat.DefaultReproduction,
                neat.DefaultSpeciesSet,
                neat.DefaultStagnation,
                path,
            )
            config.seed = seed
            population = neat.Population(config)
            start = time.perf_counter()
            population.run(eval_genomes, generations)
            return time.perf_counter() - start

        slopes = []
        for seed in seeds:
            short = min(seconds(20, seed) for _ in range(repeats))
            long = min(seconds(120, seed) for _ in range(repeats))
            slopes.append((long - short) / (100 * 50))
        return sorted(slopes)[len(slopes) // 2]
    finally:
        os.unlink(path)


def ensure_compiled() -> bool:
    """Wait for the numba kernels (if numba is installed), so the fast path is what is timed."""
    return warm_up(wait=True)
