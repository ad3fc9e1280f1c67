"""Typed, frozen experiment config: TOML in, one clear error out.

Every section is a frozen dataclass whose defaults reproduce the thesis (table 2, §5.1). Loading
rejects unknown sections and keys, wrong types and out-of-range values, naming the key path, the
value and what is allowed (`mutation.add_node_prob: 1.7 is not a probability in [0, 1]`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any, Literal, get_args, get_origin

import tomli_w

from rtneat.errors import ConfigError

Check = Callable[[Any], str | None]  # returns what is allowed when the value is not


def _probability(value: Any) -> str | None:
    return None if 0.0 <= value <= 1.0 else "is not a probability in [0, 1]"


def _at_least(bound: float) -> Check:
    def check(value: Any) -> str | None:
        return None if value >= bound else f"must be at least {bound}"

    return check


def _above(bound: float) -> Check:
    def check(value: Any) -> str | None:
        return None if value > bound else f"must be greater than {bound}"

    return check


def _every(minimum: int) -> Check:
    def check(value: Any) -> str | None:
        return (
            None if value == "auto" or value >= minimum else f'must be at least {minimum} or "auto"'
        )

    return check


def _setting(default: Any, check: Check | None = None, doc: str = "") -> Any:
    metadata = {"check": check, "doc": doc}
    if isinstance(default, list):
        return field(default_factory=lambda: list(default), metadata=metadata)
    return field(default=default, metadata=metadata)


def _probability_setting(default: float, doc: str = "") -> Any:
    return _setting(default, _probability, doc)


@dataclass(frozen=True)
class ExperimentConfig:
    name: str = "custom"
    description: str = ""


@dataclass(frozen=True)
class RunConfig:
    reproductions: int = _setting(8000, _at_least(0), "replacement budget")
    stop_fitness: float = _setting(0.98, None, "stop once the best raw fitness reaches this")
    checkpoint_every: int = _setting(1000, _at_least(0), "reproductions between checkpoints")
    metrics_every: int = _setting(10, _at_least(1), "reproductions between metrics rows")


@dataclass(frozen=True)
class PopulationConfig:
    size: int = _setting(50, _at_least(2), "|P|, the number of agents")
    target_species: int = _setting(5, _at_least(1), "species count the dynamic threshold aims at")
    min_lifetime: float = _setting(
        12.0, _at_least(0), "m: reproductions (truth tables, vectors) or simulated seconds (game)"
    )
    ineligible_fraction: float = _setting(0.25, _above(0), "I of eq. 11")
    initial_connections: Literal["none", "full"] = _setting("full")
    initial_weight_dev: float = _setting(1.0, _at_least(0), "σ of the initial weights N(0, σ)")
    crossover_prob: float = _probability_setting(0.75, "else the child clones one parent")
    survival_threshold: float = _setting(
        0.4, _above(0), "parents come from this top fraction of their species"
    )


@dataclass(frozen=True)
class SpeciationConfig:
    c1: float = _setting(1.0, _at_least(0), "excess coefficient of eq. 9")
    c2: float = _setting(1.0, _at_least(0), "disjoint coefficient of eq. 9")
    c3: float = _setting(0.1, _at_least(0), "weight coefficient of eq. 9")
    threshold: float = _setting(1.0, _above(0), "initial compatibility threshold δt")
    threshold_step: float = _setting(0.05, _at_least(0), "nudge of δt toward the target")
    threshold_floor: float = _setting(0.05, _above(0), "δt never goes below this")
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
    """NEAT mutator parameters (thesis table 2, fig. 20)."""

    add_connection_prob: float = _probability_setting(0.2)
    remove_connection_prob: float = _probability_setting(0.1)
    add_node_prob: float = _probability_setting(0.05)
    remove_node_prob: float = _probability_setting(0.0)
    remove_node_threshold: int = _setting(0, _at_least(0))
    mutate_state_prob: float = _probability_setting(0.0)
    mutate_weight_prob: float = _probability_setting(0.6)
    perturb_weight_prob: float = _probability_setting(0.9)
    perturb_weight_dev: float = _setting(0.1, _at_least(0))
    mutate_weight_mean: float = _setting(0.0)
    mutate_weight_dev: float = _setting(5.0, _at_least(0))
    weight_blend_factor: float = _probability_setting(0.7)


@dataclass(frozen=True)
class ExploitMutationConfig(MutationConfig):
    """The exploitative schedule's NEAT parameters (thesis table 3); the rest as in table 2."""

    add_connection_prob: float = _probability_setting(0.02)
    remove_connection_prob: float = _probability_setting(0.01)
    add_node_prob: float = _probability_setting(0.0)
    mutate_weight_prob: float = _probability_setting(0.05)
    perturb_weight_prob: float = _probability_setting(0.9)
    perturb_weight_dev: float = _setting(0.1, _at_least(0))


def _positive_fraction(value: Any) -> str | None:
    return None if 0.0 < value <= 1.0 else "must be in (0, 1]"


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


@dataclass(frozen=True)
class NetworkConfig:
    mode: Literal["feedforward", "recurrent"] = _setting("feedforward")
    activation: Literal["sigmoid", "tanh", "identity", "relu", "gauss"] = _setting("sigmoid")
    response: float = _setting(1.0, None, "slope β: sigmoid(x) = 1/(1+exp(-β·x))")


@dataclass(frozen=True)
class TaskConfig:
    type: Literal["truth_table", "vector_agents", "game"] = _setting(
        "truth_table", None, "game: the real-time world of [game], run by `rtneat game`"
    )
    inputs: list[list[float]] = _setting([], None, "truth table: input rows")
    outputs: list[list[float]] = _setting([], None, "truth table: expected output rows")
    radius: float = _setting(10.0, _above(0), "vector agents: radius of the target circle")
    spawn_range: float = _setting(50.0, _above(0), "vector agents: initial coordinates in ±range")
    jump_max: float = _setting(5.0, _above(0), "vector agents: mutation step σ at fitness 0")
    jump_min: float = _setting(0.05, _above(0), "vector agents: mutation step σ at fitness 1")


@dataclass(frozen=True)
class GameConfig:
    """The 2D real-time game world (thesis §4.3, §5.2); lengths in pixels, y pointing up."""

    width: float = _setting(800.0, _above(0), "world width")
    height: float = _setting(600.0, _above(0), "world height")
    tick_rate: int = _setting(60, _at_least(1), "simulation ticks per simulated second")
    max_speed: float = _setting(150.0, _above(0), "speed at |tanh(output)| = 1, pixels per second")
    objective: Literal["circle", "frame"] = _setting("circle", None, "circle (eq. 14) or fig. 18")
    radius: float = _setting(100.0, _above(0), "circle radius R of eq. 14 (100, 60, 20)")
    centre_x: float = _setting(460.0, None, "objective centre, a little right of the middle")
    centre_y: float = _setting(360.0, None, "objective centre, a little above the middle")
    frame_half_width: float = _setting(200.0, _above(0), "frame: half width of its centre line")
    frame_half_height: float = _setting(130.0, _above(0), "frame: half height of its centre line")
    frame_half_thickness: float = _setting(20.0, _above(0), "frame: half the band's thickness")
    spawn_x: float = _setting(50.0, None, "centre of the spawn cluster (bottom-left)")
    spawn_y: float = _setting(50.0, None, "centre of the spawn cluster (bottom-left)")
    spawn_radius: float = _setting(40.0, _at_least(0), "agents spawn uniformly in this disc")


@dataclass(frozen=True)
class Config:
    experiment: ExperimentConfig = field(default_factory=ExperimentConfig)
    run: RunConfig = field(default_factory=RunConfig)
    population: PopulationConfig = field(default_factory=PopulationConfig)
    speciation: SpeciationConfig = field(default_factory=SpeciationConfig)
    mutation: MutationConfig = field(default_factory=MutationConfig)
    schedule: ScheduleConfig = field(default_factory=ScheduleConfig)
    # The explorative schedule's parameters: table 2 by default, table 7 for xor3-explore-40.
    explore_mutation: MutationConfig = field(default_factory=MutationConfig)
    exploit_mutation: ExploitMutationConfig = field(default_factory=ExploitMutationConfig)
    eda: EdaConfig = field(default_factory=EdaConfig)
    network: NetworkConfig = field(default_factory=NetworkConfig)
    task: TaskConfig = field(default_factory=TaskConfig)
    game: GameConfig = field(default_factory=GameConfig)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        return dataclasses.asdict(self)

    def to_toml(self) -> str:
        return tomli_w.dumps(self.to_dict())

    def digest(self) -> str:
        """A short hash of the fully resolved config (the experiment's description excluded)."""
        data = self.to_dict()
        data["experiment"].pop("description", None)
        text = json.dumps(data, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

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
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, value in values.items():
        path = f"{name}.{key}"
        if key not in fields:
            allowed = ", ".join(fields)
            raise ConfigError(f"{path}: unknown key (the keys of [{name}] are: {allowed})")
        coerced = _coerce(path, value, hints[key])
        check = fields[key].metadata.get("check")
        problem = check(coerced) if check is not None else None
        if problem:
            raise ConfigError(f"{path}: {_describe(value)} {problem}")
        kwargs[key] = coerced
    return cls(**kwargs)


def section_types() -> dict[str, type]:
    hints = typing.get_type_hints(Config)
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
        if not task.inputs:
            raise ConfigError("task.inputs: a truth table needs at least one input row")
        if len(task.outputs) != len(task.inputs):
            raise ConfigError(
                f"task.outputs: {len(task.outputs)} rows, but task.inputs has {len(task.inputs)}"
            )
        for key, rows in (("inputs", task.inputs), ("outputs", task.outputs)):
            widths = {len(r) for r in rows}
            if len(widths) != 1 or 0 in widths:
                raise ConfigError(f"task.{key}: rows must all have the same non-zero length")
    _validate_schedule(config)
    if config.speciation.threshold < config.speciation.threshold_floor:
        raise ConfigError(
            f"speciation.threshold: {config.speciation.threshold} is below "
            f"speciation.threshold_floor ({config.speciation.threshold_floor})"
        )


def _validate_schedule(config: Config) -> None:
    schedule = config.schedule
    if schedule.kind == "none":
        return
    if config.task.type not in ("truth_table", "game"):  # both evolve NEAT networks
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


def read_toml(path: Path) -> dict[str, Any]:
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror})") from None


def load_config(path: Path, overrides: list[str] | None = None) -> Config:
    """Read a TOML experiment file, apply `--set` overrides and validate everything once."""
    return config_from_dict(merge_overrides(read_toml(path), overrides or []))
