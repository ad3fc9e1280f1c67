"""The reference mutation schedules over `Genome` dicts (the rank ranges are the shipped ones,
`rtneat.evolution.schedules`: the config's reading, not the algorithm under test)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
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
from rtneat.evolution.schedules import range_positions, rank_cut, rank_order, worst_positions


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
    # Each selected agent is mutated with this probability (one draw of the schedule's
    # Generator before its mutation; none at 1): `eda.gate`.
    gate: float = 1.0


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
            for s in slots:
                if p.gate < 1.0 and rng.random() >= p.gate:
                    continue
                if p.mutator.mutate(loop.genomes[s], rng):
                    changed.append(s)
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
        [SchedulePass("eda", exploit_positions, eda, config.eda.gate)],
        s.protect_young,
        eda=eda,
        model_fraction=config.eda.model_fraction,
        model_reset=config.eda.reset,
    )
