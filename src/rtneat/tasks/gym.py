"""Gymnasium environments as tasks (the `gym` extra): spaces to networks, seeded episodes side by side.

- `action_map(observation_space, action_space, activation)` reads an env's spaces once: a Box
  observation is flattened into the network's inputs; a Discrete(n) action takes the argmax of n
  outputs, a Box action maps each output from its activation's range onto the action's bounds
  (affinely: sigmoid and gauss from (0, 1), tanh from (-1, 1); identity and relu, which have no
  range, are clipped to the bounds). Any other space is refused by name (`EnvSpaceError`).
- `EnvBatch` holds `n` sub-environments stepped in lockstep: a synchronous vector env like
  Gymnasium's `SyncVectorEnv`, whose observations go to the network in one batched call per step,
  without its autoreset: an episode that ended is not stepped again until the caller restarts it
  (`reset`), so no step is spent on an episode nobody scores and one sub-env can restart while the
  others play on (a replaced brain in real time).
- `play_episodes(batch, act, seeds)`: one episode per sub-env from `reset(seed=s)`, until each
  ends (terminated or truncated); the returns and the env steps taken.

Gymnasium is imported only here and only when an env is made, so every other task runs without it.
"""

from __future__ import annotations

import functools
import math
import sys
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from rtneat.errors import ConfigWarning, EnvSpaceError, UnknownEnvError

# The range of each output activation (`network.activations`), or None where it has none.
OUTPUT_RANGES: dict[str, tuple[float, float] | None] = {
    "sigmoid": (0.0, 1.0),
    "gauss": (0.0, 1.0),
    "tanh": (-1.0, 1.0),
    "identity": None,
    "relu": None,
}
MAX_INPUTS = 10_000  # inputs or outputs of a network (its cells are indexed in 16 bits)
SEED_LIMIT = 2**31  # episode seeds are drawn in [0, 2**31): every env's `reset(seed=)` takes them

Activate = Callable[[NDArray[np.float64]], NDArray[np.floating]]


def gymnasium() -> Any:
    """The gymnasium module, or a ConfigError saying which extra brings it."""
    try:
        import gymnasium as gym
    except ImportError:
        from rtneat.errors import ConfigError

        raise ConfigError(
            'task.type: "gymnasium" needs Gymnasium 1.x: pip install "rtneat[gym]"'
        ) from None
    return gym


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


MAX_EPISODE_STEPS = 100_000  # an env with no limit of its own: its episodes end here
_UNBOUNDED_SAID: set[str] = set()


def _bounded(gym: Any, env: Any, env_id: str) -> Any:
    """`env`, its episodes truncated at `MAX_EPISODE_STEPS` when it sets no limit of its own:
    an episode that never ends would hang the run with no word (`EnvBatch.step` says so when
    one is cut there)."""
    spec = getattr(env, "spec", None)
    if spec is not None and spec.max_episode_steps is not None:
        return env
    bounded = gym.wrappers.TimeLimit(env, max_episode_steps=MAX_EPISODE_STEPS)
    bounded.rtneat_cut = env_id  # the id to name when an episode is cut
    return bounded


def _say_cut(env_id: str) -> None:
    if env_id not in _UNBOUNDED_SAID:
        _UNBOUNDED_SAID.add(env_id)
        warnings.warn(
            f"task.env_id: an episode of {env_id!r} ran {MAX_EPISODE_STEPS:,} steps without "
            "ending and was cut there (the env sets no limit; pass max_episode_steps in "
            "task.env_kwargs for another)",
            ConfigWarning,
            stacklevel=3,
        )


def make_env(env_id: str, env_kwargs: Mapping[str, Any] | None = None) -> Any:
    """`gymnasium.make(env_id, **env_kwargs)`; an unknown id, arguments the env does not take or
    a dependency that is not installed are one clear line (`UnknownEnvError`)."""
    gym = gymnasium()
    kwargs = dict(env_kwargs or {})
    if ":" in env_id:  # "module:Env" imports the module: from the current directory too, as
        cwd = str(Path.cwd())  # a python task's `task.fitness` is (and as `python -m` has it)
        if cwd not in sys.path and "" not in sys.path:
            sys.path.insert(0, cwd)
    try:
        return _bounded(gym, gym.make(env_id, **kwargs), env_id)
    except gym.error.DependencyNotInstalled as exc:
        raise UnknownEnvError(
            f"task.env_id: {env_id!r} needs a package that is not installed ({_one_line(exc)})"
        ) from None
    except gym.error.Error as exc:  # NameNotFound, VersionNotFound, NamespaceNotFound, ...
        raise UnknownEnvError(
            f"task.env_id: {env_id!r} is not a registered Gymnasium environment ({_one_line(exc)})"
        ) from None
    except TypeError as exc:
        raise UnknownEnvError(
            f"task.env_kwargs: {env_id!r} does not take {kwargs} ({_one_line(exc)})"
        ) from None
    except Exception as exc:  # the env's own code (its module, its constructor, its wrappers)
        where = "task.env_kwargs" if kwargs else "task.env_id"
        raise UnknownEnvError(
            f"{where}: {env_id!r} with {kwargs} cannot be made ({type(exc).__name__}: "
            f"{_one_line(exc)})"
        ) from None


def reward_threshold(env: Any) -> float | None:
    """The env's registered `reward_threshold` (the return at which it counts as solved)."""
    spec = getattr(env, "spec", None)
    value = getattr(spec, "reward_threshold", None)
    return None if value is None else float(value)


@dataclass(frozen=True)
class ActionMap:
    """How a network meets an env: `observe` flattens observations into input rows, `act` turns
    output rows into actions. Discrete: `start + argmax`. Box: each output from `span` (the
    output activation's range) onto [low, high], or clipped to it when `span` is None."""

    inputs: int
    outputs: int
    discrete: bool
    start: int
    low: NDArray[np.float64]
    high: NDArray[np.float64]
    shape: tuple[int, ...]
    dtype: Any
    span: tuple[float, float] | None

    def observe(self, observations: Any) -> NDArray[np.float64]:
        """Observations of `n` sub-envs as `(n, inputs)` float64 rows."""
        rows = np.asarray(observations, dtype=np.float64)
        return rows.reshape(rows.shape[0], self.inputs)

    def act(self, outputs: NDArray[np.floating]) -> NDArray[Any]:
        """Actions of `n` agents from their `(n, outputs)` network outputs."""
        if self.discrete:
            chosen = outputs.argmax(axis=1)
            return chosen + self.start if self.start else chosen
        y = np.asarray(outputs, dtype=np.float64)
        if self.span is None:
            mapped = np.clip(y, self.low, self.high)
        else:
            a, b = self.span
            mapped = self.low + (np.clip(y, a, b) - a) / (b - a) * (self.high - self.low)
        return mapped.reshape((y.shape[0], *self.shape)).astype(self.dtype)


def describe_space(space: Any) -> str:
    return " ".join(str(space).split())


def _width(env_id: str, verb: str, values: int) -> int:
    """A flattened space's size, if a network's input or output layer can have it."""
    if not 1 <= values <= MAX_INPUTS:
        raise EnvSpaceError(
            f"task.env_id: {env_id} {verb} {values} values; a network's layer has 1 to {MAX_INPUTS}"
        )
    return values


def action_map(
    observation_space: Any, action_space: Any, activation: str, env_id: str = "the env"
) -> ActionMap:
    """The network shape and action mapping for an env's spaces, or `EnvSpaceError` naming the
    space that does not fit (a non-Box observation, an action neither Discrete nor a bounded Box)."""
    gym = gymnasium()
    spaces = gym.spaces
    if not isinstance(observation_space, spaces.Box):
        raise EnvSpaceError(
            f"task.env_id: {env_id} observes {describe_space(observation_space)}; rtneat takes a "
            "Box observation (its values flattened into the network's inputs)"
        )
    inputs = _width(env_id, "observes", math.prod(observation_space.shape))
    if not np.issubdtype(observation_space.dtype, np.number):
        raise EnvSpaceError(
            f"task.env_id: {env_id} observes {observation_space.dtype} values; rtneat takes numbers"
        )
    empty = np.zeros(0)
    if isinstance(action_space, spaces.Discrete):
        n = int(action_space.n)
        return ActionMap(inputs, n, True, int(action_space.start), empty, empty, (), np.int64, None)
    if isinstance(action_space, spaces.Box):
        low = np.asarray(action_space.low, dtype=np.float64).ravel()
        high = np.asarray(action_space.high, dtype=np.float64).ravel()
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
            raise EnvSpaceError(
                f"task.env_id: {env_id} acts in {describe_space(action_space)}, which is "
                "unbounded; rtneat maps its outputs onto a Box action's finite bounds"
            )
        outputs = _width(env_id, "acts with", math.prod(action_space.shape))
        return ActionMap(
            inputs, outputs, False, 0, low, high, tuple(action_space.shape),
            action_space.dtype, OUTPUT_RANGES[activation],
        )  # fmt: skip
    raise EnvSpaceError(
        f"task.env_id: {env_id} acts in {describe_space(action_space)} "
        f"({type(action_space).__name__}); rtneat takes a Discrete or a Box action"
    )


def check_env(
    env_id: str, env_kwargs: Mapping[str, Any], activation: str
) -> tuple[ActionMap, float | None]:
    """Make the env once and read its spaces: the network's shape, the action mapping and the
    env's reward threshold. Every problem is raised before any work is done."""
    env = make_env(env_id, env_kwargs)
    try:
        return (
            action_map(env.observation_space, env.action_space, activation, env_id),
            reward_threshold(env),
        )
    finally:
        env.close()


class EnvBatch:
    """`n` sub-environments of one env id, stepped in lockstep (see the module docstring)."""

    def __init__(
        self, env_id: str, env_kwargs: Mapping[str, Any], n: int, actions: ActionMap
    ) -> None:
        self.envs = [make_env(env_id, env_kwargs) for _ in range(n)]
        self.actions = actions
        self.observations = np.zeros((n, actions.inputs))
        self.live = np.zeros(n, dtype=np.bool_)
        space = self.envs[0].observation_space if self.envs else None
        self.flat = space is not None and len(space.shape) == 1  # rows need no reshaping

    @property
    def size(self) -> int:
        return len(self.envs)

    def reset(self, index: int, seed: int) -> None:
        """Start a new episode in sub-env `index` from `reset(seed=seed)`."""
        observation, _ = self.envs[index].reset(seed=int(seed))
        self.observations[index] = np.ravel(observation)
        self.live[index] = True

    def step(self, outputs: NDArray[np.floating], rewards: NDArray[np.float64]) -> list[int]:
        """One step of every live sub-env with the actions of `outputs` (one row each); each
        reward is added to `rewards`. The sub-envs whose episode ended at this step."""
        actions = self.actions.act(outputs)
        if self.actions.discrete:  # Python ints: `Discrete.contains` is slow on numpy ints
            actions = actions.tolist()
        ended = []
        live, envs, observations = self.live, self.envs, self.observations
        for i in np.flatnonzero(live).tolist():
            observation, reward, terminated, truncated, _ = envs[i].step(actions[i])
            rewards[i] += float(reward)
            if terminated or truncated:
                live[i] = False
                ended.append(i)
                cut = getattr(envs[i], "rtneat_cut", None)
                if truncated and cut and envs[i]._elapsed_steps >= MAX_EPISODE_STEPS:
                    _say_cut(cut)
            else:
                observations[i] = observation if self.flat else np.ravel(observation)
        return ended

    def close(self) -> None:
        for env in self.envs:
            env.close()


class VectorEnvBatch:
    """`n` sub-environments of one env id in Gymnasium's `AsyncVectorEnv`, one subprocess each
    (started by "spawn"), with its autoreset off: `EnvBatch`'s interface for real time, where
    every sub-env plays all the time (an episode that ends is restarted at once), so each step
    steps all of them. The same seeds and actions give `EnvBatch`'s returns to the bit."""

    def __init__(
        self, env_id: str, env_kwargs: Mapping[str, Any], n: int, actions: ActionMap
    ) -> None:
        gym = gymnasium()
        make = functools.partial(make_env, env_id, dict(env_kwargs))
        self.vector = gym.vector.AsyncVectorEnv(
            [make] * n, autoreset_mode=gym.vector.AutoresetMode.DISABLED, context="spawn"
        )
        self.actions = actions
        self.observations = np.zeros((n, actions.inputs))
        self.live = np.zeros(n, dtype=np.bool_)
        self._n = n

    @property
    def size(self) -> int:
        return self._n

    def reset(self, index: int, seed: int) -> None:
        """Start a new episode in sub-env `index` from `reset(seed=seed)`."""
        seeds: list[int | None] = [None] * self._n
        seeds[index] = int(seed)
        mask = np.zeros(self._n, dtype=np.bool_)
        mask[index] = True
        observations, _ = self.vector.reset(seed=seeds, options={"reset_mask": mask})
        self.observations[index] = np.ravel(observations[index])
        self.live[index] = True

    def step(self, outputs: NDArray[np.floating], rewards: NDArray[np.float64]) -> list[int]:
        """One step of every sub-env (all live: see the class docstring); as `EnvBatch.step`."""
        if not self.live.all():
            raise RuntimeError("a vector env steps all its sub-envs: restart every ended one")
        observations, reward, terminated, truncated, _ = self.vector.step(self.actions.act(outputs))
        rewards += np.asarray(reward, dtype=np.float64)
        ended = np.flatnonzero(np.logical_or(terminated, truncated))
        self.live[ended] = False
        going = self.live
        self.observations[going] = np.asarray(observations, dtype=np.float64).reshape(self._n, -1)[
            going
        ]
        return ended.tolist()

    def close(self) -> None:
        self.vector.close()


def play_episodes(
    batch: EnvBatch, act: Activate, seeds: Sequence[int] | NDArray[np.int64]
) -> tuple[NDArray[np.float64], int]:
    """One episode in each of the first `len(seeds)` sub-envs, side by side, with the network
    `act` (one row per sub-env, all rows in one call): the returns, and the env steps taken."""
    n = len(seeds)
    for i in range(n):
        batch.reset(i, int(seeds[i]))
    batch.live[n:] = False
    returns = np.zeros(batch.size)
    steps, live = 0, n
    while live:
        steps += live
        live -= len(batch.step(act(batch.observations), returns))
    return returns[:n], steps


def draw_seeds(rng: np.random.Generator, n: int) -> NDArray[np.int64]:
    """`n` episode seeds from the run's episode stream."""
    return rng.integers(0, SEED_LIMIT, size=n, dtype=np.int64)


class Scored(Protocol):
    """What a Gymnasium task plays: a network whose `activate` takes one row per sub-env."""

    def activate(self, rows: NDArray[np.floating]) -> NDArray[np.floating]: ...


def _reset(network: Any) -> None:
    """A new batch of episodes starts from zero recurrent state."""
    reset = getattr(network, "reset", None)
    if reset is not None:
        reset()


@dataclass
class Verification:
    """Fresh seeded episodes that judge a genome: the mean return against the solve return."""

    env_id: str
    env_kwargs: Mapping[str, Any]
    episodes: int
    actions: ActionMap
    threshold: float | None
    batch: EnvBatch | None = None
    env_steps: int = 0
    count: int = 0
    seconds: float = 0.0

    def mean_return(
        self, network: Scored, seeds: NDArray[np.int64], *, counted: bool = True
    ) -> float:
        """The mean return of `network` over one episode per seed; `counted` adds the work to
        this verification's totals (not the summary's final check, which may run twice)."""
        started = time.perf_counter()
        if self.batch is None:
            self.batch = EnvBatch(self.env_id, self.env_kwargs, self.episodes, self.actions)
        _reset(network)
        returns, steps = play_episodes(self.batch, network.activate, seeds)
        if counted:
            self.env_steps += steps
            self.count += 1
            self.seconds += time.perf_counter() - started
        return float(np.mean(returns))

    def passes(self, mean: float) -> bool:
        return self.threshold is not None and mean >= self.threshold


_UNSOLVABLE_SAID: set[str] = set()


def solve_return(
    config_value: float | str, env_threshold: float | None, env_id: str = "the env"
) -> float | None:
    """The mean return that solves: `task.solve_return`, or the env's reward threshold ("env";
    None when the env registers none: such a run is never solved, only evolved, and one
    warning line says so before any work)."""
    if config_value != "env":
        return float(config_value)
    if env_threshold is None and env_id not in _UNSOLVABLE_SAID:
        _UNSOLVABLE_SAID.add(env_id)
        warnings.warn(
            f'task.solve_return: "env", and {env_id} registers no reward_threshold: this run '
            "can only end at its budget (set task.solve_return to the mean return that solves)",
            ConfigWarning,
            stacklevel=3,
        )
    return env_threshold


class RealtimeEpisodes:
    """Real time (`task.mode = "realtime"`): the brain in slot i plays in sub-env i, episode
    after episode, all brains activated in one call per env step.

    A brain's natural fitness is the mean return of the episodes it finished, each played from
    its start (before its first episode ends: the return so far, a lower bound of it). A brain
    that has finished `task.episodes` episodes with a mean at the solve return is a candidate
    for verification. `restart(slot)` starts a new brain's record and a fresh episode in its
    sub-env; nothing else stops. Episode seeds come from the world's Generator, in slot order.
    """

    def __init__(self, config: Any, size: int, rng: np.random.Generator) -> None:
        task = config.task
        self.actions, env_threshold = check_env(
            task.env_id, task.env_kwargs, config.network.activation
        )
        self.threshold = solve_return(task.solve_return, env_threshold, task.env_id)
        self.episodes = task.episodes
        self.rng = rng
        vector = config.evaluation.workers > 1  # sub-envs in subprocesses: Gymnasium's own
        batch = VectorEnvBatch if vector else EnvBatch
        self.batch: EnvBatch | VectorEnvBatch = batch(task.env_id, task.env_kwargs, size,
                                                      self.actions)  # fmt: skip
        self.current = np.zeros(size)  # return of the episode in progress
        self.finished = np.zeros(size, dtype=np.int64)  # episodes finished by this brain
        self.total = np.zeros(size)  # sum of their returns
        self.verified = np.zeros(size, dtype=np.bool_)  # a candidate is verified once
        self.last_ended = np.zeros(0, dtype=np.int64)  # the slots whose episode ended last step
        self.env_steps = 0
        self.restart_all()

    @property
    def size(self) -> int:
        return self.batch.size

    def restart_all(self) -> None:
        """A fresh episode in every sub-env (the start of a run, or a resumed one)."""
        self.current[:] = 0.0
        for slot in range(self.size):
            self.batch.reset(slot, int(draw_seeds(self.rng, 1)[0]))

    def restart(self, slot: int) -> None:
        """A new brain in `slot`: its record starts empty and its sub-env restarts."""
        self.current[slot] = 0.0
        self.finished[slot] = 0
        self.total[slot] = 0.0
        self.verified[slot] = False
        self.batch.reset(slot, int(draw_seeds(self.rng, 1)[0]))

    def step(self, activate: Activate) -> NDArray[np.int64]:
        """One env step of every sub-env; an episode that ends is credited to its brain and its
        sub-env starts the next one. The slots that just became candidates."""
        outputs = activate(self.batch.observations)
        self.env_steps += self.size
        slots = np.array(self.batch.step(outputs, self.current), dtype=np.int64)
        for slot in slots:
            self.finished[slot] += 1
            self.total[slot] += self.current[slot]
            self.current[slot] = 0.0
            self.batch.reset(slot, int(draw_seeds(self.rng, 1)[0]))
        self.last_ended = slots
        if self.threshold is None or slots.size == 0:
            return slots[:0]
        done = self.finished[slots]
        good = (done >= self.episodes) & (self.total[slots] / done >= self.threshold)
        good &= ~self.verified[slots]
        self.verified[slots[good]] = True
        return slots[good]

    def fitness(self) -> NDArray[np.float64]:
        """Every brain's natural fitness (see the class docstring)."""
        done = self.finished > 0
        return np.where(done, self.total / np.maximum(self.finished, 1), self.current)

    def state(self) -> dict[str, Any]:
        """What a checkpoint keeps: the brains' records and the world's Generator. An episode in
        progress is not kept (an env's internal state is not portable): a resumed run starts a
        fresh episode in every sub-env."""
        return {
            "rng": self.rng.bit_generator.state,
            "finished": self.finished.tolist(),
            "total": self.total.tolist(),
            "verified": self.verified.tolist(),
            "env_steps": self.env_steps,
        }

    def load_state(self, data: Mapping[str, Any]) -> None:
        finished = np.array(data["finished"], dtype=np.int64)
        total = np.array(data["total"], dtype=np.float64)
        if finished.shape != (self.size,) or total.shape != (self.size,):
            raise ValueError(f"episode records for {finished.shape} brains, not {self.size}")
        self.rng.bit_generator.state = data["rng"]
        self.finished[:] = finished
        self.total[:] = total
        self.verified[:] = np.array(data["verified"], dtype=np.bool_)
        self.env_steps = int(data["env_steps"])
        self.restart_all()
