"""The XOR baselines over many seeds (issue: rtneat core), to compare with peers on one protocol.

Run as `python bench/xor_baseline.py [--seeds 30] [--workers 2]`. Prints, for `xor2-connected`, the
solved rate and median reproductions to solve, and for `xor3` the solved rate within its 8000
reproductions and the median best fitness at reproduction 5000. Unsolved runs count at the budget
in the medians. Peers (same protocol, |P| = 50, solved at 0.98): MultiNEAT rtNEAT XOR3 18/20 at a
median 2367, XOR2 20/20 at 1280; C++ rtNEAT XOR3 4/20; neat-python XOR3 1/30 within 5000.
"""

from __future__ import annotations

import argparse
import statistics
import time
from concurrent.futures import ProcessPoolExecutor

from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import run_experiment


def one(job: tuple[str, int, tuple[str, ...]]) -> tuple[str, int, bool, int, float]:
    name, seed, overrides = job
    run = run_experiment(load_experiment(name, list(overrides)), seed)
    at_5000 = [r["best_fitness"] for r in run.metrics if r["reproduction"] <= 5000][-1]
    return name, seed, run.solved, run.reproductions, at_5000


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=30)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--experiments", nargs="+", default=["xor2-connected", "xor3"])
    parser.add_argument("--set", dest="overrides", action="append", default=[])
    args = parser.parse_args()
    jobs = [
        (n, s, tuple(args.overrides)) for n in args.experiments for s in range(1, args.seeds + 1)
    ]
    started = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(one, jobs))
    print(f"{'experiment':<16} {'solved':>8} {'median repro':>13} {'median best@5000':>17}")
    for name in args.experiments:
        rows = [r for r in results if r[0] == name]
        solved = sum(r[2] for r in rows)
        median = statistics.median(r[3] for r in rows)
        best = statistics.median(r[4] for r in rows)
        print(f"{name:<16} {solved:>4}/{len(rows):<3} {median:>13.0f} {best:>17.4f}")
    print(
        f"wall {time.perf_counter() - started:.0f} s, {args.workers} workers {' '.join(args.overrides)}"
    )


if __name__ == "__main__":
    main()
