"""A Gymnasium task in real time (`task.mode = "realtime"`): one run, one directory, like `Run`.

Every brain of an `rtneat.Population` lives in its own sub-env (`tasks.gym.RealtimeEpisodes`); a
tick is one env step of all of them, with one batched `activate`. After each step the brains'
fitness (the mean return of the episodes they finished) is written and `Population.tick()` makes
eq. 11's replacements, counted in env steps: a replaced brain's sub-env restarts, nothing else
stops. A brain that has finished `task.episodes` episodes at the solve return is verified on
`task.eval_episodes` fresh seeded episodes; the first that passes solves the run and is its best
genome. Until then the best genome is the brain with the best mean return over at least
`task.episodes` finished episodes, and an unsolved run's best is verified at its end.

The run directory is `Run`'s (config.toml, metrics.csv, best.json, checkpoint.json, fitness.png,
summary.json). A checkpoint holds the population bit for bit, the brains' episode records and
the streams; an episode in progress is not kept (an env's internal state is not portable), so a
resumed run starts a fresh episode in every sub-env: it continues the same evolution, not the
very same trajectories.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from rtneat.config import Config, config_from_dict, validate
from rtneat.errors import FitnessError, RtneatError
from rtneat.experiments.runfiles import RunFiles, crossed, read_checkpoint
from rtneat.genome.genome import Genome
from rtneat.io.checkpoint import refused_as_corrupt
from rtneat.io.jsonio import genome_from_dict, genome_to_dict, load_checkpoint
from rtneat.network.network import Network
from rtneat.tasks.gym import RealtimeEpisodes, Verification, check_env, draw_seeds, solve_return
from rtneat.tasks.python import transform_fitness
from rtneat.tasks.realtime import Population
from rtneat.tasks.steady_state import metrics_rows, new_metrics_log, record

# The population's fields beside `Run`'s layout (`Population.state`).
REALTIME_KEYS = ("kind", "inputs", "outputs", "dtype", "min_lifetime", "fitness",
                 "schedule_mutations")  # fmt: skip


def realtime_checkpoint(path: Path) -> bool:
    """Whether the run checkpoint at `path` is a real-time Gymnasium run's (its config says)."""
    data = load_checkpoint(path)
    task = data.get("config", {}).get("task", {}) if isinstance(data, dict) else {}
    return isinstance(task, dict) and (task.get("type"), task.get("mode")) == (
        "gymnasium",
        "realtime",
    )


class RealtimeGymRun(RunFiles):
    """A real-time Gymnasium run in progress, with the interface of `Run` that the command
    line and the Python API use (`advance`, `write_outputs`, `from_checkpoint`, ...)."""

    def __init__(self, config: Config, seed: int, out_dir: Path | None, **_: Any) -> None:
        validate(config)
        self.config, self.seed, self.out_dir = config, seed, out_dir
        task = config.task
        actions, env_threshold = check_env(task.env_id, task.env_kwargs, config.network.activation)
        self.threshold = solve_return(task.solve_return, env_threshold, task.env_id)
        self.population = Population(
            config, seed=seed, inputs=actions.inputs, outputs=actions.outputs
        )
        self.world = RealtimeEpisodes(config, self.population.size, self.population.streams.world)
        verify, final = np.random.SeedSequence(seed).spawn(6)[4:]
        self.verify_rng = np.random.default_rng(verify)
        self.final_seeds = final
        self.verification = Verification(
            task.env_id, task.env_kwargs, task.eval_episodes, actions, self.threshold
        )
        self.best: Genome = self.population.genome(0)
        self.best_return = -math.inf  # natural: the mean return of the best genome's episodes
        self.eval_mean_return: float | None = None
        self._solved = False
        self.consistent = True
        self.metrics: list[dict[str, Any]] = []
        self.wall_s = 0.0
        self._record()

    # -- evolution -------------------------------------------------------------------------
    @property
    def reproductions(self) -> int:
        return self.population.reproductions

    @property
    def best_fitness(self) -> float:
        """The best genome's raw fitness (its mean return, through the fitness transform)."""
        if self.best_return == -math.inf:
            return 0.0
        return transform_fitness(self.config.task, self.best_return)

    @property
    def best_genome(self) -> dict[str, Any]:
        return genome_to_dict(self.best)

    @property
    def solved(self) -> bool:
        return self._solved

    def _core(self) -> Any:
        return self.population.core

    def _step(self, budget: int) -> None:
        """One env step of every brain; what the caller's env raises (or a step that breaks
        Gymnasium's contract: a wrong observation shape, the old 4-tuple, a None reward) is
        one line, as in steady state, and the tick it broke is never checkpointed."""
        try:
            self._tick()
        except (RtneatError, KeyboardInterrupt):
            raise
        except Exception as exc:
            self.consistent = False
            raise FitnessError(
                f"task.env_id {self.config.task.env_id!r}: a real-time step failed "
                f"({type(exc).__name__}: {' '.join(str(exc).split())[:300]})"
            ) from exc

    def _tick(self) -> None:
        world, population = self.world, self.population
        before = self.reproductions
        candidates = world.step(population.activate)
        for slot in world.last_ended.tolist():
            if world.finished[slot] >= world.episodes:
                mean = world.total[slot] / world.finished[slot]
                if mean > self.best_return:
                    self.best_return, self.best = float(mean), population.genome(slot)
        for slot in candidates.tolist():
            genome = population.genome(slot)
            seeds = draw_seeds(self.verify_rng, self.verification.episodes)
            verified = self.verification.mean_return(Network.from_genome(genome), seeds)
            self.eval_mean_return = verified
            if self.verification.passes(verified):
                self._solved = True
                self.best, self.best_return = genome, verified
                break
        population.fitness[:] = world.fitness()
        for change in population.tick():
            world.restart(change.slot)
        every = self.config.run.metrics_every
        if crossed(before, self.reproductions, every) or self._solved:
            self._record()

    def _record(self) -> None:
        """A metrics row of the population as it is, in the brains' returns (their natural
        fitness), not their transform."""
        log = new_metrics_log(1)
        record(self._core(), log)
        natural = self.population.fitness
        log.best_fitness[0] = np.max(natural)
        log.mean_fitness[0] = np.sum(natural) / natural.shape[0]
        self.metrics.extend(metrics_rows(log))

    def summary_fields(self) -> dict[str, Any]:
        """summary.json's Gymnasium fields; an unsolved run's best genome is verified on the
        fixed final seeds (writing the summary twice gives the same figures)."""
        mean = self.eval_mean_return
        if not self._solved:
            final = np.random.default_rng(self.final_seeds)
            seeds = draw_seeds(final, self.verification.episodes)
            mean = self.verification.mean_return(
                Network.from_genome(self.best), seeds, counted=False
            )
        return {
            "eval_mean_return": mean,
            "eval_episodes": self.verification.episodes,
            "env_steps": self.world.env_steps,
            "eval_env_steps": self.verification.env_steps,
            "solve_return": self.threshold,
            "mode": "realtime",
        }

    # -- files -----------------------------------------------------------------------------
    def _own_state(self) -> dict[str, Any]:
        """`Run`'s checkpoint layout (so the same checks read it), the population's own
        fields under "realtime", and the world's episode records."""
        state = self.population.state()
        return {
            "problem": {"registry": state.pop("registry")},
            "population": state.pop("population"),
            "schedule_rng": state.pop("schedule_rng"),
            "schedule": state.pop("schedule"),
            "realtime": {key: state[key] for key in REALTIME_KEYS},
            "world": self.world.state(),
            "verify_rng": self.verify_rng.bit_generator.state,
            "eval_env_steps": self.verification.env_steps,
            "verifications": self.verification.count,
            "eval_mean_return": self.eval_mean_return,
            "solved": self._solved,
            "best_return": None if self.best_return == -math.inf else self.best_return,
        }

    @classmethod
    def from_checkpoint(cls, path: Path) -> RealtimeGymRun:
        data = read_checkpoint(path)
        with refused_as_corrupt(path):
            config = config_from_dict(data["config"])
            run = cls(config, int(data["seed"]), path.parent)
            state = {key: data[key] for key in ("config", "seed", "population", "schedule_rng",
                                                "schedule")}  # fmt: skip
            state |= data["realtime"] | {"registry": data["problem"]["registry"]}
            run.population = Population.from_state(state, where=path, fresh_brains=True)
            run.world.load_state(data["world"])
            run.verify_rng.bit_generator.state = data["verify_rng"]
            run.verification.env_steps = int(data["eval_env_steps"])
            run.verification.count = int(data["verifications"])
            value = data["eval_mean_return"]
            run.eval_mean_return = None if value is None else float(value)
            run._solved = bool(data["solved"])
            best = data["best_return"]
            run.best_return = -math.inf if best is None else float(best)
            run.best = genome_from_dict(data["best_genome"])
            run._load_shared(data)
        return run
