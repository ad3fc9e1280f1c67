"""A Gymnasium env as a steady-state task (`task.mode = "steady"`): each child scored at birth on
seeded episodes, a batch of children at a time, their episodes played by `tasks.players`."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rtneat.errors import CheckpointError
from rtneat.tasks.gym import Verification, check_env, draw_seeds, solve_return
from rtneat.tasks.players import Episodes, Played, players_for
from rtneat.tasks.python import Task

SCHEDULER_PARTS = 8  # a network's episodes split in up to this many jobs on a Dask cluster


class GymTask(Task):
    """A child's fitness is its mean return over `task.episodes` seeded episodes.

    A child whose mean return reaches the solve return is a candidate: it is verified on
    `task.eval_episodes` fresh seeded episodes, and its fitness becomes their mean return, so a
    score at the solve return always means a verified genome. The run is solved when a
    verification reaches the solve return; every candidate of that batch is verified, in child
    order, and the first that passes is the run's verified mean.

    Seeds come from the run's SeedSequence: one stream for the evolving episodes, one for
    verifications (both Generators' states are checkpointed, so a resumed run is the same run),
    and one fixed seed sequence for the final verification of an unsolved run's best genome,
    which therefore never changes the run's streams. Every seed is drawn here, in child order,
    before the episodes are played: where they are played (`evaluation.workers`, a cluster)
    never changes a bit.
    """

    name = "gymnasium"

    def __init__(self, config: Any, seeds: np.random.SeedSequence) -> None:
        task = config.task
        self.actions, env_threshold = check_env(
            task.env_id, task.env_kwargs, config.network.activation
        )
        super().__init__(self.actions.inputs, self.actions.outputs)
        self.env_id, self.env_kwargs = task.env_id, task.env_kwargs
        self.episodes = task.episodes
        self.threshold = solve_return(task.solve_return, env_threshold, task.env_id)
        train, verify, final = seeds.spawn(3)
        self.train_rng = np.random.default_rng(train)
        self.verify_rng = np.random.default_rng(verify)
        self.final_seeds = final
        self.evaluation = config.evaluation
        self._players: Any = None  # started at the first batch (a config check plays none)
        self.verification = Verification(
            task.env_id, task.env_kwargs, task.eval_episodes, self.actions, self.threshold
        )
        self.env_steps = 0
        self.eval_mean_return: float | None = None
        self._solved = False
        self.recurrent = config.network.mode == "recurrent"
        self.best_score = -math.inf  # the best genome so far: its score and network code
        self.best_code: tuple[NDArray[np.int64], NDArray[np.float64]] | None = None

    def evaluate(self, network: Any) -> float:
        score = self.evaluate_batch([network])[0]
        if score > self.best_score:  # (called alone, as a plain task: its own best)
            self.keep_best(network.code(), score)
        return score

    def evaluate_batch(self, networks: Sequence[Any]) -> list[float]:
        """The mean return of each network over its episodes; a candidate's, its verification."""
        codes = [network.code() for network in networks]
        played = self._play(codes, [draw_seeds(self.train_rng, self.episodes) for _ in codes])
        scores = []
        for returns, steps in played:
            self.env_steps += steps
            scores.append(float(np.mean(returns)))
        threshold = self.threshold
        candidates = [i for i, s in enumerate(scores) if threshold is not None and s >= threshold]
        if candidates:
            started = time.perf_counter()
            seeds = [draw_seeds(self.verify_rng, self.verification.episodes) for _ in candidates]
            verified = self._play([codes[i] for i in candidates], seeds)
            self.verification.seconds += time.perf_counter() - started
            for i, (returns, steps) in zip(candidates, verified, strict=True):
                self.verification.env_steps += steps
                self.verification.count += 1
                scores[i] = float(np.mean(returns))
                if not self._solved:
                    self.eval_mean_return = scores[i]
                    self._solved = self.verification.passes(scores[i])
        return scores

    def keep_best(self, code: tuple[NDArray[np.int64], NDArray[np.float64]], score: float) -> None:
        """The run's best genome, as the loop keeps it: the one an unsolved run verifies."""
        self.best_score, self.best_code = score, code

    def _play(self, codes: list[tuple[NDArray[np.int64], NDArray[np.float64]]],
              seeds: list[NDArray[np.int64]]) -> list[Played]:  # fmt: skip
        if self._players is None:
            self._players = players_for(self.evaluation.workers, self.evaluation.scheduler)
        # A network's episodes are split among the workers (a verification's 100 too): each
        # episode's return depends on its seed alone, so the parts joined in order are the same.
        parts = SCHEDULER_PARTS if self.evaluation.scheduler else self.evaluation.workers
        jobs, owners = [], []
        for index, ((ints, floats), s) in enumerate(zip(codes, seeds, strict=True)):
            for part in np.array_split(s, min(parts, len(s))):
                jobs.append(Episodes(self.env_id, self.env_kwargs, self.actions, self.recurrent,
                                     ints, floats, part))  # fmt: skip
                owners.append(index)
        returns: list[list[NDArray[np.float64]]] = [[] for _ in codes]
        steps = [0] * len(codes)
        for index, (part_returns, part_steps) in zip(owners, self._players.play(jobs), strict=True):
            returns[index].append(part_returns)
            steps[index] += part_steps
        return [(np.concatenate(r), n) for r, n in zip(returns, steps, strict=True)]

    def close(self) -> None:
        """Stop the workers, if any were started."""
        if self._players is not None:
            self._players.close()
            self._players = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: the workers go with it
            pass

    def solved(self) -> bool:
        return self._solved

    def state(self) -> dict[str, Any]:
        return {
            "train_rng": self.train_rng.bit_generator.state,
            "verify_rng": self.verify_rng.bit_generator.state,
            "env_steps": self.env_steps,
            "eval_env_steps": self.verification.env_steps,
            "verifications": self.verification.count,
            "eval_mean_return": self.eval_mean_return,
            "solved": self._solved,
            "best_score": None if self.best_code is None else self.best_score,
            "best_code": None if self.best_code is None else [c.tolist() for c in self.best_code],
        }

    def load_state(self, data: Mapping[str, Any]) -> None:
        self.train_rng.bit_generator.state = data["train_rng"]
        self.verify_rng.bit_generator.state = data["verify_rng"]
        self.env_steps = int(data["env_steps"])
        self.verification.env_steps = int(data["eval_env_steps"])
        self.verification.count = int(data["verifications"])
        value = data["eval_mean_return"]
        self.eval_mean_return = None if value is None else float(value)
        self._solved = bool(data["solved"])
        code = data["best_code"]
        if code is not None:
            self.best_score = float(data["best_score"])
            ints, floats = np.array(code[0], dtype=np.int64), np.array(code[1])
            from rtneat.network.network import code_fits

            if not code_fits(ints, floats):
                raise CheckpointError(
                    "best_code: a network code of an older rtneat (before levels were packed): "
                    "resume this run with that version"
                )
            self.best_code = (ints, floats)

    def summary(self) -> dict[str, Any]:
        """summary.json's Gymnasium fields. An unsolved run's best genome is verified here, on
        the fixed final seeds (so writing a summary twice gives the same figures)."""
        from rtneat.network.network import Network

        mean = self.eval_mean_return
        if not self._solved and self.best_code is not None:
            best = Network(*self.best_code, self.recurrent)
            final = np.random.default_rng(self.final_seeds)
            seeds = draw_seeds(final, self.verification.episodes)
            mean = self.verification.mean_return(best, seeds, counted=False)
        return {
            "eval_mean_return": mean,
            "eval_episodes": self.verification.episodes,
            "env_steps": self.env_steps,
            "eval_env_steps": self.verification.env_steps,
            "solve_return": self.threshold,
            "mode": "steady",
        }
