"""neat-python 2.0 on a truth table: the baseline process that rtneat's whole runs are timed against.

Run as `python bench/neat_python_baseline.py [--generations 160] [--table xor3|parity4]`: |P| = 50,
the thesis's fitness (eq. 13: mean of exp(−(expected − output)²)), a threshold it cannot reach so
that every generation runs. The config is written to a temp dir. It does not import rtneat, whose
import would be timed with the baseline; `evolution_bench` imports `run_generations` to time the
same loop in-process.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from itertools import product
from pathlib import Path
from typing import Any

POPULATION = 50

NEAT_CONFIG = """
[NEAT]
fitness_criterion     = max
fitness_threshold     = 2.0
pop_size              = {population}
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
num_inputs              = {inputs}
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


def one_hot(num_inputs: int) -> tuple[list[list[float]], list[list[float]]]:
    """The thesis's n-input XOR (table 1): output 1 only when exactly one input is 1."""
    rows = [list(map(float, bits)) for bits in product((0, 1), repeat=num_inputs)]
    return rows, [[1.0 if sum(r) == 1 else 0.0] for r in rows]


def parity(num_inputs: int) -> tuple[list[list[float]], list[list[float]]]:
    """n-input parity: output 1 when an odd number of inputs is 1."""
    rows = [list(map(float, bits)) for bits in product((0, 1), repeat=num_inputs)]
    return rows, [[float(sum(r) % 2)] for r in rows]


TABLES = {"xor3": lambda: one_hot(3), "parity4": lambda: parity(4)}


def neat_config(text: str, seed: int) -> Any:
    """A neat-python 2.0 config from the INI `text` (written to a temp file), seeded."""
    import neat

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "neat.ini"
        path.write_text(text)
        config = neat.Config(
            neat.DefaultGenome,
            neat.DefaultReproduction,
            neat.DefaultSpeciesSet,
            neat.DefaultStagnation,
            str(path),
        )
    config.seed = seed
    return config


def table_evaluator(table: str) -> Any:
    """neat-python's `eval_genomes` for the truth table: eq. 13 of each genome's network."""
    import neat

    inputs, outputs = TABLES[table]()
    rows = [(tuple(x), y[0]) for x, y in zip(inputs, outputs, strict=True)]

    def eval_genomes(genomes: Any, config: Any) -> None:
        for _, genome in genomes:
            net = neat.nn.FeedForwardNetwork.create(genome, config)
            total = 0.0
            for x, want in rows:
                total += math.exp(-((want - net.activate(x)[0]) ** 2))
            genome.fitness = total / len(rows)

    return eval_genomes


def run_generations(generations: int, seed: int, table: str = "xor3") -> float:
    """Seconds of `Population.run` for `generations` generations (config load not included)."""
    import neat

    eval_genomes = table_evaluator(table)
    inputs = TABLES[table]()[0]
    config = neat_config(NEAT_CONFIG.format(population=POPULATION, inputs=len(inputs[0])), seed)
    population = neat.Population(config)
    start = time.perf_counter()
    population.run(eval_genomes, generations)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--generations", type=int, default=160)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--table", choices=sorted(TABLES), default="xor3")
    args = parser.parse_args()
    seconds = run_generations(args.generations, args.seed, args.table)
    print(
        f"neat-python {args.table}: {args.generations} generations × {POPULATION} in {seconds:.2f} s"
    )


if __name__ == "__main__":
    main()
