"""A task scored in Python, a batch of K children at a time (`tasks.batch_loop`): fitness of any
sign by rank, solvers found as soon as they are scored, the same bits on any number of workers,
and a worker that dies losing nothing."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import rtneat
from rtneat.config import ConfigError
from rtneat.errors import ConfigWarning
from rtneat.tasks.players import HerePlayers, PoolPlayers
from rtneat.tasks.python import ranks

pytest.importorskip("gymnasium", reason="the gym tests need the optional rtneat[gym] extra")

scores = st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=40)


@given(scores)
def test_ranks_are_in_0_1_the_best_highest_and_ties_shared(values: list[float]) -> None:
    x = np.array(values)
    r = ranks(x)
    assert np.all((r > 0) & (r <= 1))
    order = np.argsort(x, kind="stable")
    assert np.all(np.diff(r[order]) >= 0)  # a higher score never ranks lower
    for value in set(values):  # equal scores, equal ranks
        assert len(set(r[x == value].tolist())) == 1
    assert r.sum() == pytest.approx((len(x) + 1) / 2)  # ranks 1..n over n, ties averaged


@given(scores, st.floats(1e-3, 1e3), st.floats(-1e6, 1e6))
def test_ranks_mean_the_same_at_any_scale_and_offset(values, scale, offset) -> None:
    x = np.array(values)
    moved = x * scale + offset
    if len(set(moved.tolist())) == len(set(values)):  # (no two scores rounded together)
        assert np.array_equal(ranks(moved), ranks(x))


def gym_config(**values: object) -> rtneat.Config:
    """From `env_id` alone, and a small budget."""
    base = {"task.type": "gymnasium", "population.size": 12, "run.reproductions": 24,
            "population.min_lifetime": 4.0}  # fmt: skip
    return rtneat.load_config("xor2-connected", {**base, **values})


def test_an_env_with_negative_returns_runs_from_its_env_id_alone() -> None:
    config = gym_config(**{"task.env_id": "Acrobot-v1"})
    assert config.task.fitness_transform == "rank"
    result = rtneat.run(config, seed=2)
    means = [row["mean_fitness"] for row in result.metrics]
    assert max(means) < 0  # what is written is the return, not its transform
    assert result.best_fitness <= max(row["best_fitness"] for row in result.metrics) < 0


class SolvedAt(rtneat.Task):
    """Solved at its `at`-th evaluation."""

    def __init__(self, at: int) -> None:
        super().__init__(2, 1)
        self.at, self.evaluations = at, 0

    def evaluate(self, network: rtneat.Network) -> float:
        self.evaluations += 1
        return float(self.evaluations)

    def solved(self) -> bool:
        return self.evaluations >= self.at


@pytest.mark.parametrize(("batch", "evaluated"), [(1, 3), (4, 4)])
def test_a_solver_in_the_initial_population_ends_the_run_at_its_batch(batch, evaluated) -> None:
    config = rtneat.load_config(
        "xor2-connected",
        {
            "task.type": "python",
            "task.inputs": 2,
            "task.outputs": 1,
            "population.size": 20,
            "evaluation.batch": batch,
        },  # fmt: skip
    )
    task = SolvedAt(3)
    result = rtneat.evolve(config, task, progress=False)
    assert result.solved and result.reproductions == 0
    assert task.evaluations == evaluated  # not the whole population of 20


def same_run(a: rtneat.RunResult, b: rtneat.RunResult) -> None:
    assert a.metrics == b.metrics
    assert a.summary == b.summary | {"wall_s": a.summary["wall_s"]}
    assert a.best == b.best


def test_a_batch_gives_the_same_bits_here_and_on_two_worker_processes(tmp_path) -> None:
    values = {"task.env_id": "CartPole-v1", "evaluation.batch": 3, "run.reproductions": 30}
    here = rtneat.run(gym_config(**values), seed=4)
    pooled = rtneat.run(gym_config(**values, **{"evaluation.workers": 2}), seed=4)
    same_run(here, pooled)
    assert here.reproductions == 30


def test_a_worker_that_dies_mid_batch_loses_nothing(tmp_path) -> None:
    marker = tmp_path / "died"
    values = {"task.env_id": "dying_env:DyingCartPole-v1", "evaluation.batch": 2,
              "task.env_kwargs": {"marker": str(marker)}}  # fmt: skip
    here = rtneat.run(gym_config(**values), seed=6)
    assert not marker.exists()  # (the env dies only in a worker)
    pooled = rtneat.run(gym_config(**values, **{"evaluation.workers": 2}), seed=6)
    assert marker.exists()  # a worker did die, and its jobs were played again
    same_run(here, pooled)


def test_pool_and_here_players_agree_job_by_job() -> None:
    from rtneat.tasks.gym import check_env
    from rtneat.tasks.players import Episodes

    actions, _ = check_env("CartPole-v1", {}, "sigmoid")
    rng = np.random.default_rng(0)
    result = rtneat.run(gym_config(**{"task.env_id": "CartPole-v1"}), seed=1)
    ints, floats = result.best.network().code()
    jobs = [Episodes("CartPole-v1", {}, actions, False, ints, floats,
                     rng.integers(0, 2**31, size=3)) for _ in range(4)]  # fmt: skip
    pool = PoolPlayers(2)
    try:
        played = pool.play(jobs)
    finally:
        pool.close()
    for (a, steps_a), (b, steps_b) in zip(HerePlayers().play(jobs), played, strict=True):
        assert np.array_equal(a, b) and steps_a == steps_b


def test_an_env_without_a_threshold_says_so_once_before_any_work() -> None:
    config = gym_config(**{"task.env_id": "Pendulum-v1", "run.reproductions": 2})
    with pytest.warns(ConfigWarning, match="registers no reward_threshold: this run can only "
                      "end at its budget") as seen:  # fmt: skip
        rtneat.run(config)
    assert sum("reward_threshold" in str(w.message) for w in seen) == 1


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"evaluation.workers": 2}, r"evaluation.workers: 2 applies to gymnasium tasks"),
        ({"evaluation.batch": 3}, r"evaluation.batch: 3 applies to tasks scored in Python"),
        (
            {
                "task.type": "gymnasium",
                "task.env_id": "CartPole-v1",
                "evaluation.scheduler": "localhost:8786",
            },
            r"evaluation.scheduler: 'localhost:8786' is "
            r"not a Dask scheduler address",
        ),  # fmt: skip
        ({"evaluation.batch": 0}, r"evaluation.batch: 0 must be"),
    ],
)
def test_evaluation_keys_out_of_place_are_refused_by_name(values, message) -> None:
    with pytest.raises(ConfigError, match=message):
        rtneat.load_config("xor2-connected", values)


class Noisy(rtneat.Task):
    """A random task: the network's output on one row plus noise of a seeded Generator."""

    def __init__(self) -> None:
        super().__init__(2, 1)
        self.rng = np.random.default_rng(0)

    def evaluate(self, network: rtneat.Network) -> float:
        return float(network.activate(np.ones((1, 2)))[0, 0] + self.rng.normal(0.0, 0.5))


@pytest.mark.parametrize("rescore", [1, 3])
def test_rescored_leaders_hold_the_mean_of_their_evaluations(rescore: int) -> None:
    from rtneat.experiments.runner import Run

    config = rtneat.load_config(
        "xor2-connected",
        {
            "task.type": "python",
            "task.inputs": 2,
            "task.outputs": 1,
            "population.size": 12,
            "population.min_lifetime": 4.0,
            "task.fitness_transform": "rank",
            "task.rescore": rescore,
            "run.stop_fitness": 1e9,
        },  # fmt: skip
    )
    task = Noisy()
    run = Run(config, 1, None, task=task)
    run.advance(60)
    loop = run.loop
    assert loop is not None and loop.plays.max() > 1  # leaders were scored again
    assert task.rng.bit_generator.state != Noisy().rng.bit_generator.state
    assert np.array_equal(run.core.agents.fitness, ranks(loop.natural))
    assert run.best_fitness >= loop.natural.max()  # nobody alive beats the best kept
    if loop.kept >= 0:  # the best's agent lives: the best score is its mean, down too
        assert run.best_fitness == loop.natural[loop.kept]
    evaluations = 12 + 60 + 60 * rescore  # the initial agents, the children, the leaders again
    assert run.problem.evaluator.evaluations == evaluations


def test_an_unreachable_scheduler_is_one_clear_error(monkeypatch) -> None:
    pytest.importorskip("distributed", reason="the scheduler needs the optional rtneat[dask] extra")
    from rtneat.tasks import players
    from rtneat.tasks.players import WorkerError

    monkeypatch.setattr(players, "CONNECT_S", 0.5)
    config = gym_config(**{"task.env_id": "CartPole-v1",
                           "evaluation.scheduler": "tcp://127.0.0.1:9"})  # fmt: skip
    with pytest.raises(WorkerError, match="cannot reach the Dask scheduler at tcp://127.0.0.1:9"):
        rtneat.run(config)
