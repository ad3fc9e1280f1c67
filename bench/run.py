"""Benchmarks against baselines measured in the same process; prints one table.

Run as `python bench/run.py [--quick]`. A benchmark is a function registered with `@benchmark`
that takes the shared `Context` and returns `Row`s; more (XOR replacement cost, game ticks) can be
added by registering them here or in a module imported below.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from bench_table import print_lines
from rtneat.config import MutationConfig
from rtneat.genome import Genome, initial_genome, new_registry
from rtneat.genome.genome import first_hidden_id
from rtneat.genome.store import ACTIVATION_CODES, get_genome, new_store, put_genome, reserve
from rtneat.mutation.neat import MAX_NEW_GENES, MAX_NEW_NODES, mutate_row, mutation_params
from rtneat.network import Network, PopulationNetwork, genome_layout

try:  # the `bench` extra
    from neat.aggregations import sum_aggregation
    from neat.nn import FeedForwardNetwork
except ImportError:  # pragma: no cover - depends on the environment
    FeedForwardNetwork = None

INPUTS, OUTPUTS, CONNECTIONS = 4, 2, 40


class Row(NamedTuple):
    name: str
    figure: float
    unit: str
    baseline_name: str
    baseline: float | None
    higher_is_better: bool = False

    @property
    def ratio(self) -> float | None:
        """How many times better than the baseline (>1: rtneat wins)."""
        if self.baseline is None:
            return None
        return self.figure / self.baseline if self.higher_is_better else self.baseline / self.figure


@dataclass
class Context:
    quick: bool
    seed: int = 0
    notes: list[str] = field(default_factory=list)
    cache: dict[str, Any] = field(default_factory=dict)

    def rng(self, stream: int) -> np.random.Generator:
        return np.random.default_rng([self.seed, stream])

    def genome_pool(self) -> list[Genome]:
        """Distinct feed-forward genomes grown by the NEAT mutator to ~40 enabled connections."""
        if "pool" not in self.cache:
            self.cache["pool"] = grow_genomes(100 if self.quick else 300, self.rng(0))
        return self.cache["pool"]

    def population_genomes(self, agents: int) -> list[Genome]:
        pool = self.genome_pool()
        return [pool[i % len(pool)] for i in range(agents)]


Benchmark = Callable[[Context], list[Row]]
REGISTRY: list[Benchmark] = []


def benchmark(fn: Benchmark) -> Benchmark:
    REGISTRY.append(fn)
    return fn


def grow_genomes(count: int, rng: np.random.Generator) -> list[Genome]:
    """Fully connected initial genomes mutated by the shipped NEAT mutator (`mutate_row`, one
    registry for all) until each has `CONNECTIONS` enabled connections."""
    registry = new_registry(first_hidden_id(INPUTS, OUTPUTS))
    section = MutationConfig(
        add_connection_prob=0.6, add_node_prob=0.2, remove_connection_prob=0.05
    )
    params = mutation_params(section, ACTIVATION_CODES["sigmoid"], 1.0, recurrent=False)
    store = new_store(count, genes=64, nodes=32)
    for row in range(count):
        store = put_genome(
            store, row, initial_genome(INPUTS, OUTPUTS, registry, rng, connected=True)
        )
        while np.count_nonzero(store.enabled[row, : store.conn_count[row]]) < CONNECTIONS:
            # mutate_row checks no room: the caller reserves its growth bound
            store = reserve(
                store,
                int(store.conn_count[row]) + MAX_NEW_GENES,
                int(store.node_count[row]) + MAX_NEW_NODES,
            )
            mutate_row(store, row, registry, rng, params)
    return [get_genome(store, row) for row in range(count)]


def seconds_per_call(fn: Callable[[], object], repeats: int, number: int = 1) -> float:
    """Best of `repeats` timings of `number` calls (after one warm-up call): on a shared machine
    the fastest run is the one least disturbed by other load."""
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - start) / number)
    return min(times)


def neat_sigmoid(z: float) -> float:
    """neat-python's own sigmoid is sigmoid(5z) clamped; this is the house sigmoid as a scalar."""
    if z >= 0:
        return 1.0 / (1.0 + math.exp(-z))
    e = math.exp(z)
    return e / (1.0 + e)


def neat_network(genome: Genome) -> Any:
    """A neat-python 2.0 FeedForwardNetwork computing the same function as `genome`.

    The node evaluations (order, links, weights, responses, zero bias) come from the genome's
    layout (nodes by position); the bias node becomes one more input, fed 1.0, so connection
    counts are identical.
    """
    net = genome_layout(genome)
    order = net.order.tolist()
    if any(int(net.activation[n]) != 0 for n in order):  # 0: sigmoid
        raise ValueError("the neat-python baseline maps sigmoid nodes only")
    evals = [
        (
            n,
            neat_sigmoid,
            sum_aggregation,
            0.0,
            float(net.response[n]),
            [
                (int(net.src[j]), float(net.weight[j]))
                for j in range(net.in_start[n], net.in_start[n + 1])
            ],
        )
        for n in order
    ]
    inputs = [*net.input_nodes.tolist(), *net.bias_nodes.tolist()]
    return FeedForwardNetwork(inputs, net.output_nodes.tolist(), evals)


def neat_population_seconds(ctx: Context, genomes: list[Genome], inputs: np.ndarray) -> float:
    """One activate of every agent's neat-python network, one Python call per agent."""
    pool = ctx.genome_pool()
    if "neat" not in ctx.cache:
        ctx.cache["neat"] = {id(g): neat_network(g) for g in pool}
    networks = [ctx.cache["neat"][id(g)] for g in genomes]
    rows = [[*map(float, x), 1.0] for x in inputs]
    check = np.array([n.activate(r) for n, r in zip(networks[:50], rows[:50], strict=True)])
    ours = PopulationNetwork.from_genomes(genomes[:50]).activate(inputs[:50])
    ctx.notes.append(
        f"neat-python baseline max |Δ output| vs rtneat: {np.abs(check - ours).max():.1e}"
    )

    def run() -> None:
        for network, row in zip(networks, rows, strict=True):
            network.activate(row)

    return seconds_per_call(run, 3 if ctx.quick else 5)


def population_rows(ctx: Context, agents: int) -> list[Row]:
    genomes = ctx.population_genomes(agents)
    inputs = ctx.rng(agents).normal(size=(agents, INPUTS))
    population = PopulationNetwork.from_genomes(genomes)
    ours = seconds_per_call(lambda: population.activate(inputs), 10 if ctx.quick else 30)
    narrow = PopulationNetwork.from_genomes(genomes, dtype=np.float32)  # the game's evaluator
    ours32 = seconds_per_call(lambda: narrow.activate(inputs), 10 if ctx.quick else 30)
    connections = population.num_connections
    neat = None if FeedForwardNetwork is None else neat_population_seconds(ctx, genomes, inputs)
    networks = [Network.from_genome(g) for g in genomes]
    batches = [inputs[i : i + 1] for i in range(agents)]

    def loop() -> None:
        for network, x in zip(networks, batches, strict=True):
            network.activate(x)

    loop_seconds = seconds_per_call(loop, 2 if ctx.quick else 3)
    label = f"population eval N={agents:,}"
    rows = [
        Row(f"{label}: ms/population", ours * 1e3, "ms", "neat-python FFN loop", _ms(neat)),
        Row(
            f"{label} float32: ms/population", ours32 * 1e3, "ms", "neat-python FFN loop", _ms(neat)
        ),
        Row(f"{label}: ms/population", ours * 1e3, "ms", "Network loop", loop_seconds * 1e3),
        Row(
            f"{label}: conn-evals/s",
            connections / ours / 1e6,
            "M/s",
            "neat-python FFN loop",
            None if neat is None else connections / neat / 1e6,
            higher_is_better=True,
        ),
    ]
    drift = np.abs(narrow.activate(inputs) - population.activate(inputs)).max()
    ctx.notes.append(f"N={agents:,}: float32 max |Δ output| vs float64: {drift:.1e}")
    ctx.notes.append(
        f"N={agents:,}: {connections:,} enabled connections ({connections / agents:.1f}/agent), "
        f"one activate = {ours * 60 * 100:.1f}% of a 1/60 s tick"
    )
    return rows


def _ms(seconds: float | None) -> float | None:
    return None if seconds is None else seconds * 1e3


@benchmark
def population_1000(ctx: Context) -> list[Row]:
    return population_rows(ctx, 1_000)


@benchmark
def population_10000(ctx: Context) -> list[Row]:
    return population_rows(ctx, 10_000)


@benchmark
def swap_cost(ctx: Context) -> list[Row]:
    """Brain swap (rtNEAT step 6) into a random slot of a full population."""
    pool = ctx.genome_pool()
    rows = []
    for agents in (1_000, 10_000):
        population = PopulationNetwork.from_genomes(ctx.population_genomes(agents))
        rng = ctx.rng(99)
        swaps = 200 if ctx.quick else 1000
        slots = rng.integers(agents, size=swaps)
        population.activate(np.zeros((agents, INPUTS)))
        start = time.perf_counter()
        for i, slot in enumerate(slots):
            population.set_genome(int(slot), pool[i % len(pool)])
        ours = (time.perf_counter() - start) / swaps
        compile_seconds = seconds_per_call(
            lambda: [Network.from_genome(g) for g in pool[:50]], 3 if ctx.quick else 10
        )
        rows.append(
            Row(
                f"swap N={agents:,}: ms/swap",
                ours * 1e3,
                "ms",
                "Network.from_genome (1 genome)",
                compile_seconds / 50 * 1e3,
            )
        )
    return rows


@benchmark
def replacement_cost(ctx: Context) -> list[Row]:
    """One XOR3 replacement with its scoring, on the core, at |P| = 50 against |P| = 5,000
    (target: ≤ 3× dearer)."""
    from evolution_bench import replacement_seconds

    count = 1_000 if ctx.quick else 5_000
    small = min(replacement_seconds(50, 3 * count, 5) for _ in range(2 if ctx.quick else 3))
    scaled = 5 * 5_000 // 50  # re-speciate at the same per-agent rate as K = 5 at |P| = 50
    big = min(replacement_seconds(5_000, count, scaled) for _ in range(1 if ctx.quick else 2))
    rows = [
        Row("replacement |P|=50: µs/replacement", small * 1e6, "µs", "-", None),
        Row(
            f"replacement |P|=5,000 (K={scaled}): µs/replacement",
            big * 1e6,
            "µs",
            "same at |P|=50",
            small * 1e6,
        ),
    ]
    if not ctx.quick:
        game = min(replacement_seconds(10_000, count, 1_000) for _ in range(2))
        rows.append(
            Row(
                "replacement |P|=10,000 (K=1,000): µs/replacement",
                game * 1e6,
                "µs",
                "same at |P|=50",
                small * 1e6,
            )
        )
        ctx.notes.append(
            f"game scale: eq. 11 gives ~14 replacements/tick at |P|=10,000 (m=180, I=25%): "
            f"{14 * game * 1e3:.2f} ms/tick of the 16.7 ms a 60 ticks/s tick has"
        )
        fixed = replacement_seconds(5_000, count, 5)
        rows.append(
            Row(
                "replacement |P|=5,000 (K=5): µs/replacement",
                fixed * 1e6,
                "µs",
                "same at |P|=50",
                small * 1e6,
            )
        )
    ctx.notes.append(
        f"replacement cost |P|=5,000 / |P|=50 = {big / small:.2f} (target ≤ 3; K scaled to"
        f" {scaled})"
    )
    return rows


@benchmark
def xor3_marginal(ctx: Context) -> list[Row]:
    """XOR3 (|P| = 50) marginal µs per replacement against neat-python's per evaluation."""
    from evolution_bench import neat_python_marginal_seconds, xor3_marginal_seconds

    repeats = 1 if ctx.quick else 2
    seeds = (1,) if ctx.quick else (1, 2, 3)
    ours = xor3_marginal_seconds(repeats, seeds)
    neat = neat_python_marginal_seconds(repeats, seeds)
    if neat is not None:
        ctx.notes.append(
            f"XOR3 marginal: rtneat / neat-python = {ours / neat:.2f} (target ≤ 0.5: rtneat's"
            " µs/replacement, checkpoints included, at most half neat-python's µs/evaluation;"
            " the table's ratio is its inverse, target ≥ 2)"
        )
    return [
        Row(
            "XOR3 |P|=50 marginal: µs/replacement",
            ours * 1e6,
            "µs",
            "neat-python µs/evaluation",
            None if neat is None else neat * 1e6,
        )
    ]


@benchmark
def game_ticks(ctx: Context) -> list[Row]:
    """Headless evolving game at 10,000 and 100,000 agents: ticks/s with eq. 11's replacements
    running (~14 and ~139 a tick), against the same game's world and brains alone (its batched
    brain call and world step, no evolution), measured on the same game."""
    from game_bench import evolving_game_and_baseline

    seconds = 1.0 if ctx.quick else 3.0
    rows = []
    for agents, target in ((10_000, 300), (100_000, 30)):
        ours, alone = evolving_game_and_baseline(agents, seconds)
        ctx.notes.append(f"game target: {agents:,} agents at ≥ {target} ticks/s on one core")
        rows.append(
            Row(
                f"evolving game N={agents:,}: ticks/s",
                ours,
                "ticks/s",
                "its world + brains alone",
                alone,
                higher_is_better=True,
            )
        )
    return rows


def print_table(rows: list[Row], notes: list[str]) -> None:
    header = ("benchmark", "rtneat", "baseline", "baseline figure", "ratio")
    lines = [
        (
            r.name,
            f"{r.figure:,.3f} {r.unit}",
            r.baseline_name,
            "skipped" if r.baseline is None else f"{r.baseline:,.3f} {r.unit}",
            "-" if r.ratio is None else f"{r.ratio:,.1f}x",
        )
        for r in rows
    ]
    print_lines(header, lines, notes)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats (a few minutes)")
    args = parser.parse_args(argv)
    ctx = Context(quick=args.quick)
    sys.path.insert(0, str(Path(__file__).parent))
    from evolution_bench import ensure_compiled

    if ensure_compiled():
        ctx.notes.append("the core and the numba kernels compiled or loaded before timing")
    else:
        ctx.notes.append("numba not installed: numpy fallbacks timed")
    if FeedForwardNetwork is None:
        ctx.notes.append("neat-python is not importable (pip install '.[bench]'): baseline skipped")
    rows: list[Row] = []
    for fn in REGISTRY:
        rows.extend(fn(ctx))
    print_table(rows, ctx.notes)
    return 0


if __name__ == "__main__":
    sys.exit(main())
