"""The speed-up of playing a steady Gymnasium run's episodes on worker processes.

Run as `python bench/gym_workers.py [--experiment gym-lunarlander] [--reproductions 1500]
[--batch 2 8] [--workers 2]`. For each batch size K, the same run (seed 1, K children bred and
scored at once) is timed with `evaluation.workers = 1` (every episode in the run's process, the
baseline) and with the given workers, alternately, `--repeats` times; both do the same work to
the bit (checked: the same metrics), so the ratio is the workers' speed-up alone. Timed: the
whole run in this process, the initial population's scoring included, the workers' start-up
too (the compile is done before timing).
"""

from __future__ import annotations

import argparse
import statistics
import time

from bench_table import print_lines
from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import Run, warm_up_core


def timed(name: str, reproductions: int, batch: int, workers: int) -> tuple[float, list]:
    config = load_experiment(name, [f"run.reproductions={reproductions}",
                                    f"evaluation.batch={batch}",
                                    f"evaluation.workers={workers}"])  # fmt: skip
    started = time.perf_counter()
    run = Run(config, 1, None)
    run.advance(reproductions)
    seconds = time.perf_counter() - started
    run.problem.steady_task.close()
    return seconds, run.metrics


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--experiment", default="gym-lunarlander")
    parser.add_argument("--reproductions", type=int, default=1500)
    parser.add_argument("--batch", type=int, nargs="+", default=[2, 8])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    warm_up_core(load_experiment(args.experiment))
    lines = []
    for batch in args.batch:
        alone, pooled = [], []
        for _ in range(args.repeats):
            seconds, here = timed(args.experiment, args.reproductions, batch, 1)
            alone.append(seconds)
            seconds, there = timed(args.experiment, args.reproductions, batch, args.workers)
            pooled.append(seconds)
            assert here == there, "the workers changed the run"
        a, p = statistics.median(alone), statistics.median(pooled)
        lines.append((f"K = {batch}", f"{a:.1f}", f"{p:.1f}", f"{a / p:.2f}"))
        print(f"K = {batch}: 1 worker {alone}, {args.workers} workers {pooled}", flush=True)
    header = (f"{args.experiment}, {args.reproductions} reproductions", "1 worker s",
              f"{args.workers} workers s", "speed-up")  # fmt: skip
    print_lines(header, lines, ["medians; the same bits with either, so the same work"])


if __name__ == "__main__":
    main()
