"""Game convergence over seeds: share of seeds with ≥ 90 % of agents inside within a budget.

`PYTHONPATH=src python bench/game_convergence.py [--seeds 10] [--ticks 36000] [--jobs 2] NAME...`
prints, per experiment, how many seeds reached ≥ 90 % inside within the budget (10 simulated
minutes by default), the median and range of the simulated time to get there, and the share of
agents inside at the end of the runs that did not. Each run stops once it converges.
"""

from __future__ import annotations

import argparse
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

from rtneat.experiments.registry import load_experiment
from rtneat.tasks.game import run_headless


@dataclass(frozen=True)
class Outcome:
    experiment: str
    seed: int
    first_tick_90: int | None
    final_inside: float
    late_inside: float  # mean share inside over the last minute simulated
    ticks_per_s: float


def one_run(experiment: str, seed: int, ticks: int, overrides: tuple[str, ...]) -> Outcome:
    config = load_experiment(experiment, list(overrides))
    run = run_headless(config, seed=seed, ticks=ticks, stop_at_90=True)
    summary = run.summary()
    late = [row["fraction_inside"] for row in run.rows[-60:]]
    return Outcome(
        experiment,
        seed,
        summary.first_tick_90,
        summary.fraction_inside,
        sum(late) / len(late),
        summary.ticks_per_s or 0.0,
    )


def report(experiment: str, outcomes: list[Outcome], ticks: int, tick_rate: int = 60) -> str:
    reached = sorted(o.first_tick_90 for o in outcomes if o.first_tick_90 is not None)
    failed = [o for o in outcomes if o.first_tick_90 is None]
    text = f"{experiment:32s} {len(reached)}/{len(outcomes)} seeds ≥90% within {ticks} ticks"
    if reached:
        median = statistics.median(reached) / tick_rate
        text += (
            f", median {median:.0f} s (range {reached[0] / tick_rate:.0f}–"
            f"{reached[-1] / tick_rate:.0f} s)"
        )
    if failed:
        late = statistics.mean(o.late_inside for o in failed)
        text += f"; the others average {late:.0%} inside over their last minute"
    speed = statistics.median(o.ticks_per_s for o in outcomes)
    return text + f"; {speed:.0f} ticks/s"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("experiments", nargs="+")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=1)
    parser.add_argument("--ticks", type=int, default=36_000)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--set", dest="overrides", action="append", default=[])
    args = parser.parse_args()
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    started = time.perf_counter()
    with ProcessPoolExecutor(args.jobs) as pool:
        futures = {
            name: [
                pool.submit(one_run, name, seed, args.ticks, tuple(args.overrides))
                for seed in seeds
            ]
            for name in args.experiments
        }
        for name, runs in futures.items():
            outcomes = [f.result() for f in runs]
            print(report(name, outcomes, args.ticks), flush=True)
            for o in outcomes:
                print(
                    f"    seed {o.seed}: first_tick_90 {o.first_tick_90} final {o.final_inside:.2f}"
                )
    print(f"wall {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
