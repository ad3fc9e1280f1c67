"""One XOR generation at |P| = 1,000, evaluation included: rtneat's generational NEAT against
neat-python 2.0's at the same |P|, timed in the same process one after the other (issue 22
item 6; the target: at most 10 ms a generation).

Run as `python bench/generation.py [--experiment xor3-tuned] [--population 1000] [--warm 5]
[--generations 30] [--seed 1]`. Each side first makes `--warm` generations (networks grow, and
rtneat's core is compiled or loaded), then each of `--generations` generations is timed on its
own; the medians are printed with their ratio to neat-python's, measured in this same run (the
machine's load moves both). The rtneat side is `run.algorithm = "neat"` on `--experiment`'s
settings (eq. 13 on the thesis's 3-input XOR, stop fitness unreachable); neat-python's is its
own XOR3 config of `bench/neat_python_baseline` with `pop_size = |P|`. rtneat's |P|
steady-state replacements (the same births) are timed too, and each side's mean genes a genome
is printed (the cost follows the networks' size).
"""

from __future__ import annotations

import argparse
import statistics
import time

from neat_python_baseline import NEAT_CONFIG, TABLES, neat_config, table_evaluator
from rtneat.config import Config
from rtneat.experiments.compiling import prepare
from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import GenerationalRun, Run

Timed = tuple[list[float], float]  # milliseconds of each round, mean genes a genome after them


def rtneat_generation_ms(experiment: str, size: int, warm: int, generations: int,
                         seed: int) -> Timed:  # fmt: skip
    """Milliseconds of each generation (breed, speciate, score all |P|, one metrics row)."""
    config = load_experiment(
        experiment,
        [
            "run.algorithm=neat",
            f"population.size={size}",
            "run.stop_fitness=2",
            f"run.reproductions={size * (warm + generations)}",
        ],
    )
    return _rounds_of_births(GenerationalRun, config, warm, generations, seed)


def rtneat_replacements_ms(experiment: str, size: int, warm: int, generations: int,
                           seed: int) -> Timed:  # fmt: skip
    """Milliseconds of each |P| steady-state replacements (rtNEAT, the same births)."""
    config = load_experiment(
        experiment,
        [
            f"population.size={size}",
            "run.stop_fitness=2",
            f"population.min_lifetime={size / 4}",
            f"run.reproductions={size * (warm + generations)}",
        ],
    )
    return _rounds_of_births(Run, config, warm, generations, seed)


def _rounds_of_births(kind: type[Run], config: Config, warm: int, rounds: int,
                      seed: int) -> Timed:  # fmt: skip
    """A run of `kind` (compiled first) after `warm` rounds of |P| births, each of `rounds`
    more timed on its own."""
    prepare(config)
    run = kind(config, seed, None)
    size = run.size
    run.advance(size * warm)
    times = []
    for _ in range(rounds):
        start = time.perf_counter()
        run._evolve(run.reproductions + size)
        times.append(1e3 * (time.perf_counter() - start))
    if run.reproductions != size * (warm + rounds):
        raise RuntimeError(f"the run stopped at {run.reproductions} reproductions")
    return times, float(run.core.pop.conn_count[:size].mean())


def neat_python_generation_ms(size: int, warm: int, generations: int, seed: int) -> Timed:
    """Milliseconds of each neat-python generation (`Population.run(eval, 1)`), eq. 13."""
    import neat

    eval_genomes = table_evaluator("xor3")
    inputs = TABLES["xor3"]()[0]
    config = neat_config(NEAT_CONFIG.format(population=size, inputs=len(inputs[0])), seed)
    population = neat.Population(config)
    population.run(eval_genomes, warm)
    times = []
    for _ in range(generations):
        start = time.perf_counter()
        population.run(eval_genomes, 1)
        times.append(1e3 * (time.perf_counter() - start))
    genomes = population.population.values()
    return times, statistics.mean(len(g.connections) for g in genomes)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--experiment", default="xor3-tuned", help="rtneat's settings")
    parser.add_argument("--population", type=int, default=1000)
    parser.add_argument("--warm", type=int, default=5)
    parser.add_argument("--generations", type=int, default=30)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    size, warm, n, seed, name = (args.population, args.warm, args.generations, args.seed,
                                 args.experiment)  # fmt: skip
    sides = {
        "neat-python 2.0, a generation": neat_python_generation_ms(size, warm, n, seed),
        f"rtneat {name} neat, a generation": rtneat_generation_ms(name, size, warm, n, seed),
        f"rtneat {name} rtNEAT, {size} births": rtneat_replacements_ms(
            name, size, warm, max(1, n // 3), seed
        ),
    }
    baseline = statistics.median(sides["neat-python 2.0, a generation"][0])
    print(f"XOR3, |P| = {size}, evaluation included; median of {n} generations (rtNEAT: "
          f"{max(1, n // 3)} rounds of |P| births) after {warm}")  # fmt: skip
    for label, (times, genes) in sides.items():
        ms = statistics.median(times)
        print(f"  {label:<40} {ms:9.2f} ms  {ms / baseline:8.4f} × neat-python"
              f"  ({genes:.1f} genes a genome)")  # fmt: skip


if __name__ == "__main__":
    main()
