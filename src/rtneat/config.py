"""Typed, frozen experiment config: TOML in, one clear error out.

Every section is a frozen dataclass. Its defaults are rtneat's own, tuned on development tasks
(docs/results/defaults/; the keys marked "tuned"); every thesis experiment's TOML states the
thesis's values (table 2, §5.1) instead, so no default moves it. Loading
rejects unknown sections and keys, wrong types and out-of-range values, naming the key path, the
value and what is allowed (`mutation.add_node_prob: 1.7 is not a probability in [0, 1]`).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import os
import tomllib
import types
import typing
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any, Literal, get_args, get_origin

import tomli_w

from rtneat.errors import ConfigError, ConfigWarning

Check = Callable[[Any], str | None]  # returns what is allowed when the value is not

# Caps that keep every value inside what the run can compute, store and draw (listed in the
# README): budgets and counters fit a signed 64-bit integer (SQLite INTEGER) with room to
# add; a standard deviation or step beyond MAX_DEV overflows float64 sums of squares in eq. 9;
# worlds beyond MAX_WORLD pixels are frames the renderer cannot allocate.
MAX_COUNT = 2**62
# The most a raw fitness may be: any population of these (|P| ≤ MAX_COUNT) sums finitely.
MAX_FITNESS = 1e100
MAX_DEV = 1e6
MAX_WORLD = 10_000.0
MAX_TICK_RATE = 10_000
MAX_NAME = 100
MAX_EPISODES = 10_000  # a Gymnasium evaluation's episodes run side by side, one env object each
_DEV_WHY = " (a larger σ or step overflows float64 in distances and sums)"
_WORLD_WHY = " pixels (a larger frame is more than the renderer can allocate)"


def _probability(value: Any) -> str | None:
    return None if 0.0 <= value <= 1.0 else "is not a probability in [0, 1]"


def _between(low: float, high: float, *, open_low: bool = False, why: str = "") -> Check:
    """A value in [low, high] (or (low, high]): finite caps so nothing overflows downstream."""

    def check(value: Any) -> str | None:
        if open_low and not value > low:
            return f"must be greater than {low}"
        if not value >= low:
            return f"must be at least {low}"
        if value > high:
            return f"must be at most {high:g}{why}"
        return None

    return check


def _count(minimum: int) -> Check:
    """A budget or counter: at least `minimum`, at most what 64-bit counters and SQLite store."""
    return _between(minimum, MAX_COUNT, why=" (2**62: counters and results.sqlite hold 64 bits)")


def _every(minimum: int) -> Check:
    def check(value: Any) -> str | None:
        return (
            None
            if value == "auto" or minimum <= value <= MAX_COUNT
            else f'must be "auto" or an integer in [{minimum}, 2**62]'
        )

    return check


def _positive_fraction(value: Any) -> str | None:
    return None if 0.0 < value <= 1.0 else "must be in (0, 1]"


def _setting(default: Any, check: Check | None = None, doc: str = "") -> Any:
    metadata = {"check": check, "doc": doc}
    if isinstance(default, list | dict):
        return field(default_factory=lambda: type(default)(default), metadata=metadata)
    return field(default=default, metadata=metadata)


def _probability_setting(default: float, doc: str = "") -> Any:
    return _setting(default, _probability, doc)


@dataclass(frozen=True)
class ExperimentConfig:
    name: str = "custom"
    description: str = ""


ALGORITHMS = ("rtneat", "neat")


@dataclass(frozen=True)
class RunConfig:
    algorithm: Literal["rtneat", "neat"] = _setting(
        "rtneat",
        None,
        "rtneat: one replacement at a time (thesis §2.9); neat: generational NEAT (Stanley & "
        "Miikkulainen 2002), settings in [neat]",
    )
    reproductions: int = _setting(
        8000, _count(0), "budget of births (evaluations); neat: whole generations of |P| within it"
    )
    stop_fitness: float = _setting(0.98, None, "stop once the best raw fitness reaches this")
    checkpoint_every: int = _setting(1000, _count(0), "reproductions between checkpoints")
    metrics_every: int = _setting(10, _count(1), "reproductions between metrics rows")


@dataclass(frozen=True)
class PopulationConfig:
    size: int = _setting(50, _count(2), "|P|, the number of agents")
    target_species: int = _setting(
        3, _count(1), "species count the dynamic threshold aims at (tuned; the thesis: 5)"
    )
    min_lifetime: float = _setting(
        12.0,
        _between(0, MAX_COUNT),
        "m: reproductions (truth tables, vectors, gymnasium steady), simulated seconds (game) "
        "or env steps (gymnasium realtime) (tuned: the thesis's 12 too)",
    )
    ineligible_fraction: float = _setting(0.25, _positive_fraction, "I of eq. 11")
    initial_connections: Literal["none", "full"] = _setting("full")
    initial_weight_dev: float = _setting(
        0.5,
        _between(0, MAX_DEV, why=_DEV_WHY),
        "σ, the standard deviation of the initial weights, either distribution (tuned; thesis: 1)",
    )
    initial_weight_distribution: Literal["normal", "uniform"] = _setting(
        "uniform", None, "normal: N(0, σ) (the thesis); uniform: U(-√3·σ, √3·σ) (tuned)"
    )
    crossover_prob: float = _probability_setting(
        0.5, "else the child clones one parent (tuned; the thesis: 0.75)"
    )
    survival_threshold: float = _setting(
        0.2,
        _positive_fraction,
        "parents come from this top fraction of their species (tuned; the thesis: 0.4)",
    )


@dataclass(frozen=True)
class SpeciationConfig:
    c1: float = _setting(1.0, _between(0, MAX_DEV, why=_DEV_WHY), "excess coefficient of eq. 9")
    c2: float = _setting(1.0, _between(0, MAX_DEV, why=_DEV_WHY), "disjoint coefficient of eq. 9")
    c3: float = _setting(0.1, _between(0, MAX_DEV, why=_DEV_WHY), "weight coefficient of eq. 9")
    threshold: float = _setting(
        1.0, _between(0, MAX_DEV, open_low=True, why=_DEV_WHY), "initial compatibility threshold δt"
    )
    threshold_step: float = _setting(
        0.05, _between(0, MAX_DEV, why=_DEV_WHY), "nudge of δt toward the target"
    )
    threshold_floor: float = _setting(
        0.05, _between(0, MAX_DEV, open_low=True, why=_DEV_WHY), "δt never goes below this"
    )
    threshold_every: int | Literal["auto"] = _setting(
        "auto", _every(1), "reproductions between threshold nudges; auto: |P|/10"
    )
    respeciate_every: int | Literal["auto"] = _setting(
        "auto", _every(0), "reproductions between re-speciations (0 never); auto: |P|/10"
    )

    def every(self, value: int | str, size: int) -> int:
        """An `*_every` setting in reproductions; "auto" is |P|/10, as in Stanley's rtNEAT.

        A tenth of the population between re-speciations keeps their O(|P|) cost per
        replacement constant as |P| grows (5 at the thesis's |P| = 50).
        """
        return max(1, size // 10) if value == "auto" else int(value)


@dataclass(frozen=True)
class MutationConfig:
    """NEAT mutator parameters (thesis fig. 20): rtneat's tuned defaults; table 2 in comments."""

    add_connection_prob: float = _probability_setting(0.8, "tuned; table 2: 0.2")
    remove_connection_prob: float = _probability_setting(0.1)
    add_node_prob: float = _probability_setting(0.15, "tuned; table 2: 0.05")
    remove_node_prob: float = _probability_setting(0.0)
    remove_node_threshold: int = _setting(0, _count(0))
    mutate_state_prob: float = _probability_setting(0.0)
    mutate_weight_prob: float = _probability_setting(1.0, "tuned; table 2: 0.6")
    perturb_weight_prob: float = _probability_setting(0.8, "tuned; table 2: 0.9")
    perturb_weight_dev: float = _setting(
        5.0, _between(0, MAX_DEV, why=_DEV_WHY), "tuned; table 2: 0.1"
    )
    mutate_weight_mean: float = _setting(0.0, _between(-MAX_DEV, MAX_DEV, why=_DEV_WHY))
    mutate_weight_dev: float = _setting(5.0, _between(0, MAX_DEV, why=_DEV_WHY))
    weight_blend_factor: float = _probability_setting(
        1.0, "crossover: b of b·w_fitter + (1-b)·w_other (tuned; the thesis: 0.7)"
    )
    weight_mutation: Literal["one", "each"] = _setting(
        "one",
        None,
        "one: one random gene's weight (the thesis); each: every gene's, each with "
        "weight_gene_prob (Stanley's NEAT); either perturbed with perturb_weight_prob, else "
        "replaced by N(mutate_weight_mean, mutate_weight_dev)",
    )
    weight_gene_prob: float = _probability_setting(
        0.1, "each: the probability that a gene's weight is mutated"
    )
    weight_bound: float = _setting(
        8.0,
        _between(0, MAX_DEV, why=_DEV_WHY),
        "every weight the mutator writes is clamped to [-bound, bound]; 0: unbounded (the thesis)",
    )


@dataclass(frozen=True)
class ExploitMutationConfig(MutationConfig):
    """The exploitative schedule's NEAT parameters (thesis table 3); the rest as `MutationConfig`'s."""

    add_connection_prob: float = _probability_setting(0.02)
    remove_connection_prob: float = _probability_setting(0.01)
    add_node_prob: float = _probability_setting(0.0)
    mutate_weight_prob: float = _probability_setting(0.05)
    perturb_weight_prob: float = _probability_setting(0.9)
    perturb_weight_dev: float = _setting(0.1, _between(0, MAX_DEV, why=_DEV_WHY))


def _rank_range(value: Any) -> str | None:
    if len(value) == 2 and 0.0 <= value[0] <= value[1] <= 1.0:
        return None
    return "must be two fractions a <= b of |P|, counted from the top, each within 0..1"


@dataclass(frozen=True)
class ScheduleConfig:
    """Mutation schedules applied after each replacement, ranked by f' (thesis §5.1.2-5.1.5).

    Ranks count from the top (best f') from 1; ties in f' go to the lower slot index. The range
    [a, b] is ranks floor(a·|P|)+1 .. floor(b·|P|), and the worst x% is the last floor(x·|P|)
    ranks, each fraction read as the decimal written (so 0.29 of 100 is 29, not 28).
    """

    kind: Literal["none", "explore", "exploit", "combined", "eda"] = _setting(
        "none", None, "explore: worst x%; exploit and eda: the rank range; combined: both"
    )
    explore_fraction: float = _probability_setting(
        0.1, "x: the worst x of the population get [explore_mutation] (explore, combined)"
    )
    exploit_range: list[float] = _setting(
        [0.0, 0.1], _rank_range, "[a, b] from the top get [exploit_mutation] or the EDA mutator"
    )
    protect_young: bool = _setting(
        True, None, "agents younger than the minimum lifetime are skipped (the range shrinks)"
    )


@dataclass(frozen=True)
class EdaConfig:
    """The EDA mutator of the `eda` schedule (thesis §2.11, §4.4, fig. 19)."""

    power: float = _probability_setting(
        0.5, "0 leaves a genome exactly as it is; 1 samples the model (fig. 19)"
    )
    model_fraction: float = _setting(
        0.2,
        _positive_fraction,
        "the model is built from the top floor(fraction·|P|) agents by f' (at least one)",
    )
    reset: bool = _setting(
        True, None, "rebuild the model at every replacement; false adds to the running model"
    )
    structure: bool = _setting(
        True, None, "add and remove connections by existence probability scaled by power"
    )
    gate: float = _probability_setting(
        1.0,
        "each agent in the range is EDA-mutated with this probability at a replacement (1: every "
        "one, every time, as specified; table 3's mutate_weight_prob 0.05 is another reading)",
    )


@dataclass(frozen=True)
class NeatConfig:
    """Generational NEAT's own settings (`run.algorithm = "neat"`), each default Stanley &
    Miikkulainen's (2002, §4.1); the rest (operators, eq. 9, δt, `survival_threshold`,
    `crossover_prob`) are shared with rtNEAT."""

    elitism_min_size: int = _setting(
        6,
        _count(1),
        "the champion of each species of at least this many members is copied unchanged (2002: "
        "of more than five networks)",
    )
    stagnation: int = _setting(
        15,
        _count(0),
        "a species whose best fitness has not risen for this many generations has no offspring, "
        "unless it holds the best genome (2002: 15; 0: never)",
    )
    interspecies_mating_rate: float = _probability_setting(
        0.001, "a child's second parent comes from another species with this probability (2002)"
    )


@dataclass(frozen=True)
class NetworkConfig:
    mode: Literal["feedforward", "recurrent"] = _setting("feedforward")
    activation: Literal["sigmoid", "tanh", "identity", "relu", "gauss"] = _setting("sigmoid")
    response: float = _setting(
        4.9,
        _between(-MAX_DEV, MAX_DEV, why=_DEV_WHY),
        "slope β: sigmoid(x) = 1/(1+exp(-β·x)) (tuned, as Stanley's NEAT; the thesis: 1)",
    )


# Task types whose networks the NEAT operators and schedules evolve, and those whose fitness
# comes from Python (the user's function; the transform below applies to these only).
NETWORK_TASKS = frozenset({"truth_table", "game", "python", "gymnasium"})
PYTHON_FITNESS_TASKS = frozenset({"python", "gymnasium"})
MAX_TASK_WIDTH = 10_000  # inputs or outputs of a python task (a network's cells stay < 2**16)


def _finite_magnitude(value: Any) -> str | None:
    return None if -1e12 <= value <= 1e12 else "must be within ±1e12"


@dataclass(frozen=True)
class TaskConfig:
    """What writes fitness. A python task's fitness is `fitness(network) -> float` and must be
    a finite number ≥ 0 (eq. 12 is proportional selection); `fitness_transform` turns a natural
    score that can be negative into one, documented, never clamped."""

    type: Literal["truth_table", "vector_agents", "game", "python", "gymnasium"] = _setting(
        "truth_table",
        None,
        "game: the real-time world of [game], run by `rtneat game`; python: task.fitness; "
        "gymnasium: a Gymnasium env",
    )
    inputs: list[list[float]] | int = _setting(
        [], None, "truth table: input rows; python: the number of inputs"
    )
    outputs: list[list[float]] | int = _setting(
        [], None, "truth table: expected output rows; python: the number of outputs"
    )
    fitness: str = _setting(
        "", None, 'python: "package.module:function", called as function(network) -> float'
    )
    fitness_transform: Literal["auto", "none", "rank", "offset", "softplus"] = _setting(
        "auto",
        None,
        "python, gymnasium: raw = score; its rank in the population over |P|; score + "
        "fitness_offset; or s·ln(1 + exp(score / s)), s = fitness_scale. auto: rank for "
        "gymnasium (returns of any sign and scale), none otherwise",
    )
    fitness_offset: float = _setting(0.0, _finite_magnitude, "added to the score (offset)")
    fitness_scale: float = _setting(
        1.0, _between(0, 1e12, open_low=True), "s of the softplus transform"
    )
    radius: float = _setting(
        10.0,
        _between(0, MAX_DEV, open_low=True, why=_DEV_WHY),
        "vector agents: radius of the target circle",
    )
    spawn_range: float = _setting(
        50.0,
        _between(0, MAX_DEV, open_low=True, why=_DEV_WHY),
        "vector agents: initial coordinates in ±range",
    )
    jump_max: float = _setting(
        5.0,
        _between(0, MAX_DEV, open_low=True, why=_DEV_WHY),
        "vector agents: mutation step σ at fitness 0",
    )
    jump_min: float = _setting(
        0.05,
        _between(0, MAX_DEV, open_low=True, why=_DEV_WHY),
        "vector agents: mutation step σ at fitness 1",
    )
    env_id: str = _setting("", None, 'gymnasium: a registered environment id, e.g. "CartPole-v1"')
    env_kwargs: dict[str, Any] = _setting(
        {}, None, "gymnasium: keyword arguments of gymnasium.make"
    )
    mode: Literal["steady", "realtime"] = _setting(
        "steady",
        None,
        "gymnasium: steady (each child scored on `episodes` episodes at birth) or realtime "
        "(every brain plays on in its own sub-env; eq. 11 in env steps)",
    )
    episodes: int = _setting(
        1,
        _between(1, MAX_EPISODES, why=" (episodes are played side by side, one env each)"),
        "gymnasium: steady: seeded episodes per evaluation, their mean return is the fitness; "
        "realtime: episodes a brain finishes before it may be judged solved",
    )
    eval_episodes: int = _setting(
        100,
        _between(1, MAX_EPISODES, why=" (episodes are played side by side, one env each)"),
        "gymnasium: fresh seeded episodes that judge the best genome (solved: mean return >= "
        "solve_return)",
    )
    solve_return: float | Literal["env"] = _setting(
        "env", None, 'gymnasium: the mean return that solves; "env": the env\'s reward_threshold'
    )
    rescore: int | Literal["auto"] = _setting(
        "auto",
        None,
        "python, gymnasium steady: the best agents by score scored again after every batch, "
        "each score the mean of all its evaluations (a random task's leaders lead partly by "
        "luck; rtNEAT only: a generation scores everyone anew); auto: 1 for gymnasium steady, 0 "
        "otherwise",
    )

    def __post_init__(self) -> None:
        if self.fitness_transform == "auto":  # resolved here: config.toml says which it was
            resolved = "rank" if self.type == "gymnasium" else "none"
            object.__setattr__(self, "fitness_transform", resolved)
        if self.rescore == "auto":
            steady_gym = self.type == "gymnasium" and self.mode == "steady"
            object.__setattr__(self, "rescore", 1 if steady_gym else 0)


_length = _between(
    0, MAX_WORLD, open_low=True, why=_WORLD_WHY
)  # pixels: a frame the renderer can draw
_position = _between(0, MAX_WORLD, why=_WORLD_WHY)


MAX_WORKERS = 1024


def _scheduler_address(value: Any) -> str | None:
    if value == "":
        return None
    host, _, port = str(value).removeprefix("tcp://").rpartition(":")
    if not str(value).startswith("tcp://") or not host or not port.isdigit():
        return 'is not a Dask scheduler address, "tcp://HOST:PORT" (or "": worker processes here)'
    return None


@dataclass(frozen=True)
class EvaluationConfig:
    """How a task scored in Python is evaluated: K children bred at once from the population as
    it stands, scored side by side, inserted in child order. The same K gives the same bits with
    any number of workers, here or on a cluster; K = 1 is one replacement at a time."""

    workers: int = _setting(
        1,
        _between(1, MAX_WORKERS),
        "gymnasium: steady: worker processes that play the batch's episodes; realtime: the "
        "sub-envs in subprocesses (Gymnasium's AsyncVectorEnv); 1: in the run's own process",
    )
    batch: int = _setting(
        1,
        _between(1, MAX_WORKERS),
        "K, children bred and scored at once (gymnasium, python); given workers and no batch: "
        "the number of workers",
    )
    scheduler: str = _setting(
        "",
        _scheduler_address,
        'gymnasium steady: a Dask scheduler, "tcp://HOST:PORT", whose workers play the episodes',
    )


# Keys that say where a run computes, not what: left out of a config's digest (the same run
# on 1 or 16 workers is the same run).
EXECUTION_KEYS = {"evaluation": ("workers", "scheduler")}


@dataclass(frozen=True)
class GameConfig:
    """The 2D real-time game world (thesis §4.3, §5.2); lengths in pixels, y pointing up."""

    width: float = _setting(800.0, _length, "world width")
    height: float = _setting(600.0, _length, "world height")
    tick_rate: int = _setting(
        60, _between(1, MAX_TICK_RATE), "simulation ticks per simulated second"
    )
    max_speed: float = _setting(
        150.0,
        _between(0, MAX_DEV, open_low=True, why=_DEV_WHY),
        "speed at |tanh(output)| = 1, pixels per second",
    )
    objective: Literal["circle", "frame"] = _setting("circle", None, "circle (eq. 14) or fig. 18")
    radius: float = _setting(100.0, _length, "circle radius R of eq. 14 (100, 60, 20)")
    centre_x: float = _setting(460.0, _position, "objective centre, a little right of the middle")
    centre_y: float = _setting(360.0, _position, "objective centre, a little above the middle")
    frame_half_width: float = _setting(200.0, _length, "frame: half width of its centre line")
    frame_half_height: float = _setting(130.0, _length, "frame: half height of its centre line")
    frame_half_thickness: float = _setting(20.0, _length, "frame: half the band's thickness")
    spawn_x: float = _setting(50.0, _position, "centre of the spawn cluster (bottom-left)")
    spawn_y: float = _setting(50.0, _position, "centre of the spawn cluster (bottom-left)")
    spawn_radius: float = _setting(
        40.0, _between(0, MAX_WORLD, why=_WORLD_WHY), "agents spawn uniformly in this disc"
    )


_ADDED_MUTATION_KEYS = {"weight_mutation": "one", "weight_gene_prob": 0.8, "weight_bound": 0.0}
# Keys added after results were published, each with the value that behaves as before it
# existed: a config holding it hashes as it did (so `docs/results/` keeps its config hashes and
# a sweep its finished runs), and a checkpoint saved before the key resumes with it.
ADDED_KEYS: dict[str, dict[str, Any]] = {
    "run": {"algorithm": "rtneat"},
    "neat": {"elitism_min_size": 6, "stagnation": 15, "interspecies_mating_rate": 0.001},
    "population": {"initial_weight_distribution": "normal"},
    "mutation": _ADDED_MUTATION_KEYS,
    "explore_mutation": _ADDED_MUTATION_KEYS,
    "exploit_mutation": _ADDED_MUTATION_KEYS,
    "eda": {"gate": 1.0},
    "task": {
        "fitness": "",
        "fitness_transform": "none",
        "fitness_offset": 0.0,
        "fitness_scale": 1.0,
        "env_id": "",
        "env_kwargs": {},
        "mode": "steady",
        "episodes": 1,
        "eval_episodes": 100,
        "solve_return": "env",
        "rescore": 0,
    },
    "evaluation": {"batch": 1},
}


ADDED_SECTIONS = frozenset({"neat", "evaluation"})


def with_added_keys(data: Mapping[str, Any]) -> dict[str, Any]:
    """A resolved config saved before some `ADDED_KEYS` existed, with their earlier values."""
    filled = {k: dict(v) if isinstance(v, Mapping) else v for k, v in data.items()}
    for section, keys in ADDED_KEYS.items():
        values = filled.get(section)
        if isinstance(values, dict):
            for key, earlier in keys.items():
                values.setdefault(key, earlier)
    return filled


@dataclass(frozen=True)
class Config:
    experiment: ExperimentConfig = field(default_factory=ExperimentConfig)
    run: RunConfig = field(default_factory=RunConfig)
    population: PopulationConfig = field(default_factory=PopulationConfig)
    speciation: SpeciationConfig = field(default_factory=SpeciationConfig)
    mutation: MutationConfig = field(default_factory=MutationConfig)
    schedule: ScheduleConfig = field(default_factory=ScheduleConfig)
    # The explorative schedule's parameters: [mutation]'s defaults; table 7 for xor3-explore-40.
    explore_mutation: MutationConfig = field(default_factory=MutationConfig)
    exploit_mutation: ExploitMutationConfig = field(default_factory=ExploitMutationConfig)
    eda: EdaConfig = field(default_factory=EdaConfig)
    neat: NeatConfig = field(default_factory=NeatConfig)
    network: NetworkConfig = field(default_factory=NetworkConfig)
    task: TaskConfig = field(default_factory=TaskConfig)
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)
    game: GameConfig = field(default_factory=GameConfig)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        return dataclasses.asdict(self)

    def to_toml(self) -> str:
        return tomli_w.dumps(self.to_dict())

    def digest(self) -> str:
        """A short hash of the fully resolved config (the experiment's description excluded;
        keys added later, while they hold their `ADDED_KEYS` value, too)."""
        data = self.to_dict()
        data["experiment"].pop("description", None)
        for section, keys in ADDED_KEYS.items():
            for key, earlier in keys.items():
                if data[section][key] == earlier:
                    del data[section][key]
        for section, names in EXECUTION_KEYS.items():
            for key in names:
                del data[section][key]
        data = {  # a section added later, all its values as before it existed
            name: values for name, values in data.items() if values or name not in ADDED_SECTIONS
        }
        text = json.dumps(data, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def __post_init__(self) -> None:
        """Every key checked as loading checks it, however the Config is made (`replace`,
        `dataclasses.replace`, by hand): the compiled core trusts what it is given."""
        for name, kind in section_types().items():
            section = getattr(self, name)
            if not isinstance(section, kind):
                raise ConfigError(f"{name}: {_describe(section)} is not a {kind.__name__}")
            _check_section(name, section)

    def replace(self, **sections: Any) -> Config:
        return dataclasses.replace(self, **sections)


def _describe(value: Any) -> str:
    return (
        repr(value)
        if isinstance(value, str)
        else json.dumps(value)
        if isinstance(value, list)
        else str(value)
    )


def _type_name(hint: Any) -> str:
    if get_origin(hint) is Literal:
        return " or ".join(repr(c) for c in get_args(hint))
    if get_origin(hint) is list:
        return "a list"
    return {int: "an integer", float: "a number", str: "a string", bool: "a boolean"}.get(
        hint, str(hint)
    )


def _coerce(path: str, value: Any, hint: Any) -> Any:
    """`value` converted to the annotated type, or ConfigError naming path, value and type."""
    origin = get_origin(hint)
    if origin is Literal:
        choices = get_args(hint)
        if value not in choices:
            allowed = ", ".join(repr(c) for c in choices)
            raise ConfigError(f"{path}: {_describe(value)} is not one of {allowed}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{path}: {_describe(value)} is not a boolean (true or false)")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{path}: {_describe(value)} is not an integer")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{path}: {_describe(value)} is not a number")
        if not math.isfinite(value):
            raise ConfigError(f"{path}: {_describe(value)} is not a finite number")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{path}: {_describe(value)} is not a string")
        return value
    if origin is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{path}: {_describe(value)} is not a table (key = value, ...)")
        try:
            json.dumps(value, allow_nan=False)  # checkpoints and summaries are JSON
        except (TypeError, ValueError):
            raise ConfigError(
                f"{path}: {value} holds a value JSON cannot keep (allowed: strings, finite "
                "numbers, booleans, arrays and tables)"
            ) from None
        return dict(value)
    if origin is list:
        (item_hint,) = get_args(hint)
        if not isinstance(value, list):
            raise ConfigError(f"{path}: {_describe(value)} is not a list")
        return [_coerce(f"{path}[{i}]", v, item_hint) for i, v in enumerate(value)]
    if origin in (types.UnionType, typing.Union):
        if value is None and type(None) in get_args(hint):
            return None
        for option in get_args(hint):
            if option is type(None):
                continue
            try:
                return _coerce(path, value, option)
            except ConfigError:
                pass
        names = " or ".join(_type_name(option) for option in get_args(hint))
        raise ConfigError(f"{path}: {_describe(value)} is not {names}")
    raise TypeError(f"unsupported config annotation {hint!r} at {path}")  # a bug, not user input


def _build_section(name: str, cls: type, values: Mapping[str, Any]) -> Any:
    """The section of `values`, unknown keys refused (the values are checked by `Config`)."""
    fields = [f.name for f in dataclasses.fields(cls)]
    for key in values:
        if key not in fields:
            allowed = ", ".join(fields)
            raise ConfigError(f"{name}.{key}: unknown key (the keys of [{name}] are: {allowed})")
    return cls(**values)


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _check_section(name: str, section: Any) -> None:
    """Each key of `section` of the right type and range, or ConfigError naming its path; an
    int given for a float is stored as the float (as loading does)."""
    kind: type = type(section)
    hints = _hints(kind)
    for f in dataclasses.fields(section):
        path = f"{name}.{f.name}"
        value = getattr(section, f.name)
        coerced = _coerce(path, value, hints[f.name])
        check = f.metadata.get("check")
        problem = check(coerced) if check is not None else None
        if problem:
            raise ConfigError(f"{path}: {_describe(value)} {problem}")
        if coerced is not value:
            object.__setattr__(section, f.name, coerced)  # the same value, in its own type


@functools.cache
def section_types() -> dict[str, type]:
    hints = _hints(Config)
    return {f.name: hints[f.name] for f in dataclasses.fields(Config)}


def config_from_dict(data: Mapping[str, Any]) -> Config:
    """Build and validate a Config from nested TOML-like data."""
    sections = section_types()
    built = {}
    for name, values in data.items():
        if name not in sections:
            allowed = ", ".join(sections)
            raise ConfigError(f"[{name}]: unknown section (the sections are: {allowed})")
        if not isinstance(values, Mapping):
            raise ConfigError(f"{name}: {_describe(values)} is not a table of settings")
        built[name] = _build_section(name, sections[name], values)
    config = Config(**built)
    validate(config)
    return config


def validate(config: Config) -> None:
    """Checks that span several keys."""
    task = config.task
    if task.type == "truth_table":
        tables = {"inputs": task.inputs, "outputs": task.outputs}
        for key, rows in tables.items():
            if not isinstance(rows, list):
                raise ConfigError(
                    f"task.{key}: {rows} is a count; a truth table takes rows (a list of lists)"
                )
        inputs, outputs = task.inputs, task.outputs
        assert isinstance(inputs, list) and isinstance(outputs, list)  # just checked
        if not inputs:
            raise ConfigError("task.inputs: a truth table needs at least one input row")
        if len(outputs) != len(inputs):
            raise ConfigError(
                f"task.outputs: {len(outputs)} rows, but task.inputs has {len(inputs)}"
            )
        for key, rows in (("inputs", inputs), ("outputs", outputs)):
            widths = {len(r) for r in rows}
            if len(widths) != 1 or 0 in widths:
                raise ConfigError(f"task.{key}: rows must all have the same non-zero length")
    if task.type == "gymnasium":
        _validate_gymnasium(task)
    if task.type == "python":
        for key, count in (("inputs", task.inputs), ("outputs", task.outputs)):
            if isinstance(count, list) or not 1 <= count <= MAX_TASK_WIDTH:
                raise ConfigError(
                    f"task.{key}: {_describe(count)} is not a count; a python task takes the "
                    f"number of its network's {key}, an integer in [1, {MAX_TASK_WIDTH}]"
                )
        check_fitness_name(task.fitness)
    elif task.fitness:
        raise ConfigError(
            f'task.fitness: {task.fitness!r} is used only by task.type = "python" '
            f"(task.type is {task.type!r})"
        )
    _validate_transform(task)
    _validate_evaluation(config.evaluation, task)
    _validate_rescore(task, config.population.size)
    _validate_schedule(config)
    _validate_algorithm(config)
    if config.speciation.threshold < config.speciation.threshold_floor:
        raise ConfigError(
            f"speciation.threshold: {config.speciation.threshold} is below "
            f"speciation.threshold_floor ({config.speciation.threshold_floor})"
        )
    check_name(config.experiment.name)
    # A python task may drive a real-time Population, where m only counts ticks: its steady
    # runs check m against |P| when they start (`experiments.runner.Run`).
    steady = task.type not in PYTHON_FITNESS_TASKS or (
        task.type == "gymnasium" and task.mode == "steady"
    )
    check_min_lifetime(config, config.run.reproductions, steady=steady)
    if task.type == "game":
        validate_world(config.game)
    check_memory(config, config.population.size)


def _validate_gymnasium(task: TaskConfig) -> None:
    """The keys of a Gymnasium task that need no env to check (the env's spaces are checked when
    the run makes it, before any work)."""
    if not task.env_id.strip():
        raise ConfigError(
            'task.env_id: a gymnasium task needs a registered environment id, e.g. "CartPole-v1"'
        )
    if len(task.env_id) > MAX_NAME or any(ord(c) < 32 for c in task.env_id):
        raise ConfigError(
            f"task.env_id: {task.env_id[:MAX_NAME]!r}... is not an environment id (at most "
            f"{MAX_NAME} printable characters)"
        )


def check_fitness_name(name: str) -> None:
    """`task.fitness` names a function as `package.module:function` (empty: given in Python)."""
    module, _, function = name.partition(":")
    dotted = all(part.isidentifier() for part in module.split(".")) and all(
        part.isidentifier() for part in function.split(".")
    )
    if name and not (module and function and dotted):
        raise ConfigError(
            f'task.fitness: {name!r} is not "package.module:function" (a module Python can '
            "import, a colon, then the function's name in it)"
        )


def _validate_rescore(task: TaskConfig, size: int) -> None:
    """Scoring again is for tasks scored in Python, in steady state, and at most |P| agents."""
    rescore = task.rescore
    assert isinstance(rescore, int)  # (resolved from "auto" when the task was made)
    if not 0 <= rescore <= size:
        raise ConfigError(f"task.rescore: {rescore} must be in [0, population.size = {size}]")
    steady = task.type == "python" or (task.type == "gymnasium" and task.mode == "steady")
    if rescore and not steady:
        raise ConfigError(
            f"task.rescore: {rescore} applies to tasks scored in Python in steady state "
            f"(task.type {task.type!r}{', realtime' if task.type == 'gymnasium' else ''}): use 0"
        )


def _validate_transform(task: TaskConfig) -> None:
    """The transform is for fitness that comes from Python; its settings are never ignored."""
    if task.fitness_transform != "none" and task.type not in PYTHON_FITNESS_TASKS:
        raise ConfigError(
            f"task.fitness_transform: {task.fitness_transform!r} applies to fitness from Python "
            f"(task.type {', '.join(sorted(PYTHON_FITNESS_TASKS))}); task.type is {task.type!r}, "
            'use "none"'
        )
    for key, value, default, transform in (
        ("fitness_offset", task.fitness_offset, 0.0, "offset"),
        ("fitness_scale", task.fitness_scale, 1.0, "softplus"),
    ):
        if value != default and task.fitness_transform != transform:
            raise ConfigError(
                f"task.{key}: {value} is used only with task.fitness_transform = {transform!r} "
                f"(it is {task.fitness_transform!r})"
            )


def _validate_evaluation(evaluation: EvaluationConfig, task: TaskConfig) -> None:
    """Batches are for tasks scored in Python; workers for Gymnasium's steady runs."""
    steady_gym = task.type == "gymnasium" and task.mode == "steady"
    if evaluation.workers != 1 and task.type != "gymnasium":
        raise ConfigError(
            f"evaluation.workers: {evaluation.workers} applies to gymnasium tasks (their "
            "episodes are played by workers); use 1"
        )
    if evaluation.scheduler and not steady_gym:
        raise ConfigError(
            f"evaluation.scheduler: {evaluation.scheduler!r} applies to gymnasium tasks in "
            'steady mode (their episodes are played on the cluster); use ""'
        )
    if evaluation.batch > 1 and not (task.type == "python" or steady_gym):
        raise ConfigError(
            f"evaluation.batch: {evaluation.batch} applies to tasks scored in Python (task.type "
            f'"python", or "gymnasium" with task.mode "steady"); this one is {task.type!r}'
            f"{' in real time' if task.type == 'gymnasium' else ''}: use 1"
        )
    if evaluation.scheduler and evaluation.workers > 1:
        raise ConfigError(
            f"evaluation.workers: {evaluation.workers} with evaluation.scheduler "
            f"{evaluation.scheduler!r}: the cluster's workers play the episodes; use 1"
        )


def check_name(name: str) -> None:
    """`experiment.name` names the default run directory, so it must be a name, never a path."""
    bad = (
        not name
        or len(name) > MAX_NAME
        or name.startswith(".")
        or any(c in name for c in "/\\:")
        or any(ord(c) < 32 for c in name)
    )
    if bad:
        raise ConfigError(
            f"experiment.name: {name!r} is not a plain name (allowed: 1 to {MAX_NAME} "
            "characters, no '/', '\\', ':' or control characters, not starting with '.')"
        )


def check_min_lifetime(config: Config, budget: int, *, steady: bool = True) -> None:
    """Refuse a minimum lifetime m no agent could reach before the run would idle.

    Truth tables and vector agents do one replacement a tick. The initial agents start at age
    ceil(m) (eligible at once), a child at 0, and no schedule resets an age there, so at most
    ceil(m) - 1 agents are younger than m at a tick: someone is always eligible iff m <= |P|.
    Above it, after |P| births every agent is too young and the run idles; a budget of at most
    |P| never needs a child to age. The game counts m in seconds (m·tick_rate ticks), starts
    every age at 0 and its schedules reset ages, but it runs a fixed number of ticks, so it
    never idles: there m only has to fit the 64-bit age counters.
    """
    pop = config.population
    m = pop.min_lifetime
    if config.run.algorithm == "neat":
        return  # every genome is scored before it is judged: m protects no one in generations
    if config.task.type == "gymnasium" and config.task.mode == "realtime":
        return  # m counts env steps, and every env step is a tick: the run never idles
    if not steady and config.task.type != "game":
        return
    if config.task.type == "game":
        rate = config.game.tick_rate
        if m * rate > MAX_COUNT:
            raise ConfigError(
                f"population.min_lifetime: {m} s is {m * rate:g} ticks at game.tick_rate {rate}; "
                f"must be at most {MAX_COUNT / rate:g} s (2**62 ticks)"
            )
        return
    if m > pop.size and budget > pop.size:
        raise ConfigError(
            f"population.min_lifetime: {m} is more than population.size ({pop.size}): one tick is "
            f"one replacement here, so after {pop.size} births every agent would be younger than "
            f"m and the run would idle; allowed: 0 <= min_lifetime <= {pop.size} (or a budget "
            f"of at most {pop.size} reproductions)"
        )


def validate_world(game: GameConfig) -> None:
    """Positions inside the `width × height` world (the renderer draws nothing outside it)."""
    for key, value, limit in (
        ("centre_x", game.centre_x, game.width),
        ("centre_y", game.centre_y, game.height),
        ("spawn_x", game.spawn_x, game.width),
        ("spawn_y", game.spawn_y, game.height),
    ):
        if not 0.0 <= value <= limit:
            raise ConfigError(f"game.{key}: {value} is outside the world [0, {limit}]")


def task_shape(task: TaskConfig) -> tuple[int, int]:
    """(inputs, outputs) of the task's networks: counts of a python task, widths of a truth
    table's rows (1 where a table has no rows yet)."""

    def width(value: list[list[float]] | int) -> int:
        if isinstance(value, int):
            return value
        return len(value[0]) if value and value[0] else 1

    return width(task.inputs), width(task.outputs)


def estimated_bytes(config: Config, agents: int) -> int:
    """A generous estimate of the memory `agents` agents take (genomes as Python objects,
    species representatives, the packed arrays, and for the game the world and the brains)."""
    task = config.task
    if task.type == "vector_agents":
        return agents * BYTES_PER_VECTOR_AGENT
    if task.type == "game":
        inputs, outputs = 2, 2
    else:
        inputs, outputs = task_shape(task)
    genes = inputs + 1 + outputs + (inputs + 1) * outputs
    per_agent = BYTES_PER_AGENT + genes * BYTES_PER_GENE
    if task.type == "game":
        per_agent += BYTES_PER_GAME_AGENT
    return agents * per_agent


# About twice what tracemalloc measures at a run's start (xor3 1.5 kB, vector agents 0.3 kB and
# the game 3.6 kB an agent), leaving room for genomes to grow.
BYTES_PER_VECTOR_AGENT = 1_000
BYTES_PER_AGENT = 1_000
BYTES_PER_GENE = 200
BYTES_PER_GAME_AGENT = 2_000


def available_memory() -> int | None:
    """Bytes this process may still allocate: MemAvailable, capped by a cgroup limit."""
    found: list[int] = []
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                found.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    try:
        limit = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        used = Path("/sys/fs/cgroup/memory.current").read_text().strip()
        if limit != "max":
            found.append(int(limit) - int(used))
    except (OSError, ValueError):
        pass
    if not found:
        try:
            found.append(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (ValueError, OSError, AttributeError):
            return None
    return max(0, min(found))


def check_memory(config: Config, agents: int, key: str = "population.size") -> None:
    """Refuse a population whose estimated memory is more than this machine has available."""
    need = estimated_bytes(config, agents)
    have = available_memory()
    if have is not None and need > have:
        raise ConfigError(
            f"{key}: {agents} agents need about {need / 2**30:.1f} GiB, more than the "
            f"{have / 2**30:.1f} GiB available on this machine (allowed here: at most "
            f"{max(2, agents * have // max(need, 1))} agents)"
        )


# The task types generational NEAT runs (`run.algorithm = "neat"`) so far.
GENERATIONAL_TASKS = ("truth_table", "python", "gymnasium", "game")


def _validate_algorithm(config: Config) -> None:
    task = config.task
    if config.run.algorithm == "neat" and task.type == "gymnasium" and task.mode != "steady":
        raise ConfigError(
            "run.algorithm: 'neat' replaces the whole population at once, and task.mode "
            "'realtime' replaces one brain at a time: use task.mode = 'steady'"
        )
    if config.run.algorithm == "neat" and task.type not in GENERATIONAL_TASKS:
        raise ConfigError(
            f"run.algorithm: 'neat' runs truth-table, python, gymnasium and game tasks; task.type is "
            f"{task.type!r} (allowed: {', '.join(map(repr, GENERATIONAL_TASKS))}, or "
            f"run.algorithm = 'rtneat')"
        )


def _validate_schedule(config: Config) -> None:
    schedule = config.schedule
    if schedule.kind == "none":
        return
    if config.task.type not in NETWORK_TASKS:
        raise ConfigError(
            f"schedule.kind: {schedule.kind!r} mutates NEAT networks, but task.type is "
            f'{config.task.type!r} (use "none")'
        )
    if schedule.kind == "combined":
        # x + b <= 1 keeps the worst x% and the range [a, b] apart at every |P| (floors add up).
        top, worst = schedule.exploit_range[1], schedule.explore_fraction
        if Fraction(str(top)) + Fraction(str(worst)) > 1:
            raise ConfigError(
                f"schedule.explore_fraction: {worst} overlaps schedule.exploit_range "
                f"{_describe(schedule.exploit_range)} (need explore_fraction + b <= 1)"
            )


def parse_override(text: str) -> tuple[str, str, Any]:
    """`section.key=value` with a TOML value (a bare word is taken as a string)."""
    if "=" not in text or "." not in text.split("=", 1)[0]:
        raise ConfigError(f"--set {text!r}: expected section.key=value, e.g. run.reproductions=500")
    path, raw = text.split("=", 1)
    section, key = path.strip().split(".", 1)
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    except RecursionError:
        raise ConfigError(f"--set {path.strip()}: the value is nested too deeply") from None
    return section, key, value


def merge_overrides(data: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    merged = {k: dict(v) if isinstance(v, Mapping) else v for k, v in data.items()}
    for text in overrides:
        section, key, value = parse_override(text)
        target = merged.setdefault(section, {})
        if not isinstance(target, dict):
            raise ConfigError(f"{section}: {_describe(target)} is not a table of settings")
        target[key] = value
    return merged


def merge_values(data: dict[str, Any], values: Mapping[str, Any]) -> dict[str, Any]:
    """`values` ({"section.key": value}, Python values) over `data`, as `--set` does."""
    merged = {k: dict(v) if isinstance(v, Mapping) else v for k, v in data.items()}
    for path, value in values.items():
        section, dot, key = str(path).partition(".")
        if not dot or not section or not key:
            raise ConfigError(f"{path!r}: an override is named section.key, e.g. run.reproductions")
        target = merged.setdefault(section, {})
        if not isinstance(target, dict):
            raise ConfigError(f"{section}: {_describe(target)} is not a table of settings")
        target[key] = value
    return merged


def read_toml(path: Path) -> dict[str, Any]:
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not UTF-8 text (byte {exc.start}); TOML is UTF-8") from None
    except RecursionError:
        raise ConfigError(f"{path}: not valid TOML (nested too deeply)") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror})") from None


def load_config(
    path: Path, overrides: list[str] | None = None, values: Mapping[str, Any] | None = None
) -> Config:
    """Read a TOML experiment file, apply `--set` overrides (text) and `values` (Python values
    by "section.key") and validate everything once."""
    data = read_toml(path)
    merged = merge_values(merge_overrides(data, overrides or []), values or {})
    given = {".".join(parse_override(text)[:2]) for text in overrides or []}
    evaluation, task = merged.get("evaluation"), merged.get("task")
    realtime = isinstance(task, dict) and task.get("mode") == "realtime"  # (no batches there)
    if (isinstance(evaluation, dict) and "workers" in evaluation and "batch" not in evaluation
            and not realtime):  # fmt: skip
        merged = {**merged, "evaluation": {**evaluation, "batch": evaluation["workers"]}}
    return config_from_dict(_retasked(path, data, merged, given | set(map(str, values or {}))))


def _retasked(path: Path, data: dict[str, Any], merged: dict[str, Any],
              given: set[str]) -> dict[str, Any]:  # fmt: skip
    """`merged` as it runs when the overrides change the file's task type: named for the new
    task ("xor3-tuned-python"; an `experiment.name` given wins), with a warning when it keeps
    the file's `run.stop_fitness`, set for the file's own task's scale of fitness."""

    def get(tree: Any, section: str, key: str) -> Any:
        part = tree.get(section) if isinstance(tree, dict) else None
        return part.get(key) if isinstance(part, dict) else None

    before, after = get(data, "task", "type") or "truth_table", get(merged, "task", "type")
    if not isinstance(after, str) or after == before:
        return merged
    name = get(data, "experiment", "name") or path.stem
    experiment = merged.get("experiment", {})
    if "experiment.name" not in given and isinstance(name, str) and isinstance(experiment, dict):
        merged = {**merged, "experiment": {**experiment, "name": f"{name}-{after}"[:MAX_NAME]}}
    stop = get(data, "run", "stop_fitness")
    if stop is not None and "run.stop_fitness" not in given:
        warnings.warn(
            f"task.type: {after!r} replaces {name}'s {before!r}, and run.stop_fitness {stop} is "
            f"{name}'s, for its own task: set run.stop_fitness for yours",
            ConfigWarning,
            stacklevel=5,  # the caller of rtneat.load_config
        )
    return merged
