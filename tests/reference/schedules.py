"""Mutation schedules: extra mutation of rank ranges after each replacement (thesis §5.1.2-5.1.5).

After the child of a replacement is made and scored, the whole population is ranked by adjusted
fitness f' (eq. 10), best first, ties going to the lower slot index. Ranks count from 1:

- the range [a, b] from the top is ranks floor(a·|P|)+1 .. floor(b·|P|) (with |P| = 50, [0.1, 0.3]
  is ranks 6-15), so neighbouring ranges tile the population with no gap or overlap;
- the worst x is the last floor(x·|P|) ranks (never more than x of the population).

Each fraction is read as the decimal the config holds (0.29 of 100 is 29, not float's 28.99…).
With `protect_young`, agents younger than the minimum lifetime m still hold their ranks but are
skipped, so a range shrinks rather than reaching past its bounds (the faithful reading of SPEC §5
and thesis §6.2.2). The ranking is taken once per replacement, before any schedule mutation;
the exploitative pass runs before the explorative one, each in rank order, and a mutated agent
keeps its age and species (the loop's periodic re-speciation moves it if it strayed).

Kinds: `explore` (worst x with the table 2/7 parameters), `exploit` (range with table 3's),
`combined` (both), `eda` (the range mutated by the EDA mutator, its model built from the top
floor(model_fraction·|P|) agents, at least one, young agents included).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import NDArray

from reference.eda import EDAModel, EDAMutator
from reference.innovation import InnovationRegistry
from reference.neat import NEATMutator
from reference.protocol import Mutator
from reference.rtneat import RtNeat
from rtneat.config import Config


def rank_cut(fraction: float, size: int) -> int:
    """floor(fraction·|P|), exact for the decimal written in the config."""
    return math.floor(Fraction(str(fraction)) * size)


def rank_order(adjusted: NDArray[np.float64]) -> NDArray[np.int64]:
    """Slots from the best to the worst adjusted fitness f' (eq. 10); ties to the lower slot."""
    slots = np.arange(len(adjusted))
    return np.lexsort((slots, -np.asarray(adjusted, dtype=np.float64)))


def range_positions(size: int, start: float, stop: float) -> range:
    """0-based positions of [a, b] from the top: ranks floor(a·|P|)+1 .. floor(b·|P|) from 1."""
    return range(rank_cut(start, size), rank_cut(stop, size))


def worst_positions(size: int, fraction: float) -> range:
    """0-based rank positions of the worst floor(x·|P|) agents."""
    return range(size - rank_cut(fraction, size), size)


def select_slots(
    order: NDArray[np.int64], positions: range, protected: NDArray[np.bool_]
) -> list[int]:
    """The slots at `positions` of a ranking, in rank order, without the protected ones."""
    return [int(s) for s in order[positions] if not protected[s]]


@dataclass(frozen=True)
class SchedulePass:
    """One rank selection and the mutator it applies."""

    name: str
    positions: Callable[[int], range]
    mutator: Mutator


@dataclass
class Schedule:
    """A replacement hook: `schedule(loop, rng)` mutates its passes' agents, returns their slots.

    Only slots a mutator actually changed are returned (the runner re-scores them).
    """

    passes: Sequence[SchedulePass]
    protect_young: bool = True
    eda: EDAMutator | None = None
    model_fraction: float = 0.2
    model_reset: bool = True
    # Slots per pass of the latest call, for inspection (the compiled loop does not set it).
    last: dict[str, list[int]] = field(default_factory=dict)

    def __call__(self, loop: RtNeat[Any], rng: np.random.Generator) -> list[int]:
        order = rank_order(loop.adjusted_fitness())
        if self.eda is not None:
            top = order[: self.model_size(loop.size)]
            self.eda.build_model((loop.genomes[s] for s in top), reset=self.model_reset)
        protected = ~loop.eligible() if self.protect_young else np.zeros(loop.size, dtype=bool)
        changed: list[int] = []
        self.last = {}
        for p in self.passes:
            slots = select_slots(order, p.positions(loop.size), protected)
            self.last[p.name] = slots
            changed.extend(s for s in slots if p.mutator.mutate(loop.genomes[s], rng))
        return changed

    def model_size(self, size: int) -> int:
        return max(1, rank_cut(self.model_fraction, size))

    @property
    def stateful(self) -> bool:
        """An incremental EDA model lives across replacements, so checkpoints must hold it."""
        return self.eda is not None and not self.model_reset

    def state(self) -> dict[str, Any]:
        return {"eda_model": self.eda.model.to_dict()} if self.stateful and self.eda else {}

    def load_state(self, data: dict[str, Any]) -> None:
        if self.stateful and self.eda is not None:
            self.eda.model = EDAModel.from_dict(data["eda_model"])


def make_schedule(config: Config, registry: InnovationRegistry | None) -> Schedule | None:
    """The schedule `config.schedule` asks for (None for "none"), sharing the run's registry."""
    s = config.schedule
    if s.kind == "none":
        return None
    if registry is None:
        raise ValueError(f"schedule {s.kind!r} needs the innovation registry of a NEAT problem")
    net = config.network
    a, b = s.exploit_range
    exploit_positions = partial(range_positions, start=a, stop=b)
    explore = SchedulePass(
        "explore",
        partial(worst_positions, fraction=s.explore_fraction),
        NEATMutator(config.explore_mutation, registry, net.activation, net.response),
    )
    exploit = SchedulePass(
        "exploit",
        exploit_positions,
        NEATMutator(config.exploit_mutation, registry, net.activation, net.response),
    )
    if s.kind == "explore":
        return Schedule([explore], s.protect_young)
    if s.kind == "exploit":
        return Schedule([exploit], s.protect_young)
    if s.kind == "combined":
        return Schedule([exploit, explore], s.protect_young)
    eda = EDAMutator(config.eda.power, config.eda.structure)
    return Schedule(
        [SchedulePass("eda", exploit_positions, eda)],
        s.protect_young,
        eda=eda,
        model_fraction=config.eda.model_fraction,
        model_reset=config.eda.reset,
    )
