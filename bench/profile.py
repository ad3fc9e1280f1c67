"""Where the time of one XOR3 replacement, or of one game tick at 10,000 agents, goes.

Run as `PYTHONPATH=src python bench/profile.py xor3|xor3-compiled|game [--steps N]`.

`xor3` and `game` run the Python path: each part of the loop is wrapped in a timer (a few
hundred ns each, so parts are slightly inflated and the total a little above `make bench`'s
figure) and the table lists milliseconds or microseconds per step and calls per step, largest
first. Parts nest: `replace` contains the speciation and genome operations.

`xor3-compiled` times the compiled loop, which has no timers inside: the whole replacement with
its scoring over `--steps` replacements, then each part called on its own, many times in a
compiled loop, on a copy of the same live population (so the run's state is untouched): per
call, and per replacement where a part runs less than once per replacement.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

from rtneat.evolution.protocol import NeatOps

from rtneat.evolution import rtneat as loop_module
from rtneat.evolution import species as species_module
from rtneat.experiments.problems import TruthTableProblem
from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import Run
from rtneat.game.world import World
from rtneat.jit import warm_up
from rtneat.network.population import PopulationNetwork
from rtneat.tasks import game as game_module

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


def compiled_xor3(steps: int) -> None:
    """The compiled loop's replacement, whole and by part (see the module's docstring)."""
    import numba
    import numpy as np

    from rtneat.evolution import compiled as ec
    from rtneat.genome import row_kernels as rk
    from rtneat.mutation.neat import mutate_row, registry_to_typed
    from rtneat.tasks import compiled as tc

    run = Run(load_experiment("xor3", ["run.stop_fitness=2"]), 1, None)
    run.advance(1_000)
    assert run.compiled is not None, "the compiled loop is not ready"
    table = run.problem.table
    start = time.perf_counter()
    run.advance(1_000 + steps)
    whole = (time.perf_counter() - start) / steps
    live = run.compiled.state()
    connections, splits, counters = registry_to_typed(run.problem.registry)
    copies = {k: v.copy() for k, v in live._asdict().items() if isinstance(v, np.ndarray)}
    copies.update(
        pop=tuple(a.copy() for a in live.pop),
        reps=tuple(a.copy() for a in live.reps),
        model=tuple(a.copy() for a in live.model),
        connections=connections,
        splits=splits,
        counters=counters,
        rng=np.random.default_rng(1),
    )
    s = live._replace(**copies)
    size, species = len(s.fitness), int(s.ints[ec.SPECIES])

    @numba.njit
    def score(s: Any, n: int, inputs: Any, outputs: Any) -> float:
        total = 0.0
        for i in range(n):
            total += tc.row_fitness(s.pop, i % size, inputs, outputs)
        return total

    @numba.njit
    def crossover(s: Any, n: int, inputs: Any, outputs: Any) -> None:
        for i in range(n):
            rk.crossover_row(s.pop, i % size, (i + 1) % size, size, 0.7)

    @numba.njit
    def mutate(s: Any, n: int, inputs: Any, outputs: Any) -> None:
        for i in range(n):
            rk.copy_row(s.pop, i % size, s.pop, size)
            mutate_row(*s.pop[:11], size, s.connections, s.splits, s.counters, s.rng, s.mutation)

    @numba.njit
    def assign(
        s: Any, n: int, inputs: Any, outputs: Any
    ) -> int:  # the child against each representative until one is close
        hits = 0
        for i in range(n):
            for k in range(s.ints[ec.SPECIES]):
                if ec._within(s.pop, i % size, s.reps, k, s.dense, s.floats, s.params):
                    hits += 1
                    break
        return hits

    @numba.njit
    def parent_species(s: Any, n: int, inputs: Any, outputs: Any) -> int:
        total = 0
        for _ in range(n):
            total += ec._parent_species(s.species_ids, s.species_pos, s.species_of, s.fitness,
                                        s.ints, s.rng)  # fmt: skip
        return total

    @numba.njit
    def parents(s: Any, n: int, inputs: Any, outputs: Any) -> int:
        total = 0
        for i in range(n):
            total += ec._parents(s.species_of[i % size], s.species_of, s.fitness, s.params,
                                 s.rng)[0]  # fmt: skip
        return total

    @numba.njit
    def respeciate(
        s: Any, n: int, inputs: Any, outputs: Any
    ) -> None:  # from the same state each time
        species_of, ints = s.species_of.copy(), s.ints.copy()
        for _ in range(n):
            ec.respeciate(s.pop, s.reps, s.species_ids, s.species_pos, s.species_of, s.ints,
                          s.floats, s.params, s.dense, s.rng)  # fmt: skip
            s.species_of[:] = species_of
            s.ints[:] = ints

    every = run.loop.respeciate_every
    parts = [
        ("score the child (row_fitness)", score, 1.0),
        ("crossover (crossover_row)", crossover, 0.75),
        ("mutate (mutate_row)", mutate, 1.0),
        (f"speciate the child (eq. 9 against {species} representatives)", assign, 1.0),
        ("choose the parent species (eq. 12)", parent_species, 1.0),
        ("choose the parents", parents, 1.0),
        (f"re-speciate (every {every} replacements)", respeciate, 1.0 / every),
    ]
    print(f"one replacement with its scoring: {whole * 1e6:.2f} µs (compiled loop, whole runs)")
    for label, part, per_step in parts:
        part(s, 1, table.inputs, table.outputs)
        calls = 2_000
        start = time.perf_counter()
        part(s, calls, table.inputs, table.outputs)
        each = (time.perf_counter() - start) / calls
        print(f"  {label:58s} {each * 1e6:7.2f} µs a call, {each * per_step * 1e6:6.2f} µs a step")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=["xor3", "xor3-compiled", "game"])
    parser.add_argument("--steps", type=int, default=None, help="replacements or ticks timed")
    args = parser.parse_args()
    warm_up(wait=True)
    if args.what == "xor3-compiled":
        compiled_xor3(args.steps or 5_000)
        return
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
