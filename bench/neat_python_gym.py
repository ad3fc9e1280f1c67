"""neat-python 2.0 on a Gymnasium env with a Discrete action: the baseline `bench/gym_solve.py`
runs beside rtneat.

Run as `python bench/neat_python_gym.py [--env CartPole-v1] [--seeds 10]`. |P| = 150, one
episode per genome (its return is the fitness), actions by argmax of one output per action; the
other settings are the truth-table baseline's (`neat_python_baseline.py`), its fitness threshold
unused (stopped here). Solved as rtneat's gym tasks are: as soon as a genome's episode return
reaches the env's reward threshold (CartPole-v1: 475, Acrobot-v1: -100) it is verified on 100
fresh seeded episodes, and the run is solved when their mean return reaches it. Verification is
checked after every genome (not once a generation), so neat-python stops as early as it can.

Counted: env steps of the evolving episodes (not the verification's), and wall time from the
population's creation to the solving genome's evaluation, without the time spent verifying (the
same rule as rtneat's figures). It does not import rtneat.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from neat_python_baseline import NEAT_CONFIG as BASE_CONFIG
from neat_python_baseline import neat_config

POPULATION = 150
GENERATIONS = 100  # a budget of 15,000 episodes
VERIFY_EPISODES = 100


def env_config(inputs: int, outputs: int) -> str:
    """The truth-table baseline's settings (neat_python_baseline.py), with the env's outputs."""
    return BASE_CONFIG.replace(
        "num_outputs             = 1", f"num_outputs             = {outputs}"
    )


@dataclass
class Outcome:
    solved: bool
    env_steps: int  # of the evolving episodes
    wall_s: float  # population created to solver evaluated, verification excluded
    verify_s: float
    evaluations: int
    eval_mean_return: float


class Solved(Exception):
    """Raised from inside `eval_genomes` to stop `Population.run` at the solving genome."""


def episode(env: Any, net: Any, seed: int) -> tuple[float, int]:
    observation, _ = env.reset(seed=seed)
    total, steps = 0.0, 0
    while True:
        outputs = net.activate(np.ravel(observation).tolist())
        observation, reward, terminated, truncated, _ = env.step(int(np.argmax(outputs)))
        total += float(reward)
        steps += 1
        if terminated or truncated:
            return total, steps


def run_seed(seed: int, env_id: str = "CartPole-v1") -> Outcome:
    import gymnasium as gym
    import neat

    env = gym.make(env_id)
    inputs, outputs = int(np.prod(env.observation_space.shape)), int(env.action_space.n)
    config = neat_config(env_config(inputs, outputs).format(population=POPULATION, inputs=inputs),
                         seed)  # fmt: skip
    threshold = float(env.spec.reward_threshold)
    train_rng, verify_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2)
    )
    state = {"steps": 0, "verify_s": 0.0, "evaluations": 0, "eval": float("nan")}

    def verify(net: Any) -> float:
        started = time.perf_counter()
        seeds = verify_rng.integers(0, 2**31, size=VERIFY_EPISODES)
        mean = float(np.mean([episode(env, net, int(s))[0] for s in seeds]))
        state["verify_s"] += time.perf_counter() - started
        return mean

    def eval_genomes(genomes: Any, config: Any) -> None:
        for _, genome in genomes:
            net = neat.nn.FeedForwardNetwork.create(genome, config)
            total, steps = episode(env, net, int(train_rng.integers(0, 2**31)))
            state["steps"] += steps
            state["evaluations"] += 1
            genome.fitness = total
            if total >= threshold:
                state["eval"] = verify(net)
                if state["eval"] >= threshold:
                    raise Solved

    started = time.perf_counter()
    population = neat.Population(config)
    solved = False
    try:
        population.run(eval_genomes, GENERATIONS)
    except Solved:
        solved = True
    wall = time.perf_counter() - started - state["verify_s"]
    env.close()
    return Outcome(
        solved, int(state["steps"]), wall, float(state["verify_s"]), int(state["evaluations"]),
        float(state["eval"]),
    )  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="CartPole-v1")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=1)
    args = parser.parse_args()
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    outcomes = [run_seed(s, args.env) for s in seeds]
    for seed, o in enumerate(outcomes, args.first_seed):
        print(
            f"seed {seed}: solved={o.solved} env_steps={o.env_steps} wall={o.wall_s:.3f}s "
            f"evaluations={o.evaluations} eval_mean_return={o.eval_mean_return:.1f}"
        )
    solved = [o for o in outcomes if o.solved]
    print(f"solved {len(solved)}/{len(outcomes)}")
    if solved:
        print(
            f"median env steps {statistics.median(o.env_steps for o in solved):.0f}, "
            f"median wall {statistics.median(o.wall_s for o in solved):.3f} s"
        )


if __name__ == "__main__":
    main()
