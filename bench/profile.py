"""Where the time of one XOR3 replacement, or of one game tick at 10,000 agents, goes.

Run as `python bench/profile.py xor3|game [--steps N] [--agents N]`.

`xor3` times the compiled core, which has no timers inside: first whole replacements with
their scoring (`Run.advance` over `--steps`), then each part of a replacement called on its own
by a small compiled loop over the live population (the run is used up by it): µs a call, and
µs a replacement where a part runs less than once a replacement (re-speciation). The parts are
the core's own functions, so their sum is close to the whole, less the loop's bookkeeping
(ticks, the best genome, metrics) and plus what a part's loop changes (a breed's child row).

`game` runs the session's Python edge with a timer around each part (a few hundred ns each)
and lists milliseconds per tick and calls per tick, largest first (`--agents`, 10,000 unless
told).
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

import numpy as np

from rtneat.evolution.core import (
    breed,
    choose_parents_scan,
    has_room,
    parent_species_scan,
    worst_eligible_scan,
)
from rtneat.evolution.speciation import assign, remove, respeciate
from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import Run, warm_up_core
from rtneat.game.world import World
from rtneat.jit import Compiled, jit
from rtneat.network.population import PopulationNetwork
from rtneat.tasks import game as game_module
from rtneat.tasks.realtime import Population
from rtneat.tasks.steady_state import score

GAME_PARTS = [
    (PopulationNetwork, "activate"),
    (PopulationNetwork, "set_row"),
    (World, "observe"),
    (World, "step"),
    (World, "lifetime_fitness"),
    (World, "respawn_brain"),
    (Population, "_judge"),
    (Population, "_replace"),
    (Population, "_swap_brains"),
    (Population, "_apply_schedule"),
]


class Timers:
    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)

    def wrap(self, owner: Any, name: str) -> None:
        fn: Callable[..., Any] = getattr(owner, name)
        label = f"{owner.__name__.rsplit('.', 1)[-1]}.{name}"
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


# -- the core's parts, each in a compiled loop of n calls `(core, task, n, extra) -> calls
# done`; a loop stops early when the next call might not fit the stores (the caller grows the
# core). `extra` is an int64 array: the parents to breed, or where a result is summed so that
# the compiler cannot drop a call.


@jit
def time_worst_eligible(core: Any, task: Any, n: int, sink: Any) -> int:
    for _ in range(n):
        sink[0] += worst_eligible_scan(core.agents, core.species, core.params)
    return n


@jit
def time_parent_species(core: Any, task: Any, n: int, sink: Any) -> int:
    for _ in range(n):
        sink[0] += parent_species_scan(core.species, core.agents.fitness, core.rng)
    return n


@jit
def time_parents(core: Any, task: Any, n: int, sink: Any) -> int:
    count = core.species.count[0]
    for i in range(n):
        sid = core.species.ids[i % count]
        fitness = core.agents.fitness
        sink[0] += choose_parents_scan(sid, core.species, fitness, core.params, core.rng)[0]
    return n


@jit
def parent_table(core: Any, rows: int) -> Any:
    """`rows` parent choices as replacements make them (eq. 12, then the parents): one or
    two slots a row, -1 where there is no second."""
    table = np.full((rows, 2), -1, dtype=np.int64)
    for i in range(rows):
        sid = parent_species_scan(core.species, core.agents.fitness, core.rng)
        parents = choose_parents_scan(sid, core.species, core.agents.fitness, core.params, core.rng)
        table[i, : parents.shape[0]] = parents
    return table


@jit
def time_breed(core: Any, task: Any, n: int, table: Any) -> int:
    """Crossover or copy, mutation and the sorted view, into row |P| (the best genome's)."""
    child = core.agents.fitness.shape[0]
    for i in range(n):
        if not has_room(core, 0):
            return i
        row = table[i % table.shape[0]]
        breed(core, row[:1] if row[1] < 0 else row, child)
    return n


@jit
def time_assign(core: Any, task: Any, n: int, sink: Any) -> int:
    """A slot leaves its species and is speciated again (eq. 9 against representatives)."""
    size = core.agents.fitness.shape[0]
    for i in range(n):
        if not has_room(core, 0):
            return i
        slot = i % size
        remove(slot, core.species)
        assign(core.pop, slot, core.species, core.params, core.dense, 0)
    return n


@jit
def time_respeciate(core: Any, task: Any, n: int, sink: Any) -> int:
    for i in range(n):
        if not has_room(core, 0):
            return i
        respeciate(core.pop, core.species, core.params, core.dense, core.rng)
    return n


@jit
def time_score(core: Any, task: Any, n: int, sink: Any) -> int:
    size = core.agents.fitness.shape[0]
    for i in range(n):
        if not score(core, i % size, task):
            return i
    return n


def seconds_a_call(run: Run, part: Callable[..., int], calls: int, extra: Any) -> float:
    """Best of three timings of `calls` calls of `part` on the run's core (after one call that
    compiles or loads it), growing the core whenever the part stops for room. The part is
    called through its compiled entry point (`Compiled`): through the dispatcher each call
    would first type the core, milliseconds, which spread over the calls added several µs to
    every part."""
    task = run.problem.task
    call = Compiled(part)

    def batch(n: int) -> float:
        done, took = 0, 0.0
        while done < n:
            start = time.perf_counter()
            done += call(run.core, task, n - done, extra)
            took += time.perf_counter() - start
            if done < n:
                run.core = run.problem.grow(run.core)
                call.retype()
                call(run.core, task, 0, extra)  # typed again, outside the timing
        return took / n

    call(run.core, task, 0, extra)
    return min(batch(calls) for _ in range(3))


def profile_xor3(steps: int) -> None:
    """The core's replacement, whole and by part (see the module's docstring)."""
    run = Run(load_experiment("xor3", ["run.stop_fitness=2"]), 1, None)
    run.advance(1_000)
    start = time.perf_counter()
    run.advance(1_000 + steps)
    whole = (time.perf_counter() - start) / steps
    species = int(run.core.species.count[0])
    every = run.config.speciation.respeciate_every
    sink = np.zeros(1, dtype=np.int64)
    parts: list[tuple[str, Callable[..., int], float, Any]] = [
        ("worst eligible (step 2, eq. 10)", time_worst_eligible, 1.0, sink),
        ("parent species (eq. 12)", time_parent_species, 1.0, sink),
        ("parents (top survival_threshold)", time_parents, 1.0, sink),
        ("breed (crossover or copy, mutate)", time_breed, 1.0, parent_table(run.core, 256)),
        (f"remove + assign (eq. 9, {species} species)", time_assign, 1.0, sink),
        ("score the child (eq. 13)", time_score, 1.0, sink),
        (f"re-speciate (every {every} replacements)", time_respeciate, 1.0 / every, sink),
    ]
    print(f"one replacement with its scoring: {whole * 1e6:.2f} µs (whole, `Run.advance`)")
    total = 0.0
    for label, part, per_step, extra in parts:
        calls = 200 if part is time_respeciate else 2_000
        each = seconds_a_call(run, part, calls, extra)
        total += each * per_step
        print(f"  {label:44s} {each * 1e6:8.2f} µs a call {each * per_step * 1e6:8.2f} µs a step")
    print(f"  {'sum of the parts':44s} {'':19s} {total * 1e6:8.2f} µs a step")


def profile_game(steps: int, agents: int) -> None:
    timers = Timers()
    for owner, name in GAME_PARTS:
        timers.wrap(owner, name)
    config = load_experiment("game-circle-100", [])
    session = game_module.EvolvingGame(config, seed=1, num_agents=agents)
    for _ in range(180):
        session.step()
    timers.reset()
    start = time.perf_counter()
    for _ in range(steps):
        session.step()
    timers.report(steps, time.perf_counter() - start, "ms", 1e3)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=["xor3", "game"])
    parser.add_argument("--steps", type=int, default=None, help="replacements or ticks timed")
    parser.add_argument("--agents", type=int, default=10_000, help="the game's agents")
    args = parser.parse_args()
    if args.what == "xor3":
        warm_up_core(load_experiment("xor3"))
        profile_xor3(args.steps or 5_000)
    else:
        profile_game(args.steps or 600, args.agents)


if __name__ == "__main__":
    main()
