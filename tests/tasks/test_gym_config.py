"""The `[task]` keys of a Gymnasium task: validated at load, each error naming its key."""

from __future__ import annotations

import pytest

from rtneat.config import config_from_dict
from rtneat.errors import ConfigError


def gym_task(**task: object) -> dict[str, dict[str, object]]:
    return {"task": {"type": "gymnasium", "env_id": "CartPole-v1", **task}}


def test_a_gymnasium_task_round_trips_through_toml_with_its_env_kwargs():
    import tomllib

    config = config_from_dict(gym_task(env_kwargs={"continuous": True, "gravity": -9.0}))
    assert config.task.env_kwargs == {"continuous": True, "gravity": -9.0}
    assert (config.task.mode, config.task.episodes, config.task.eval_episodes) == ("steady", 1, 100)
    assert config.task.solve_return == "env"
    assert config_from_dict(tomllib.loads(config.to_toml())) == config


@pytest.mark.parametrize(
    ("task", "message"),
    [
        ({"env_id": ""}, "task.env_id: a gymnasium task needs a registered environment id"),
        ({"env_id": "  "}, "task.env_id: a gymnasium task needs"),
        ({"env_id": "Cart\nPole"}, "task.env_id: 'Cart\\nPole'... is not an environment id"),
        ({"env_kwargs": 3}, "task.env_kwargs: 3 is not a table"),
        ({"env_kwargs": [1]}, "task.env_kwargs: [1] is not a table"),
        ({"mode": "fast"}, "task.mode: 'fast' is not one of 'steady', 'realtime'"),
        ({"episodes": 0}, "task.episodes: 0 must be at least 1"),
        ({"episodes": 10**6}, "task.episodes: 1000000 must be at most 10000"),
        ({"eval_episodes": 0}, "task.eval_episodes: 0 must be at least 1"),
        ({"solve_return": "high"}, "task.solve_return: 'high' is not a number or 'env'"),
    ],
)
def test_bad_gymnasium_keys_are_refused_by_name(task, message):
    with pytest.raises(ConfigError) as info:
        config_from_dict(gym_task(**task))
    assert str(info.value).startswith(message)


def test_env_kwargs_json_cannot_keep_are_refused():
    import datetime

    with pytest.raises(ConfigError, match="task.env_kwargs: .* JSON cannot keep"):
        config_from_dict(gym_task(env_kwargs={"when": datetime.date(2026, 1, 1)}))


def test_a_realtime_minimum_lifetime_counts_env_steps_and_may_exceed_the_population():
    """In real time every env step is a tick, so m above |P| never idles the run (steady state
    refuses it, as for truth tables)."""
    config = config_from_dict(
        gym_task(mode="realtime") | {"population": {"size": 10, "min_lifetime": 500.0}}
    )
    assert config.population.min_lifetime == 500.0
    with pytest.raises(ConfigError, match="population.min_lifetime: 500.0 is more than"):
        config_from_dict(gym_task() | {"population": {"size": 10, "min_lifetime": 500.0}})


def test_a_gymnasium_task_takes_the_mutation_schedules():
    config = config_from_dict(gym_task() | {"schedule": {"kind": "explore"}})
    assert config.schedule.kind == "explore"
