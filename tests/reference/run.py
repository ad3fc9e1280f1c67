"""The reference run: rtNEAT over `Genome` dicts in plain Python, one replacement at a time.

The oracle of the compiled core: `Run.checkpoint_state()` must equal the shipped
`rtneat.experiments.runner.Run`'s, bit for bit, for the same config and seed.

A run directory holds `config.toml` (the fully resolved config), `metrics.csv`, `best.json`,
`checkpoint.json`, `fitness.png` and `summary.json`. Metrics and the best genome carry no times, so
the same config and seed give byte-identical files; a resumed run continues bit for bit.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from reference.problems import Problem, TruthTableProblem, make_problem
from reference.rtneat import ReplacementHook, RtNeat
from reference.schedules import Schedule, make_schedule
from rtneat import __version__
from rtneat.config import Config, config_from_dict
from rtneat.errors import CheckpointError, ConfigError
from rtneat.experiments.runfiles import Reporter, SilentReporter, Summary
from rtneat.experiments.runner import seed_streams
from rtneat.interrupts import interrupt_between_steps
from rtneat.io.jsonio import load_checkpoint


class Run:
    """An experiment in progress; `advance()` evolves it, `write_outputs()` saves everything."""

    def __init__(self, config: Config, seed: int, out_dir: Path | None) -> None:
        self.config = config
        self.seed = seed
        self.out_dir = out_dir
        self.problem: Problem = make_problem(config)
        init_rng, evo_rng, self.schedule_rng = seed_streams(seed)
        genomes = self.problem.initial_genomes(init_rng)
        self.loop: RtNeat[Any] = RtNeat(
            genomes,
            self.problem.ops,
            config.population,
            config.speciation,
            evo_rng,
            min_lifetime=config.population.min_lifetime,
        )
        for slot, genome in enumerate(genomes):
            self.loop.set_fitness(slot, self.problem.evaluate(genome))
        # Scored at birth, the initial agents are fully judged: eligible for removal at once.
        self.loop.age[:] = math.ceil(config.population.min_lifetime)
        # A mutation schedule (SPEC §5) is the first hook; rebuilt from the config on resume.
        registry = self.problem.registry if isinstance(self.problem, TruthTableProblem) else None
        self.schedule: Schedule | None = make_schedule(config, registry)
        self.hooks: list[ReplacementHook] = [self.schedule] if self.schedule is not None else []
        self.best_fitness = -1.0
        self.best_genome: Any = None
        self._track_best(range(self.loop.size))
        self.metrics: list[dict[str, Any]] = []
        self.wall_s = 0.0
        self._record()

    # -- evolution -------------------------------------------------------------------------
    def _track_best(self, slots: Any) -> None:
        for slot in slots:
            if self.loop.fitness[slot] > self.best_fitness:
                self.best_fitness = float(self.loop.fitness[slot])
                self.best_genome = self.problem.ops.copy(self.loop.genomes[slot])

    @property
    def solved(self) -> bool:
        return self.best_fitness >= self.config.run.stop_fitness

    def step(self) -> None:
        """One replacement: remove the worst, breed a child into its slot, score it, run hooks.

        The child is scored before the hooks, so a schedule ranks it by its real f'.
        """
        loop = self.loop
        replacement = loop.reproduce()
        if replacement is None:  # nobody old enough yet: a tick without a birth
            return
        loop.set_fitness(replacement.slot, self.problem.evaluate(loop.genomes[replacement.slot]))
        self._track_best([replacement.slot])
        self._run_hooks()
        if loop.reproductions % self.config.run.metrics_every == 0:
            self._record()

    def _run_hooks(self) -> None:
        """The schedule after a birth, the agents it changed scored again."""
        loop = self.loop
        hooked: list[int] = []
        for hook in self.hooks:
            hooked.extend(hook(loop, self.schedule_rng))
        for slot in dict.fromkeys(hooked):
            loop.set_fitness(slot, self.problem.evaluate(loop.genomes[slot]))
        self._track_best(hooked)

    def advance(
        self,
        budget: int,
        reporter: Reporter | None = None,
        on_checkpoint: Callable[[], None] | None = None,
    ) -> None:
        """Evolve until `budget` reproductions or the stop fitness, whichever comes first."""
        reporter = reporter or SilentReporter()
        every = self.config.run.checkpoint_every
        reporter.start(budget, self.loop.reproductions)
        started = time.perf_counter()
        with interrupt_between_steps() as interrupted:
            try:
                while self.loop.reproductions < budget and not self.solved:
                    if interrupted():  # Ctrl-C lands between replacements, never inside one
                        raise KeyboardInterrupt
                    self.step()
                    if self.loop.reproductions % 25 == 0:
                        reporter.update(self.loop.reproductions, self.best_fitness)
                    if every and self.loop.reproductions % every == 0 and on_checkpoint:
                        self.wall_s += time.perf_counter() - started
                        started = time.perf_counter()
                        on_checkpoint()
            finally:
                self.wall_s += time.perf_counter() - started
                reporter.update(self.loop.reproductions, self.best_fitness)
                reporter.finish()
        if self.metrics[-1]["reproduction"] != self.loop.reproductions:
            self._record()

    def _record(self) -> None:
        """A metrics row of the loop as it is (synced: the compiled loop records its own)."""
        loop = self.loop
        best_slot = int(np.argmax(loop.fitness))
        nodes, connections = self.problem.size(loop.genomes[best_slot])
        self.metrics.append(
            {
                "reproduction": loop.reproductions,
                "best_fitness": float(loop.fitness[best_slot]),
                "mean_fitness": float(loop.fitness.mean()),
                "species": len(loop.speciation.species),
                "threshold": float(loop.speciation.threshold),
                "best_nodes": nodes,
                "best_connections": connections,
            }
        )

    def summary(self) -> Summary:
        return Summary(
            experiment=self.config.experiment.name,
            seed=self.seed,
            solved=self.solved,
            reproductions=self.loop.reproductions,
            best_fitness=self.best_fitness,
            wall_s=round(self.wall_s, 3),
        )

    # -- files -----------------------------------------------------------------------------
    def checkpoint_state(self) -> dict[str, Any]:
        return {
            "rtneat_version": __version__,
            "config": self.config.to_dict(),
            "seed": self.seed,
            "problem": self.problem.state(),
            "population": self.loop.to_dict(self.problem.encode),
            "schedule_rng": self.schedule_rng.bit_generator.state,
            "schedule": self.schedule.state() if self.schedule is not None else {},
            "best_fitness": self.best_fitness,
            "best_genome": self.problem.encode(self.best_genome),
            "metrics": self.metrics,
            "wall_s": self.wall_s,
        }

    @classmethod
    def from_checkpoint(cls, path: Path) -> Run:
        data = load_checkpoint(path)
        try:
            config = config_from_dict(data["config"])
            run = cls(config, int(data["seed"]), path.parent)
            run.problem.load_state(data["problem"])
            run.loop.load_dict(data["population"], run.problem.decode)
            run.schedule_rng.bit_generator.state = data["schedule_rng"]
            if run.schedule is not None:
                run.schedule.load_state(data.get("schedule", {}))
            run.best_fitness = float(data["best_fitness"])
            run.best_genome = run.problem.decode(data["best_genome"])
            run.metrics = list(data["metrics"])
            run.wall_s = float(data["wall_s"])
        except ConfigError as exc:
            raise CheckpointError(f"{path}: the config inside is not valid ({exc})") from None
        except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
            raise CheckpointError(
                f"{path}: checkpoint is incomplete or corrupt ({exc!r})"
            ) from None
        except CheckpointError:
            raise
        except Exception as exc:  # an invalid genome inside, for instance
            raise CheckpointError(f"{path}: checkpoint holds invalid data ({exc})") from None
        # The last metrics row may sit off the every-N grid (the end of a run); a continued run
        # would not have written it, so drop it to keep resumed files equal to straight runs.
        every = config.run.metrics_every
        if run.metrics and run.metrics[-1]["reproduction"] % every and len(run.metrics) > 1:
            if run.metrics[-1]["reproduction"] == run.loop.reproductions and not run.solved:
                run.metrics.pop()
        return run


def _next_multiple(value: int, every: int) -> int:
    return (value // every + 1) * every
