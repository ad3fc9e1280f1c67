"""The cost of one evaluation with a Python fitness: `rtneat.evolve` against neat-python 2.0.

Run as `python bench/python_fitness.py [--repeats 3]`. The task is the thesis's XOR3 (eq. 13 over
the 8 rows of table 1) at |P| = 50, with a stop fitness no run reaches, so every birth is one
evaluation. Each library gets the fitness in its own idiom: rtneat one batched
`network.activate(rows)`, neat-python one `net.activate(row)` per row. The cost per evaluation
is the marginal one (two budgets, the difference over the extra evaluations), so start-up and
compilation are left out; the runs of the two libraries alternate, and the ratio compares
figures measured in the same run. The time spent inside rtneat's fitness function is measured
too: what is left is the loop's own cost per evaluation, the callback included. rtneat's built-in
truth-table scoring (compiled, no Python) is shown beside them.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

import rtneat  # noqa: E402
from neat_python_baseline import POPULATION, run_generations  # noqa: E402

ROWS = np.array([[a, b, c] for a in (0, 1) for b in (0, 1) for c in (0, 1)], dtype=float)
WANT = [1.0 if sum(r) == 1 else 0.0 for r in ROWS.tolist()]


class Timed:
    """The XOR3 fitness, summing the seconds spent inside it."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self.calls = 0

    def __call__(self, network: rtneat.Network) -> float:
        start = time.perf_counter()
        outputs = network.activate(ROWS)
        total = 0.0
        for r, want in enumerate(WANT):
            d = want - outputs[r, 0]
            total += math.exp(-(d * d))
        self.seconds += time.perf_counter() - start
        self.calls += 1
        return total / 8


def rtneat_run(reproductions: int, python: bool) -> tuple[float, float, int]:
    """(wall seconds, seconds inside the fitness, evaluations) of one xor3 run."""
    config = rtneat.load_config(
        "xor3",
        {"run.reproductions": reproductions, "run.stop_fitness": 2.0, "run.checkpoint_every": 0},
    )
    fitness = Timed()
    start = time.perf_counter()
    if python:
        rtneat.evolve(config, fitness, seed=1, progress=False)
    else:
        rtneat.run(config, seed=1)
    return time.perf_counter() - start, fitness.seconds, fitness.calls


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--short", type=int, default=1000, help="reproductions of the short run")
    parser.add_argument("--long", type=int, default=4000, help="reproductions of the long run")
    args = parser.parse_args()
    rtneat_run(200, python=True)  # compile or load the core before timing
    rtneat_run(200, python=False)
    extra = args.long - args.short
    generations = (args.short // POPULATION, args.long // POPULATION)
    python_cost, inside_cost, builtin_cost, neat_cost = [], [], [], []
    for _ in range(args.repeats):
        long_run, long_inside, long_calls = rtneat_run(args.long, python=True)
        short_run, short_inside, short_calls = rtneat_run(args.short, python=True)
        python_cost.append((long_run - short_run) / extra)
        inside_cost.append((long_inside - short_inside) / (long_calls - short_calls))
        builtin_cost.append(
            (rtneat_run(args.long, False)[0] - rtneat_run(args.short, False)[0]) / extra
        )
        neat_long = run_generations(generations[1], 1)
        neat_short = run_generations(generations[0], 1)
        neat_cost.append(
            (neat_long - neat_short) / ((generations[1] - generations[0]) * POPULATION)
        )
    ours, inside = statistics.median(python_cost), statistics.median(inside_cost)
    theirs, builtin = statistics.median(neat_cost), statistics.median(builtin_cost)
    print(f"XOR3, |P| = {POPULATION}, marginal cost per evaluation (median of {args.repeats}):")
    print(f"  rtneat.evolve, Python fitness     {ours * 1e6:8.1f} µs "
          f"(inside the fitness {inside * 1e6:.1f} µs, the loop and the callback "
          f"{(ours - inside) * 1e6:.1f} µs)")  # fmt: skip
    print(f"  rtneat run, built-in scoring       {builtin * 1e6:8.1f} µs")
    print(f"  neat-python 2.0 (same machine)     {theirs * 1e6:8.1f} µs")
    print(f"  ratio rtneat.evolve / neat-python  {ours / theirs:8.2f}")


if __name__ == "__main__":
    main()
