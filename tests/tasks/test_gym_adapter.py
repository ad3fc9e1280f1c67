"""The Gymnasium adapter (`tasks.gym`): spaces to network shapes and actions, seeded episodes side
by side, and bad envs refused by name. Gymnasium is in the test extra: these tests never skip."""

from __future__ import annotations

import importlib.util

import gymnasium
import numpy as np
import pytest
from gymnasium import spaces

from rtneat.errors import ConfigError, EnvSpaceError, UnknownEnvError
from rtneat.tasks.gym import (
    EnvBatch,
    action_map,
    check_env,
    draw_seeds,
    make_env,
    play_episodes,
    reward_threshold,
)


def test_gymnasium_is_installed_with_the_test_extra():
    assert importlib.util.find_spec("gymnasium") is not None
    assert int(gymnasium.__version__.split(".")[0]) == 1


class SpaceEnv(gymnasium.Env):
    """An env made only of the spaces a test gives it: each step rewards the action's sum and
    ends after `length` steps."""

    def __init__(self, observation_space=None, action_space=None, length=3):
        self.observation_space = observation_space or spaces.Box(-1.0, 1.0, (2, 3))
        self.action_space = action_space or spaces.Discrete(2)
        self.length = length
        self.t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self.observation_space.sample() * 0 + self.np_random.random(), {}

    def step(self, action):
        self.t += 1
        reward = float(np.sum(action))
        observation = np.full(self.observation_space.shape, self.t, dtype=np.float32)
        return observation, reward, self.t >= self.length, False, {}


gymnasium.register("rtneat-test/Spaces-v0", entry_point=SpaceEnv)


# -- spaces -----------------------------------------------------------------------------


def test_cartpole_is_four_inputs_and_a_two_way_argmax():
    actions, threshold = check_env("CartPole-v1", {}, "sigmoid")
    assert (actions.inputs, actions.outputs, actions.discrete) == (4, 2, True)
    assert threshold == 475.0
    outputs = np.array([[0.2, 0.9], [0.7, 0.1], [0.5, 0.5]])
    assert actions.act(outputs).tolist() == [1, 0, 0]  # ties to the first action


def test_a_discrete_action_with_a_start_is_offset_by_it():
    actions = action_map(spaces.Box(-1, 1, (3,)), spaces.Discrete(4, start=-2), "sigmoid")
    assert actions.outputs == 4
    assert actions.act(np.array([[0, 0, 0, 1.0], [1.0, 0, 0, 0]])).tolist() == [1, -2]


def test_a_multidimensional_box_observation_is_flattened_row_by_row():
    actions = action_map(spaces.Box(-1, 1, (2, 3)), spaces.Discrete(2), "sigmoid")
    assert actions.inputs == 6
    observations = np.arange(12, dtype=np.float32).reshape(2, 2, 3)
    assert actions.observe(observations).tolist() == [[0, 1, 2, 3, 4, 5], [6, 7, 8, 9, 10, 11]]


@pytest.mark.parametrize(
    ("activation", "outputs", "expected"),
    [
        ("sigmoid", [[0.0, 1.0], [0.5, 0.25]], [[-2.0, 1.0], [-0.5, -1.25]]),
        ("gauss", [[0.0, 1.0]], [[-2.0, 1.0]]),
        ("tanh", [[-1.0, 1.0], [0.0, 0.5]], [[-2.0, 1.0], [-0.5, 0.25]]),
        ("identity", [[-5.0, 0.5], [0.25, 9.0]], [[-2.0, 0.5], [0.25, 1.0]]),
        ("relu", [[0.0, 3.0]], [[0.0, 1.0]]),
    ],
)
def test_a_box_action_maps_the_output_range_onto_its_bounds(activation, outputs, expected):
    """Bounds low = (-2, -2), high = (1, 1): the activation's range maps affinely; identity and
    relu have no range and are clipped."""
    actions = action_map(spaces.Box(-1, 1, (3,)), spaces.Box(-2.0, 1.0, (2,)), activation)
    assert (actions.outputs, actions.discrete) == (2, False)
    got = actions.act(np.array(outputs))
    assert got.dtype == np.float32
    np.testing.assert_allclose(got, expected, rtol=1e-6)


def test_a_box_action_of_several_dimensions_keeps_its_shape():
    low, high = np.array([[0, 1], [2, 3]], np.float32), np.array([[1, 2], [3, 4]], np.float32)
    box = spaces.Box(low, high)
    actions = action_map(spaces.Box(-1, 1, (1,)), box, "sigmoid")
    assert actions.outputs == 4
    got = actions.act(np.array([[0.0, 0.5, 1.0, 0.25]]))
    assert got.shape == (1, 2, 2)
    np.testing.assert_allclose(got[0], [[0.0, 1.5], [3.0, 3.25]], rtol=1e-6)
    assert all(box.contains(a) for a in got)


def test_pendulum_and_mountain_car_continuous_map_onto_their_bounds():
    pendulum, _ = check_env("Pendulum-v1", {}, "tanh")
    assert (pendulum.inputs, pendulum.outputs) == (3, 1)
    assert pendulum.act(np.array([[-1.0], [1.0]])).ravel().tolist() == [-2.0, 2.0]
    car, threshold = check_env("MountainCarContinuous-v0", {}, "sigmoid")
    assert (car.inputs, car.outputs, threshold) == (2, 1, 90.0)
    assert car.act(np.array([[0.5]])).ravel().tolist() == [0.0]


@pytest.mark.parametrize(
    ("observation", "action", "named"),
    [
        (spaces.Discrete(16), spaces.Discrete(4), "Discrete(16)"),
        (spaces.Tuple((spaces.Discrete(2), spaces.Discrete(3))), spaces.Discrete(2), "Tuple("),
        (spaces.Box(-1, 1, (2,)), spaces.MultiDiscrete([2, 3]), "MultiDiscrete"),
        (spaces.Box(-1, 1, (2,)), spaces.MultiBinary(3), "MultiBinary"),
        (spaces.Box(-1, 1, (2,)), spaces.Box(-np.inf, np.inf, (2,)), "unbounded"),
        (spaces.Box(-1, 1, (2,)), spaces.Dict({"a": spaces.Discrete(2)}), "Dict"),
    ],
)
def test_spaces_that_do_not_fit_are_refused_by_name(observation, action, named):
    with pytest.raises(EnvSpaceError) as info:
        action_map(observation, action, "sigmoid", "rtneat-test/Spaces-v0")
    message = str(info.value)
    assert named in message and "rtneat-test/Spaces-v0" in message and "\n" not in message


def test_frozen_lake_is_refused_for_its_discrete_observation():
    with pytest.raises(EnvSpaceError, match=r"FrozenLake-v1 observes Discrete\(16\)"):
        check_env("FrozenLake-v1", {}, "sigmoid")


# -- making envs ------------------------------------------------------------------------


@pytest.mark.parametrize("env_id", ["NoSuchEnv-v0", "CartPole-v99", "nowhere/CartPole-v1"])
def test_an_unknown_env_id_is_one_line_naming_it(env_id):
    with pytest.raises(UnknownEnvError) as info:
        make_env(env_id)
    assert isinstance(info.value, ConfigError)
    message = str(info.value)
    assert message.startswith(f"task.env_id: {env_id!r} is not a registered")
    assert "\n" not in message


def test_env_kwargs_the_env_does_not_take_are_refused():
    with pytest.raises(UnknownEnvError, match=r"task.env_kwargs: 'CartPole-v1' does not take"):
        make_env("CartPole-v1", {"gravity_well": 3})


def test_env_kwargs_reach_the_env():
    env = make_env("rtneat-test/Spaces-v0", {"length": 7})
    assert env.unwrapped.length == 7
    assert reward_threshold(env) is None


# -- episodes side by side ----------------------------------------------------------------


def test_episodes_play_to_their_end_and_count_only_live_steps():
    """Lengths 3 for every sub-env; a Discrete action a rewards a: always action 1 = return 3."""
    actions = action_map(spaces.Box(-1, 1, (2, 3)), spaces.Discrete(2), "sigmoid")
    batch = EnvBatch("rtneat-test/Spaces-v0", {"length": 3}, 4, actions)
    seen: list[np.ndarray] = []

    def act(rows):
        seen.append(rows.copy())
        return np.tile([0.0, 1.0], (rows.shape[0], 1))

    returns, steps = play_episodes(batch, act, [5, 6, 7])
    assert returns.tolist() == [3.0, 3.0, 3.0]
    assert steps == 9  # three episodes of three steps; the fourth sub-env is not stepped
    assert len(seen) == 3 and all(rows.shape == (4, 6) for rows in seen)
    assert seen[1][:3].tolist() == [[1.0] * 6] * 3  # the first step's observations, flattened


def test_seeded_episodes_repeat_exactly_and_differ_by_seed():
    actions, _ = check_env("CartPole-v1", {}, "sigmoid")
    batch = EnvBatch("CartPole-v1", {}, 3, actions)
    weights = np.array([[0.0, 0.0, -1.0, 0.0], [0.0, 0.0, 1.0, 0.0]]).T

    def act(rows):
        return rows @ weights  # pushes the cart under the pole's lean: holds it for a while

    seeds = draw_seeds(np.random.default_rng(3), 3)
    first = play_episodes(batch, act, seeds)
    again = play_episodes(batch, act, seeds)
    assert first[0].tolist() == again[0].tolist() and first[1] == again[1]
    other = play_episodes(batch, act, seeds + 1)
    assert other[0].tolist() != first[0].tolist()
    assert first[1] == int(first[0].sum())  # CartPole: one reward of 1 per step


def test_a_network_that_pushes_one_way_drops_the_pole_quickly():
    actions, _ = check_env("CartPole-v1", {}, "sigmoid")
    batch = EnvBatch("CartPole-v1", {}, 5, actions)
    returns, steps = play_episodes(batch, lambda rows: np.tile([1.0, 0.0], (5, 1)), range(5))
    assert np.all(returns < 30) and steps == int(returns.sum())


# -- real time: every brain in its own sub-env ----------------------------------------------


def realtime_world(size: int, length: int, episodes: int = 1, solve: float = 2.0):
    from rtneat.config import config_from_dict
    from rtneat.tasks.gym import RealtimeEpisodes

    config = config_from_dict(
        {
            "task": {
                "type": "gymnasium",
                "env_id": "rtneat-test/Spaces-v0",
                "env_kwargs": {"length": length},
                "mode": "realtime",
                "episodes": episodes,
                "solve_return": solve,
            }
        }
    )
    return RealtimeEpisodes(config, size, np.random.default_rng(0))


def test_a_brains_fitness_is_the_mean_of_its_finished_episodes_or_its_return_so_far():
    """Episodes of 3 steps; slot i's brain always picks action i % 2, which rewards i % 2."""
    world = realtime_world(4, 3)
    pick = np.array([[1.0, 0.0], [0.0, 1.0]] * 2)
    for _ in range(2):
        world.step(lambda rows: pick)
    assert world.fitness().tolist() == [0.0, 2.0, 0.0, 2.0]  # the return so far
    world.step(lambda rows: pick)
    assert world.finished.tolist() == [1, 1, 1, 1] and world.current.tolist() == [0.0] * 4
    assert world.fitness().tolist() == [0.0, 3.0, 0.0, 3.0]
    assert world.env_steps == 12 and world.batch.live.all()  # every sub-env plays on


def test_restarting_one_slot_restarts_only_its_sub_env_and_record():
    world = realtime_world(3, 5)
    pick = np.tile([0.0, 1.0], (3, 1))
    for _ in range(2):
        world.step(lambda rows: pick)
    world.restart(1)
    assert world.current.tolist() == [2.0, 0.0, 2.0]
    assert world.batch.envs[0].unwrapped.t == 2 and world.batch.envs[1].unwrapped.t == 0
    for _ in range(3):
        candidates = world.step(lambda rows: pick)
    assert world.finished.tolist() == [1, 0, 1]  # slot 1 is two steps behind the others
    assert world.current.tolist() == [0.0, 3.0, 0.0]
    assert candidates.tolist() == [0, 2]  # a return of 5 reaches the solve return 2


def test_a_candidate_is_named_once_until_its_slot_restarts():
    world = realtime_world(2, 2, episodes=2, solve=2.0)
    pick = np.tile([0.0, 1.0], (2, 1))
    found = [world.step(lambda rows: pick).tolist() for _ in range(6)]
    assert found == [[], [], [], [0, 1], [], []]  # after two finished episodes, once
    world.restart(0)
    found = [world.step(lambda rows: pick).tolist() for _ in range(4)]
    assert found == [[], [], [], [0]]


class EndlessEnv(gymnasium.Env):
    """An episode that never ends (no limit registered either)."""

    observation_space = spaces.Box(-1.0, 1.0, (1,))
    action_space = spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(1, dtype=np.float32), {}

    def step(self, action):
        return np.zeros(1, dtype=np.float32), 1.0, False, False, {}


gymnasium.register("rtneat-test/Endless-v0", entry_point=EndlessEnv)


def test_an_episode_that_never_ends_is_cut_at_the_bound_and_said_so(monkeypatch):
    from rtneat.errors import ConfigWarning
    from rtneat.tasks import gym as gym_task

    monkeypatch.setattr(gym_task, "MAX_EPISODE_STEPS", 50)
    actions, _ = check_env("rtneat-test/Endless-v0", {}, "sigmoid")
    batch = EnvBatch("rtneat-test/Endless-v0", {}, 2, actions)
    with pytest.warns(ConfigWarning, match="ran 50 steps without ending"):
        returns, steps = play_episodes(batch, lambda rows: np.zeros((len(rows), 2)), [1, 2])
    assert returns.tolist() == [50.0, 50.0] and steps == 100
