"""Learning curves on a Gymnasium env: rtneat's shipped experiment over seeds, beside neat-python
2.0 where it runs, each to the same env-step budget and judged by the same verification.

Run as `python bench/gym_curves.py gym-lunarlander [--seeds 5] [--budget 3000000]
[--neat-python lander-example] [--out docs/results/gym]`. Per seed the runs go one after the
other, so a shared machine's load falls on both. For each run it records, after every step of
evolution, the env steps of the evolving episodes so far and the best score so far (a genome's
mean return over its evaluation episodes; a candidate's, over its 100 verification episodes), and
at the end the best genome's mean return over 100 fresh seeded episodes (the run's verified mean
if it was solved). Solved, for both: a genome whose evaluation mean reaches the solve return is
verified on 100 fresh seeded episodes, and the run is solved when their mean reaches it.

Writes `OUT/ENV.csv` (the curves), `OUT/ENV.png` (the median and interquartile band of the best
score against env steps, per side) and `OUT/ENV.md` (the table).
"""

from __future__ import annotations

import argparse
import csv
import multiprocessing
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import Run, warm_up_core
from rtneat.tasks.gym import check_env, solve_return


@dataclass
class Curve:
    side: str
    seed: int
    points: list[tuple[int, float]] = field(default_factory=list)  # (env steps, best so far)
    solved: bool = False
    env_steps: int = 0
    wall_s: float = 0.0
    final_mean: float = float("nan")


def rtneat_curve(name: str, seed: int, budget: int, overrides: list[str]) -> Curve:
    config = load_experiment(name, overrides)
    curve = Curve(name, seed)
    started = time.perf_counter()
    run = Run(config, seed, None)
    task = run.problem.steady_task
    curve.points.append((task.env_steps, run.best_fitness))
    while (
        not run.solved and task.env_steps < budget and run.reproductions < config.run.reproductions
    ):
        run.advance(min(config.run.reproductions, run.reproductions + 50))
        curve.points.append((task.env_steps, run.best_fitness))
    curve.wall_s = time.perf_counter() - started - task.verification.seconds
    curve.solved, curve.env_steps = run.solved, task.env_steps
    curve.final_mean = float(task.summary()["eval_mean_return"])
    task.close()
    return curve


def neat_python_curve(settings: str, env_id: str, seed: int, budget: int) -> Curve:
    from neat_python_gym import run_seed

    curve = Curve(f"neat-python ({settings})", seed)
    outcome = run_seed(seed, env_id, settings=settings, budget=budget, curve=curve.points)
    curve.solved, curve.env_steps, curve.wall_s = outcome.solved, outcome.env_steps, outcome.wall_s
    curve.final_mean = outcome.eval_mean_return
    return curve


def one_run(job: tuple[str, int, argparse.Namespace]) -> Curve:
    kind, seed, args = job
    env_id = load_experiment(args.experiment, args.set).task.env_id
    if kind == "neat-python":
        c = neat_python_curve(args.neat_python, env_id, seed, args.budget)
    elif kind == "generational":
        c = rtneat_curve(args.experiment, seed, args.budget, [*args.set, "run.algorithm=neat"])
        c.side = f"{args.experiment} (run.algorithm = neat)"
    else:
        c = rtneat_curve(args.experiment, seed, args.budget, args.set)
    print(f"seed {seed}: {c.side}: solved={c.solved} {c.env_steps} steps {c.wall_s:.1f} s "
          f"final {c.final_mean:.1f}", flush=True)  # fmt: skip
    return c


def changes(points: list[tuple[int, float]]) -> list[tuple[int, float]]:
    """The points where the best score changed, and the last: the same step function."""
    kept = [p for i, p in enumerate(points) if i == 0 or p[1] != points[i - 1][1]]
    return kept if kept[-1] == points[-1] else [*kept, points[-1]]


def band(curves: list[Curve], grid: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per grid point: the quartiles over the seeds of the best score so far (a run that ended
    keeps its last value)."""
    values = []
    for c in curves:
        steps = np.array([p[0] for p in c.points])
        best = np.array([p[1] for p in c.points])
        at = np.searchsorted(steps, grid, side="right") - 1
        values.append(np.where(at >= 0, best[np.maximum(at, 0)], np.nan))
    q = np.nanpercentile(np.array(values), [25, 50, 75], axis=0)
    return q[0], q[1], q[2]


def plot(
    curves: dict[str, list[Curve]], env_id: str, budget: int, solve: float, path: Path
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = np.linspace(0, budget, 200)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for side, runs in curves.items():
        low, mid, high = band(runs, grid)
        ax.plot(grid, mid, label=f"{side} (median of {len(runs)} seeds)")
        ax.fill_between(grid, low, high, alpha=0.25)
    ax.axhline(solve, color="grey", linestyle="--", linewidth=1, label=f"solved: {solve:g}")
    ax.set_xlabel("env steps of the evolving episodes")
    ax.set_ylabel("best score so far (mean return)")
    ax.set_title(f"{env_id}: median and interquartile band over seeds")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def table(curves: dict[str, list[Curve]], env_id: str, command: str) -> str:
    lines = [f"# {env_id}", "", f"`{command}`", "",
             "| side | solved | median env steps to solve | median wall s to solve | "
             "final 100-episode means, by seed |", "|---|---|---|---|---|"]  # fmt: skip
    for side, runs in curves.items():
        won = [c for c in runs if c.solved]
        steps = f"{statistics.median(c.env_steps for c in won):,.0f}" if won else "-"
        wall = f"{statistics.median(c.wall_s for c in won):.1f}" if won else "-"
        means = ", ".join(f"{c.final_mean:.1f}" for c in runs)
        lines.append(f"| {side} | {len(won)}/{len(runs)} | {steps} | {wall} | {means} |")
    lines += ["", "Env steps count the evolving episodes (verifications apart); wall time "
              "excludes verifying. Each run stops when solved or at the env-step budget. In the "
              "plot, neat-python's best score is its best fitness ever (a mean over its "
              "evaluation episodes); rtneat's follows its agent's mean of all its evaluations, "
              "down too (task.rescore): compare the final 100-episode means."]  # fmt: skip
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("experiment")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--first-seed", type=int, default=1)
    parser.add_argument("--budget", type=int, default=3_000_000, help="env steps a run")
    parser.add_argument("--neat-python", default="", help="settings: lander-example, baseline")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument(
        "--generational",
        action="store_true",
        help="also the experiment with run.algorithm = neat (rtneat's NEAT)",
    )
    parser.add_argument("--jobs", type=int, default=1, help="runs at once (processes)")
    parser.add_argument("--out", type=Path, default=Path("docs/results/gym"))
    args = parser.parse_args()
    config = load_experiment(args.experiment, args.set)
    env_id = config.task.env_id
    warm_up_core(config)
    jobs = []
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        if args.neat_python:
            jobs.append(("neat-python", seed))
        jobs.append(("rtneat", seed))
        if args.generational:
            jobs.append(("generational", seed))
    with ProcessPoolExecutor(args.jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        done = list(pool.map(one_run, [(kind, seed, args) for kind, seed in jobs]))
    curves: dict[str, list[Curve]] = {}
    for c in done:
        curves.setdefault(c.side, []).append(c)
    args.out.mkdir(parents=True, exist_ok=True)
    with (args.out / f"{env_id}.csv").open("w", newline="") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(["side", "seed", "env_steps", "best"])
        for runs in curves.values():
            for c in runs:
                writer.writerows((c.side, c.seed, s, b) for s, b in changes(c.points))
    _, threshold = check_env(env_id, config.task.env_kwargs, config.network.activation)
    solve = solve_return(config.task.solve_return, threshold, env_id) or 0.0
    plot(curves, env_id, args.budget, solve, args.out / f"{env_id}.png")
    command = "python bench/gym_curves.py " + " ".join(
        [args.experiment, f"--seeds {args.seeds}", f"--budget {args.budget}"]
        + ([f"--neat-python {args.neat_python}"] if args.neat_python else [])
        + [f"--set {s}" for s in args.set]
        + (["--generational"] if args.generational else [])
    )
    text = table(curves, env_id, command)
    (args.out / f"{env_id}.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
