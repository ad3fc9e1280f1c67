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


# neat-python's own LunarLander example (examples/lunar-lander/config-feedforward in its
# repository): its settings, transcribed; |P| = 150, five episodes a genome.
LANDER_EXAMPLE = """
[NEAT]
fitness_criterion     = max
fitness_threshold     = 1e9
pop_size              = 150
reset_on_extinction   = 0
no_fitness_termination = True

[DefaultGenome]
num_inputs              = {inputs}
num_hidden              = 0
num_outputs             = {outputs}
initial_connection      = partial_direct 0.5
feed_forward            = True
compatibility_disjoint_coefficient = 1.0
compatibility_weight_coefficient   = 1.0
conn_add_prob           = 0.15
conn_delete_prob        = 0.1
node_add_prob           = 0.15
node_delete_prob        = 0.1
activation_default      = clamped
activation_options      = clamped
activation_mutate_rate  = 0.0
aggregation_default     = sum
aggregation_options     = sum
aggregation_mutate_rate = 0.0
bias_init_mean          = 0.0
bias_init_stdev         = 1.0
bias_replace_rate       = 0.02
bias_mutate_rate        = 0.8
bias_mutate_power       = 0.4
bias_max_value          = 30.0
bias_min_value          = -30.0
response_init_mean      = 1.0
response_init_stdev     = 0.0
response_replace_rate   = 0.0
response_mutate_rate    = 0.1
response_mutate_power   = 0.01
response_max_value      = 30.0
response_min_value      = -30.0
weight_max_value        = 30
weight_min_value        = -30
weight_init_mean        = 0.0
weight_init_stdev       = 1.0
weight_mutate_rate      = 0.8
weight_replace_rate     = 0.02
weight_mutate_power     = 0.4
enabled_default         = True
enabled_mutate_rate     = 0.01

[DefaultSpeciesSet]
compatibility_threshold = 3.0

[DefaultStagnation]
species_fitness_func = mean
max_stagnation       = 15
species_elitism      = 4

[DefaultReproduction]
elitism            = 2
survival_threshold = 0.2
min_species_size   = 2
"""
SETTINGS = {"baseline": 1, "lander-example": 5}  # the settings, by their episodes a genome


class Budget(Exception):
    """Raised from inside `eval_genomes` when the run has used its env steps."""


def run_seed(seed: int, env_id: str = "CartPole-v1", *, settings: str = "baseline",
             budget: int | None = None, curve: list | None = None) -> Outcome:  # fmt: skip
    """One seeded run; `curve` (a list) gets (env steps, best fitness so far) after every
    genome; at `budget` env steps the run stops, and its best genome is verified."""
    import gymnasium as gym
    import neat

    env = gym.make(env_id)
    inputs, outputs = int(np.prod(env.observation_space.shape)), int(env.action_space.n)
    if settings == "lander-example":
        text = LANDER_EXAMPLE.format(inputs=inputs, outputs=outputs)
    else:
        text = env_config(inputs, outputs).format(population=POPULATION, inputs=inputs)
    config = neat_config(text, seed)
    episodes = SETTINGS[settings]
    threshold = float(env.spec.reward_threshold)
    train_rng, verify_rng, final_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)
    )
    state = {"steps": 0, "verify_s": 0.0, "evaluations": 0, "eval": float("nan"),
             "best": -float("inf"), "best_net": None}  # fmt: skip

    def verify(net: Any, rng: np.random.Generator) -> float:
        started = time.perf_counter()
        seeds = rng.integers(0, 2**31, size=VERIFY_EPISODES)
        mean = float(np.mean([episode(env, net, int(s))[0] for s in seeds]))
        state["verify_s"] += time.perf_counter() - started
        return mean

    def eval_genomes(genomes: Any, config: Any) -> None:
        for _, genome in genomes:
            net = neat.nn.FeedForwardNetwork.create(genome, config)
            returns = []
            for _ in range(episodes):
                total, steps = episode(env, net, int(train_rng.integers(0, 2**31)))
                state["steps"] += steps
                returns.append(total)
            fitness = float(np.mean(returns))
            state["evaluations"] += 1
            if fitness >= threshold:
                fitness = state["eval"] = verify(net, verify_rng)
            genome.fitness = fitness
            if fitness > state["best"]:
                state["best"], state["best_net"] = fitness, net
            if curve is not None:
                curve.append((int(state["steps"]), float(state["best"])))
            if fitness >= threshold:
                raise Solved
            if budget is not None and state["steps"] >= budget:
                raise Budget

    started = time.perf_counter()
    population = neat.Population(config)
    solved = False
    try:
        population.run(eval_genomes, GENERATIONS if budget is None else 10**6)
    except Solved:
        solved = True
    except Budget:
        pass
    wall = time.perf_counter() - started - state["verify_s"]
    if not solved and state["best_net"] is not None:  # the best genome, on fixed fresh seeds
        state["eval"] = verify(state["best_net"], final_rng)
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
