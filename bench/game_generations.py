"""The thesis's argument for rtNEAT (§2.9), measured: the game's agents under rtNEAT and under
generational NEAT, which replaces every brain at once every m ticks.

Run as `python bench/game_generations.py [--experiment game-circle-100] [--seeds 5]
[--minutes 10] [--out docs/results/neat-vs-rtneat]`. Each (algorithm, seed) is one headless run
of the same experiment, `run.algorithm` its only difference. Writes `OUT/EXPERIMENT.png`: the
median and interquartile band over the seeds of the fraction of agents inside the objective,
every simulated second, per algorithm; and prints a table of the first time at or above 90 %.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

import numpy as np

from rtneat.experiments.registry import load_experiment
from rtneat.tasks.game import run_headless

ALGORITHMS = ("rtneat", "neat")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--experiment", default="game-circle-100")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--out", type=Path, default=Path("docs/results/neat-vs-rtneat"))
    args = parser.parse_args()
    curves: dict[str, list[list[float]]] = {a: [] for a in ALGORITHMS}
    first90: dict[str, list[float | None]] = {a: [] for a in ALGORITHMS}
    seconds: list[float] = []
    for seed in range(1, args.seeds + 1):
        for algorithm in ALGORITHMS:
            config = load_experiment(args.experiment, [f"run.algorithm={algorithm}"])
            ticks = round(args.minutes * 60 * config.game.tick_rate)
            run = run_headless(config, seed=seed, ticks=ticks)
            rate = config.game.tick_rate
            seconds = [row["tick"] / rate for row in run.rows]
            curves[algorithm].append([row["fraction_inside"] for row in run.rows])
            at = None if run.first_tick_90 is None else run.first_tick_90 / rate
            first90[algorithm].append(at)
            print(f"seed {seed} {algorithm}: 90 % inside at {at} s, "
                  f"{run.rows[-1]['fraction_inside']:.2f} at the end", flush=True)  # fmt: skip
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    for algorithm, runs in curves.items():
        n = min(map(len, runs))
        values = np.array([r[:n] for r in runs])
        low, mid, high = np.percentile(values, [25, 50, 75], axis=0)
        label = {"rtneat": "rtNEAT (one brain at a time)",
                 "neat": "generational NEAT (every brain every m ticks)"}[algorithm]  # fmt: skip
        ax.plot(seconds[:n], mid, label=f"{label}, median of {len(runs)} seeds")
        ax.fill_between(seconds[:n], low, high, alpha=0.25)
    ax.axhline(0.9, color="grey", linestyle="--", linewidth=1, label="90 % inside")
    ax.set_xlabel("simulated seconds")
    ax.set_ylabel("fraction of agents inside the circle")
    ax.set_title(f"{args.experiment}: rtNEAT against generational NEAT")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    args.out.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out / f"{args.experiment}.png", dpi=110)
    print(
        "| algorithm | seeds ≥ 90 % inside | median first time ≥ 90 % (s) | final fraction inside |"
    )
    print("|---|---|---|---|")
    for algorithm in ALGORITHMS:
        reached = [t for t in first90[algorithm] if t is not None]
        median = f"{statistics.median(reached):.0f}" if reached else "-"
        final = ", ".join(f"{r[-1]:.2f}" for r in curves[algorithm])
        print(f"| {algorithm} | {len(reached)}/{args.seeds} | {median} | {final} |")


if __name__ == "__main__":
    main()
