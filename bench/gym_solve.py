"""A Gymnasium env with a Discrete action over seeds: rtneat's `gym-cartpole` (steady) and
`gym-cartpole-realtime`, their `task.env_id` set to the env (rtneat's defaults, the task and its
budget), beside neat-python 2.0 (|P| = 150, one episode per genome), measured in the same run.

Run as `python bench/gym_solve.py [--env CartPole-v1] [--seeds 10]` (or `make bench-gym`). Per
seed, the three runs go one after another (neat-python, steady, real time), so a shared
machine's load falls on all. Solved, for all three: a genome whose episodes reach the env's
reward threshold (CartPole-v1: 475) is verified on 100 fresh seeded episodes, and the run is
solved when their mean return reaches it.

Counted, the same way for all three: env steps of the evolving episodes (verification episodes
apart), and wall time from the population's creation to the solver's verification, without the
time spent verifying (the same verification costs each side differently: neat-python plays it
one episode at a time, rtneat side by side). The compile of rtneat's core is done before timing.
Ratios are rtneat / neat-python (below 1: rtneat needs less).
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import dataclass
from typing import Any

from bench_table import print_lines
from neat_python_gym import run_seed as neat_python_seed
from rtneat.experiments.gym_realtime import RealtimeGymRun
from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import Run, warm_up_core


@dataclass
class Outcome:
    solved: bool
    env_steps: int
    wall_s: float


OVERRIDES: list[str] = []  # --set, for the rtneat sides


def experiment(name: str, env_id: str) -> Any:
    return load_experiment(name, [f'task.env_id="{env_id}"', *OVERRIDES])


def rtneat_steady(name: str, seed: int, env_id: str) -> Outcome:
    config = experiment(name, env_id)
    started = time.perf_counter()
    run = Run(config, seed, None)
    run.advance(config.run.reproductions)
    task = run.problem.steady_task
    wall = time.perf_counter() - started - task.verification.seconds
    return Outcome(run.solved, task.env_steps, wall)


def rtneat_realtime(name: str, seed: int, env_id: str) -> Outcome:
    config = experiment(name, env_id)
    started = time.perf_counter()
    run = RealtimeGymRun(config, seed, None)
    run.advance(config.run.reproductions)
    wall = time.perf_counter() - started - run.verification.seconds
    return Outcome(run.solved, run.world.env_steps, wall)


def neat_python(seed: int, env_id: str) -> Outcome:
    outcome = neat_python_seed(seed, env_id)
    return Outcome(outcome.solved, outcome.env_steps, outcome.wall_s)


def medians(outcomes: list[Outcome]) -> tuple[int, float | None, float | None]:
    solved = [o for o in outcomes if o.solved]
    if not solved:
        return 0, None, None
    steps = statistics.median(o.env_steps for o in solved)
    return len(solved), steps, statistics.median(o.wall_s for o in solved)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="CartPole-v1")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a config override of the rtneat runs (as rtneat run's --set)",
    )
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=1)
    parser.add_argument("--steady", default="gym-cartpole")
    parser.add_argument("--realtime", default="gym-cartpole-realtime")
    parser.add_argument("--no-realtime", action="store_true", help="steady and neat-python only")
    args = parser.parse_args()
    env = args.env
    OVERRIDES.extend(args.set)
    warm_up_core(experiment(args.steady, env))
    rtneat_steady(args.steady, 0, env)  # the gym path's first calls (and imports) are not timed
    if not args.no_realtime:
        rtneat_realtime(args.realtime, 0, env)
    sides: dict[str, list[Outcome]] = {"neat-python": [], args.steady: []}
    if not args.no_realtime:
        sides[args.realtime] = []
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        sides["neat-python"].append(neat_python(seed, env))
        sides[args.steady].append(rtneat_steady(args.steady, seed, env))
        if not args.no_realtime:
            sides[args.realtime].append(rtneat_realtime(args.realtime, seed, env))
        line = ", ".join(
            f"{name} {'solved' if o[-1].solved else 'NOT solved'} {o[-1].env_steps} steps "
            f"{o[-1].wall_s:.2f} s"
            for name, o in sides.items()
        )
        print(f"seed {seed}: {line}", flush=True)
    _, base_steps, base_wall = medians(sides["neat-python"])
    lines = []
    for name, outcomes in sides.items():
        solved, steps, wall = medians(outcomes)
        steps_ratio = "" if steps is None or not base_steps else f"{steps / base_steps:.2f}"
        wall_ratio = "" if wall is None or not base_wall else f"{wall / base_wall:.2f}"
        lines.append(
            (
                name,
                f"{solved}/{len(outcomes)}",
                "-" if steps is None else f"{steps:,.0f}",
                steps_ratio,
                "-" if wall is None else f"{wall:.2f}",
                wall_ratio,
            )
        )
    header = (env, "solved", "median env steps", "x neat", "median wall s", "x neat")
    notes = [
        "medians over solved seeds; env steps and wall exclude the 100-episode verifications",
        "real time: every brain plays all the time (|P| env steps a tick) and a brain is judged "
        "only after it finishes its episodes, so steps include each brain's waiting",
    ]
    print_lines(header, lines, notes)


if __name__ == "__main__":
    main()
