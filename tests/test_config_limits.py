"""Validation is semantic: every value is checked against what a run can do, at load, naming the
key, the value and what is allowed (issue 12, "What must hold" 1)."""

from __future__ import annotations

import dataclasses
import re
import warnings

import pytest

from rtneat.config import MAX_COUNT, check_memory, check_min_lifetime, estimated_bytes
from rtneat.errors import ConfigError
from rtneat.experiments.registry import load_experiment


@pytest.mark.parametrize(
    "override, fragment",
    [
        (
            "run.reproductions=100000000000000000000",
            "run.reproductions: 100000000000000000000 must be at most",
        ),
        (
            "run.checkpoint_every=9223372036854775807",
            "run.checkpoint_every: 9223372036854775807 must be at most",
        ),
        ("population.survival_threshold=50", "population.survival_threshold: 50 must be in (0, 1]"),
        ("population.survival_threshold=0", "population.survival_threshold: 0 must be in (0, 1]"),
        (
            "population.ineligible_fraction=1e300",
            "population.ineligible_fraction: 1e+300 must be in (0, 1]",
        ),
        (
            "mutation.mutate_weight_dev=1e308",
            "mutation.mutate_weight_dev: 1e+308 must be at most 1e+06",
        ),
        (
            "mutation.perturb_weight_dev=1e308",
            "mutation.perturb_weight_dev: 1e+308 must be at most",
        ),
        (
            "population.initial_weight_dev=1e7",
            "population.initial_weight_dev: 10000000.0 must be at most",
        ),
        ("speciation.threshold_step=1e308", "speciation.threshold_step: 1e+308 must be at most"),
        ("experiment.name='../../x'", "experiment.name: '../../x' is not a plain name"),
        ("experiment.name='a/b'", "experiment.name: 'a/b' is not a plain name"),
        ("experiment.name=''", "experiment.name: '' is not a plain name"),
    ],
)
def test_a_value_beyond_what_a_run_can_hold_is_refused_naming_the_key(override, fragment):
    with pytest.raises(ConfigError) as caught:
        load_experiment("xor3", [override])
    assert fragment in str(caught.value)
    assert "\n" not in str(caught.value)


def test_vector_agents_steps_and_game_worlds_are_capped():
    with pytest.raises(ConfigError, match=r"task.jump_max: 1e\+308 must be at most 1e\+06"):
        load_experiment("vector-agents", ["task.jump_max=1e308"])
    with pytest.raises(ConfigError, match="game.width: 200000 must be at most 10000"):
        load_experiment("game-circle-100", ["game.width=200000"])
    with pytest.raises(ConfigError, match="game.radius: 1e\\+308 must be at most 10000"):
        load_experiment("game-circle-100", ["game.radius=1e308"])
    with pytest.raises(
        ConfigError, match=r"game.centre_x: 9000.0 is outside the world \[0, 800.0\]"
    ):
        load_experiment("game-circle-100", ["game.centre_x=9000"])


def test_a_budget_of_2_to_the_62_is_the_largest_accepted():
    assert (
        load_experiment("xor3", [f"run.reproductions={MAX_COUNT}"]).run.reproductions == MAX_COUNT
    )
    with pytest.raises(ConfigError):
        load_experiment("xor3", [f"run.reproductions={MAX_COUNT + 1}"])


def _refusal(override: str) -> str:
    with pytest.raises(ConfigError) as caught:
        load_experiment("xor3", [override])
    return str(caught.value)


def test_a_min_lifetime_above_the_population_that_would_idle_is_refused():
    message = _refusal("population.min_lifetime=1e9")
    assert message.startswith("population.min_lifetime: 1000000000.0 is more than population.size")
    assert "0 <= min_lifetime <= 50" in message
    # A schedule does not change the bound (truth-table schedules keep ages).
    with pytest.raises(ConfigError, match="population.min_lifetime"):
        load_experiment("xor3-combined-1", ["population.min_lifetime=1e6"])
    # m = |P| never idles: at most ceil(m) - 1 agents are ever younger than m.
    assert load_experiment("xor3", ["population.min_lifetime=50"]).population.min_lifetime == 50
    # With a budget of at most |P| no child ever has to age.
    config = load_experiment("xor3", ["population.min_lifetime=1e9", "run.reproductions=50"])
    with pytest.raises(ConfigError, match="population.min_lifetime"):
        check_min_lifetime(config, 51)  # what `rtneat resume --reproductions 51` asks


def test_m_at_most_the_population_never_leaves_a_tick_without_a_birth():
    from rtneat.experiments.runner import Run

    config = load_experiment(
        "xor2-connected",
        ["population.size=12", "population.min_lifetime=12", "run.reproductions=60"],
    )
    run = Run(config, 1, None)
    run.advance(60)
    assert run.core.agents.ticks[0] == run.reproductions == 60


def test_the_game_counts_min_lifetime_in_seconds_times_the_tick_rate():
    assert load_experiment("game-circle-100", ["population.min_lifetime=1e6"])  # ticks bound it
    with pytest.raises(ConfigError, match=r"population.min_lifetime: 1e\+17 s is 6e\+18 ticks"):
        load_experiment("game-circle-100", ["population.min_lifetime=1e17"])


def test_a_population_larger_than_the_memory_is_refused_before_anything_is_allocated():
    message = _refusal("population.size=1000000000")
    assert message.startswith("population.size: 1000000000 agents need about")
    assert "GiB available on this machine" in message
    game = load_experiment("game-circle-100")
    with pytest.raises(ConfigError, match="--agents: 1000000000 agents need about"):
        check_memory(game, 10**9, "--agents")
    assert estimated_bytes(game, 100) < 10**7


@pytest.mark.parametrize(
    "text", ["[run]\nreproductions = " + "[" * 5000 + "]" * 5000, b"\xff\xfe[run]"]
)
def test_deep_or_non_utf8_toml_is_one_config_error(tmp_path, text):
    path = tmp_path / "bad.toml"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    with pytest.raises(ConfigError, match="bad.toml: not"):
        load_experiment(str(path))


@pytest.mark.parametrize(
    ("section", "key", "value", "words"),
    [
        (
            "population",
            "survival_threshold",
            50.0,
            "population.survival_threshold: 50.0 must be in",
        ),
        ("speciation", "c3", float("nan"), "speciation.c3: nan is not a finite number"),
        ("mutation", "add_node_prob", 1.7, "mutation.add_node_prob: 1.7 is not a probability"),
        ("explore_mutation", "add_node_prob", -1.0, "explore_mutation.add_node_prob: -1.0"),
        ("population", "size", "20", "population.size: '20' is not an integer"),
        ("network", "mode", "sideways", "network.mode: 'sideways' is not one of"),
    ],
)
def test_a_config_made_in_python_gets_the_checks_of_a_loaded_one(section, key, value, words):
    config = load_experiment("xor3", [])
    changed = dataclasses.replace(getattr(config, section), **{key: value})
    with pytest.raises(ConfigError, match=re.escape(words)):
        config.replace(**{section: changed})
    with pytest.raises(ConfigError, match=re.escape(words)):
        dataclasses.replace(config, **{section: changed})


def test_a_config_made_in_python_stores_an_int_given_for_a_float_as_loading_does():
    config = load_experiment("xor3", [])
    changed = config.replace(population=dataclasses.replace(config.population, min_lifetime=3))
    assert changed.population.min_lifetime == 3.0
    assert isinstance(changed.population.min_lifetime, float)
    assert changed == load_experiment("xor3", ["population.min_lifetime=3"])
    with pytest.raises(ConfigError, match="population: 3 is not a PopulationConfig"):
        config.replace(population=3)


def test_a_config_whose_task_type_changes_is_renamed_and_warns_of_the_kept_stop():
    import rtneat
    from rtneat.errors import ConfigWarning

    python = {"task.type": "python", "task.inputs": 2, "task.outputs": 1}
    with pytest.warns(ConfigWarning, match=r"run.stop_fitness 0.98 is xor3-tuned's"):
        config = rtneat.load_config("xor3-tuned", python)
    assert config.experiment.name == "xor3-tuned-python"
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConfigWarning)  # no warning: both are the caller's
        own = rtneat.load_config(
            "xor3-tuned", {**python, "run.stop_fitness": 100.0, "experiment.name": "mine"}
        )
    assert (own.experiment.name, own.run.stop_fitness) == ("mine", 100.0)
    assert rtneat.load_config("xor3-tuned").experiment.name == "xor3-tuned"
