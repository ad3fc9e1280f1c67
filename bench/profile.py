"""Where the time of one XOR3 replacement, or of one game tick at 10,000 agents, goes.

Run as `PYTHONPATH=src python bench/profile.py xor3|game [--steps N]`. Each part of the loop is
wrapped in a timer (a few hundred ns each, so parts are slightly inflated and the total a little
above `make bench`'s figure) and the table lists milliseconds or microseconds per step and calls
per step, largest first. Parts nest: `replace` contains the speciation and genome operations.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

from rtneat.evolution import rtneat as loop_module
from rtneat.evolution import species as species_module
from rtneat.evolution.protocol import NeatOps
from rtneat.experiments import game as game_module
from rtneat.experiments.problems import TruthTableProblem
from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import Run
from rtneat.game.world import World
from rtneat.jit import warm_up
from rtneat.network.population import PopulationNetwork

LOOP_PARTS = [
    (loop_module.RtNeat, "replace"),
    (loop_module.RtNeat, "adjusted_fitness"),
    (loop_module.RtNeat, "_choose_parent_species"),
    (loop_module.RtNeat, "_choose_parents"),
    (NeatOps, "crossover"),
    (NeatOps, "mutate"),
    (species_module.Speciation, "assign"),
    (species_module.Speciation, "respeciate"),
]
XOR_PARTS = [(TruthTableProblem, "evaluate"), (Run, "_record")]
GAME_PARTS = [
    (PopulationNetwork, "activate"),
    (PopulationNetwork, "set_genome"),
    (World, "observe"),
    (World, "step"),
    (loop_module.RtNeat, "tick"),
]


class Timers:
    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)

    def wrap(self, owner: Any, name: str) -> None:
        fn: Callable[..., Any] = getattr(owner, name)
        label = f"{owner.__name__}.{name}"
        clock, seconds, calls = time.perf_counter, self.seconds, self.calls

        def timed(*args: Any, **kwargs: Any) -> Any:
            start = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                seconds[label] += clock() - start
                calls[label] += 1

        setattr(owner, name, timed)

    def reset(self) -> None:
        self.seconds.clear()
        self.calls.clear()

    def report(self, steps: int, seconds: float, unit: str, scale: float) -> None:
        print(f"one step: {seconds / steps * scale:.2f} {unit} (timers on)")
        for label, total in sorted(self.seconds.items(), key=lambda kv: -kv[1]):
            per_step = total / steps * scale
            print(f"  {label:40s} {per_step:9.2f} {unit}  {self.calls[label] / steps:6.2f} calls")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=["xor3", "game"])
    parser.add_argument("--steps", type=int, default=None, help="replacements or ticks timed")
    args = parser.parse_args()
    warm_up(wait=True)
    timers = Timers()
    for owner, name in LOOP_PARTS + (XOR_PARTS if args.what == "xor3" else GAME_PARTS):
        timers.wrap(owner, name)
    if args.what == "xor3":
        run = Run(load_experiment("xor3", ["run.stop_fitness=2"]), 1, None)
        step, warm, steps, unit, scale = run.step, 1_000, args.steps or 5_000, "µs", 1e6
    else:
        config = load_experiment("game-circle-100", [])
        session = game_module.EvolvingGame(config, seed=1, num_agents=10_000)
        step, warm, steps, unit, scale = session.step, 180, args.steps or 600, "ms", 1e3
    for _ in range(warm):
        step()
    timers.reset()
    start = time.perf_counter()
    for _ in range(steps):
        step()
    timers.report(steps, time.perf_counter() - start, unit, scale)


if __name__ == "__main__":
    main()
