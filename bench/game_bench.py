"""Game benchmarks: headless `World.step` ticks/s, with brains, with evolution, and render time.

`benchmarks(quick)` returns rows `(name, value, unit)`; higher is better for `ticks/s`, lower for
`ms/frame` and `ms/tick`. Run `PYTHONPATH=src python bench/game_bench.py [--quick]` to print
them, or `... --breakdown 10000 100000` for only where an evolving game's tick goes at those
sizes (brains, world, fitness and ages, replacements, brain swaps with the schedule), beside the
bare world step of the same size as the baseline measured in the same run.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

import numpy as np

from rtneat.experiments.registry import load_experiment
from rtneat.game.render import render_frame
from rtneat.game.session import evaluate_per_agent, evaluate_shared, random_game_networks
from rtneat.game.world import World
from rtneat.tasks.game import EvolvingGame, min_lifetime_ticks

Row = tuple[str, float, str]


def rate(step: Callable[[], object], seconds: float) -> float:
    """Calls per second of `step`, the best of three runs of about `seconds / 3` each."""
    step()  # warm-up
    best = 0.0
    for _ in range(3):
        count, start = 0, time.perf_counter()
        while (elapsed := time.perf_counter() - start) < seconds / 3:
            step()
            count += 1
        best = max(best, count / elapsed)
    return best


def world_only(n: int, seconds: float, dtype: type = np.float64) -> float:
    world = World(n, dtype=dtype)
    world.reset(seed=0)
    actions = np.random.default_rng(0).normal(0.0, 0.3, (n, 2))
    return rate(lambda: world.step(actions), seconds)


def world_with_shared_brains(n: int, seconds: float, brains: int = 8) -> float:
    """Each tick: `brains` batched network calls (agents grouped by brain) plus the world step."""
    rng = np.random.default_rng(0)
    networks = random_game_networks(brains, rng, 0.5)
    brain_of = rng.integers(brains, size=n)
    world = World(n)
    world.reset(seed=0)
    return rate(lambda: world.step(evaluate_shared(networks, brain_of, world.observe())), seconds)


def world_with_per_agent_brains(n: int, seconds: float) -> float:
    """Each tick: one network call per agent (a Python loop) plus the world step."""
    networks = random_game_networks(n, np.random.default_rng(0), 0.5)
    world = World(n)
    world.reset(seed=0)
    return rate(lambda: world.step(evaluate_per_agent(networks, world.observe())), seconds)


def evolving_game(n: int, seconds: float, overrides: tuple[str, ...] = ()) -> float:
    """`EvolvingGame.step` ticks/s in steady state (after 3.0 s, replacements running): one
    batched brain call, the world step and eq. 11's replacements with their brain swaps."""
    return evolving_game_and_baseline(n, seconds, overrides)[0]


def evolving_game_and_baseline(
    n: int, seconds: float, overrides: tuple[str, ...] = ()
) -> tuple[float, float]:
    """`evolving_game`'s ticks/s, and beside it, on the same game, the ticks/s of its world and
    brains alone (the batched brain call and the world step, no evolution): the most the
    evolving game could reach."""
    config = load_experiment("game-circle-100", list(overrides))
    game = EvolvingGame(config, seed=1, num_agents=n)
    for _ in range(min_lifetime_ticks(config)):
        game.step()
    ticks = rate(game.step, seconds)
    world, brains = game.world, game.brains
    return ticks, rate(lambda: world.step(brains.activate(world.observe())), seconds)


PARTS = ("brains", "world", "fitness and ages", "replacements", "swaps and schedule")


def timed_step(game: EvolvingGame, spent: dict[str, float]) -> None:
    """`EvolvingGame.step` part by part (as it and `Population.tick` run them), with each
    part's time added to `spent`."""
    world, population = game.world, game.population
    clock = time.perf_counter
    t0 = clock()
    actions = population.activate(world.observe())
    t1 = clock()
    world.step(actions)
    t2 = clock()
    population.fitness[:] = world.lifetime_fitness()
    due = population._judge()
    t3 = clock()
    replaced = population._replace(due)
    t4 = clock()
    for change in population._swap_brains(replaced):
        world.respawn_brain(change.slot)
    t5 = clock()
    times = ((t0, t1), (t1, t2), (t2, t3), (t3, t4), (t4, t5))
    for part, (start, end) in zip(PARTS, times, strict=True):
        spent[part] += end - start


def tick_breakdown(n: int, ticks: int, overrides: tuple[str, ...] = ()) -> list[Row]:
    """Milliseconds per tick of each part of an evolving game of `n` agents in steady state
    (after 3.0 s, replacements running), over `ticks` ticks; the bare world step beside it."""
    config = load_experiment("game-circle-100", list(overrides))
    game = EvolvingGame(config, seed=1, num_agents=n)
    for _ in range(min_lifetime_ticks(config)):
        game.step()
    spent = dict.fromkeys(PARTS, 0.0)
    started = time.perf_counter()
    for _ in range(ticks):
        timed_step(game, spent)
    wall = time.perf_counter() - started
    label = f"N={n}" + "".join(f" {o}" for o in overrides)
    rows: list[Row] = [
        (f"tick {label}: {part}", 1000 * spent[part] / ticks, "ms/tick") for part in PARTS
    ]
    rows.append((f"tick {label}: whole", 1000 * wall / ticks, "ms/tick"))
    rows.append((f"evolving game {label}", ticks / wall, "ticks/s"))
    rows.append(
        (f"world.step {label} float32 (baseline)", world_only(n, 1.0, np.float32), "ticks/s")
    )
    return rows


def render_ms(n: int, seconds: float) -> float:
    world = World(n)
    world.reset(seed=0)
    world.positions[:] = np.random.default_rng(0).uniform(0, 1, (n, 2)) * world.size
    return 1000.0 / rate(lambda: render_frame(world, hud="t=0.00s"), seconds)


def benchmarks(quick: bool) -> list[Row]:
    """All game benchmark rows `(name, value, unit)`."""
    seconds = 0.3 if quick else 1.5
    rows: list[Row] = []
    for n in (50, 1_000, 10_000):
        rows.append((f"world.step N={n}", world_only(n, seconds), "ticks/s"))
    rows.append(("world.step N=10000 float32", world_only(10_000, seconds, np.float32), "ticks/s"))
    for n in (50, 1_000, 10_000):
        rows.append(
            (f"world+8 shared brains N={n}", world_with_shared_brains(n, seconds), "ticks/s")
        )
    for n in (50,) if quick else (50, 1_000):
        rows.append(
            (f"world+per-agent brains N={n}", world_with_per_agent_brains(n, seconds), "ticks/s")
        )
    for n in (50, 1_000):
        rows.append((f"evolving game N={n}", evolving_game(n, seconds), "ticks/s"))
    if not quick:
        rows += tick_breakdown(10_000, 200)
        # re-speciating 10,000 genomes every 5 replacements dominates: switch it off
        rows += tick_breakdown(10_000, 200, ("speciation.respeciate_every=0",))
    rows.append(("render_frame N=10000", render_ms(10_000, seconds), "ms/frame"))
    return rows


if __name__ == "__main__":
    if "--breakdown" in sys.argv:
        sizes = [int(a) for a in sys.argv[sys.argv.index("--breakdown") + 1 :]]
        rows = [row for n in sizes for row in tick_breakdown(n, max(3, 300_000 // n))]
    else:
        rows = benchmarks(quick="--quick" in sys.argv)
    for name, value, unit in rows:
        print(f"{name:44s} {value:12.2f} {unit}")
