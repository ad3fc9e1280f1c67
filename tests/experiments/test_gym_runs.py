"""Gymnasium tasks as whole runs: CartPole solved by a short seeded run (checked by what the best
genome does, never by time), resume bit for bit, real time by eq. 11 in env steps, a Box action
with negative returns through the fitness transform, and bad envs refused before any work."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import rtneat
from rtneat.cli import app
from rtneat.errors import EnvSpaceError, FitnessError, UnknownEnvError
from rtneat.experiments.gym_realtime import RealtimeGymRun
from rtneat.experiments.problems import task_seeds
from rtneat.experiments.runner import Run, load_run
from rtneat.tasks.gym import EnvBatch, check_env, draw_seeds, play_episodes

CARTPOLE_SHORT = {"run.reproductions": 2000, "run.checkpoint_every": 100}


def cartpole_mean_return(genome: rtneat.Genome, seed: int, episodes: int = 100) -> float:
    """The genome's mean return on CartPole-v1 episodes seeded apart from any run's."""
    actions, _ = check_env("CartPole-v1", {}, "sigmoid")
    batch = EnvBatch("CartPole-v1", {}, episodes, actions)
    seeds = draw_seeds(np.random.default_rng([seed, 99]), episodes)
    returns, _ = play_episodes(batch, genome.network().activate, seeds)
    return float(returns.mean())


def test_cartpole_is_solved_by_a_short_seeded_run_and_its_best_genome_balances(tmp_path):
    config = rtneat.load_config("gym-cartpole", CARTPOLE_SHORT)
    result = rtneat.run(config, seed=3, out=tmp_path / "run")
    assert result.solved
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["solved"] and summary["eval_episodes"] == 100
    assert summary["eval_mean_return"] >= 475.0 and summary["env_steps"] > 0
    assert result.best_fitness == summary["eval_mean_return"]  # a verified genome's fitness
    # Judged by behaviour: on episodes no run has seen, the best genome still balances.
    best = rtneat.Genome.load(tmp_path / "run" / "best.json")
    assert cartpole_mean_return(best, seed=12345) >= 475.0


def test_an_unsolved_run_verifies_its_best_genome_on_the_final_seeds():
    config = rtneat.load_config(
        "gym-cartpole",
        {"run.reproductions": 3, "population.size": 4, "task.solve_return": 1e9},
    )
    result = rtneat.run(config, seed=5)
    assert not result.solved
    final = np.random.default_rng(task_seeds(5).spawn(3)[2])
    actions, _ = check_env("CartPole-v1", {}, "sigmoid")
    batch = EnvBatch("CartPole-v1", {}, 100, actions)
    returns, _ = play_episodes(batch, result.best.network().activate, draw_seeds(final, 100))
    assert result.summary["eval_mean_return"] == float(returns.mean())
    assert result.summary["eval_episodes"] == 100
    assert result.summary["env_steps"] >= 7  # four initial genomes and three children played


def test_a_resumed_gym_run_equals_a_straight_one(tmp_path, run_state):
    config = rtneat.load_config(
        "gym-cartpole",
        {"run.reproductions": 240, "run.checkpoint_every": 80, "population.size": 30,
         "task.episodes": 2, "task.solve_return": 1e9},
    )  # fmt: skip
    straight = Run(config, 7, None)
    straight.advance(240)
    first = Run(config, 7, tmp_path)
    first.advance(80)
    first.write_checkpoint()
    resumed = Run.from_checkpoint(tmp_path / "checkpoint.json")
    resumed.advance(240)
    assert resumed.reproductions == straight.reproductions == 240
    assert run_state(resumed) == run_state(straight)
    task = resumed.problem.steady_task
    assert task.env_steps == straight.problem.steady_task.env_steps


def elapsed(world) -> list[int]:
    return [env.get_wrapper_attr("_elapsed_steps") for env in world.batch.envs]


def test_realtime_replaces_by_eq_11_in_env_steps_and_restarts_only_replaced_sub_envs():
    """|P| = 10, m = 20 env steps, I = 0.5: n = 20 / (10 · 0.5) = 4 steps between replacements,
    the first once the initial brains are 20 steps old."""
    config = rtneat.load_config(
        "gym-cartpole-realtime",
        {"population.size": 10, "population.min_lifetime": 20.0,
         "population.ineligible_fraction": 0.5, "task.solve_return": 1e9},
    )  # fmt: skip
    run = RealtimeGymRun(config, 2, None)
    world = run.world
    replaced_steps = []
    for step in range(1, 121):
        before, steps_before = run.reproductions, elapsed(world)
        run._tick()
        restarted = set(world.last_ended.tolist())
        if run.reproductions > before:
            replaced_steps.append(step)
            slot = int(np.flatnonzero(world.finished + world.current == 0)[0])
            restarted.add(slot)
            assert world.current[slot] == 0.0 and world.finished[slot] == 0
        after = elapsed(world)
        for i in range(10):
            assert after[i] == (0 if i in restarted else steps_before[i] + 1), (step, i)
    assert replaced_steps == list(range(20, 121, 4))
    assert run.reproductions == len(replaced_steps) == 26
    assert world.env_steps == 120 * 10  # every sub-env stepped at every tick


def test_realtime_cartpole_run_writes_the_gym_summary(tmp_path):
    config = rtneat.load_config("gym-cartpole-realtime", {"run.reproductions": 40})
    result = rtneat.run(config, seed=1, out=tmp_path / "rt")
    summary = json.loads((tmp_path / "rt" / "summary.json").read_text())
    assert summary["reproductions"] == result.reproductions >= 40 or result.solved
    assert summary["mode"] == "realtime" and summary["env_steps"] > 0
    assert (tmp_path / "rt" / "best.json").is_file()


def test_a_box_action_env_with_negative_returns_runs_through_the_softplus_transform():
    config = rtneat.load_config(
        "gym-lunarlander-continuous",
        {
            "run.reproductions": 6,
            "population.size": 6,
            "task.episodes": 1,
            "task.fitness_transform": "softplus",
            "task.fitness_scale": 100.0,
        },  # fmt: skip
    )
    result = rtneat.run(config, seed=1)
    assert result.reproductions == 6
    # what is written is the return itself: negative here, not its transform (always > 0)
    assert min(row["mean_fitness"] for row in result.metrics) < 0
    assert result.best_fitness == max(row["best_fitness"] for row in result.metrics)


def test_negative_returns_without_a_transform_are_an_error_naming_the_slot():
    config = rtneat.load_config(
        "gym-lunarlander-continuous",
        {
            "run.reproductions": 6,
            "population.size": 6,
            "task.fitness_transform": "none",
            "task.fitness_scale": 1.0,
        },  # fmt: skip
    )
    with pytest.raises(FitnessError, match=r"slot \d+: fitness -[\d.]+ is negative"):
        rtneat.run(config, seed=1)


# -- bad input: one line and exit 2 from the CLI, a typed exception from Python ---------------


def test_an_unknown_env_id_is_a_typed_error_from_python():
    config = rtneat.load_config("gym-cartpole", {"task.env_id": "NoSuchEnv-v0"})
    with pytest.raises(UnknownEnvError, match="task.env_id: 'NoSuchEnv-v0' is not a registered"):
        rtneat.run(config)


def test_an_env_whose_spaces_do_not_fit_is_a_typed_error_from_python():
    config = rtneat.load_config("gym-cartpole", {"task.env_id": "FrozenLake-v1"})
    with pytest.raises(EnvSpaceError, match=r"FrozenLake-v1 observes Discrete\(16\)"):
        rtneat.run(config)


@pytest.mark.parametrize(
    ("env_id", "message"),
    [
        ("NoSuchEnv-v0", "task.env_id: 'NoSuchEnv-v0' is not a registered Gymnasium environment"),
        ("FrozenLake-v1", "task.env_id: FrozenLake-v1 observes Discrete(16)"),
        ("Blackjack-v1", "task.env_id: Blackjack-v1 observes Tuple("),
    ],
)
def test_the_cli_refuses_a_bad_env_in_one_line_before_any_work(tmp_path, env_id, message):
    out = tmp_path / "run"
    result = CliRunner().invoke(
        app, ["run", "gym-cartpole", "--out", str(out), "--set", f"task.env_id={env_id}"]
    )
    assert result.exit_code == 2
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in result.output
    assert not out.exists()


def without_parent_fitness(state: dict) -> dict:
    """A population's state less each stored genome's `fitness` (its fitness when it was last a
    parent, which the loop rewrites before any use; a loaded store does not keep it)."""
    genomes = [
        {k: v for k, v in g.items() if k != "fitness"} for g in state["population"]["genomes"]
    ]
    return state | {"population": state["population"] | {"genomes": genomes}}


def test_a_realtime_checkpoint_keeps_the_population_bit_for_bit_and_restarts_episodes(tmp_path):
    config = rtneat.load_config(
        "gym-cartpole-realtime",
        {"population.size": 10, "population.min_lifetime": 8.0, "task.solve_return": 1e9},
    )
    run = RealtimeGymRun(config, 4, tmp_path)
    run.advance(20)
    run.write_config()
    run.write_checkpoint()
    back = load_run(tmp_path / "checkpoint.json")
    assert isinstance(back, RealtimeGymRun)
    assert without_parent_fitness(back.population.state()) == without_parent_fitness(
        run.population.state()
    )
    assert back.world.finished.tolist() == run.world.finished.tolist()
    assert back.world.total.tolist() == run.world.total.tolist()
    assert back.world.env_steps == run.world.env_steps and back.metrics == run.metrics
    assert back.world.current.tolist() == [0.0] * 10  # the episodes in progress restart
    back.advance(30)
    assert back.reproductions == 30


def test_a_realtime_run_of_several_replacements_a_step_resumes(tmp_path):
    """m < |P|·I (4 replacements an env step): what the run saved, `rtneat resume` reads."""
    out = tmp_path / "run"
    settings = ["population.size=16", "population.min_lifetime=1.0", "task.solve_return=1e9",
                "run.reproductions=100", "run.checkpoint_every=40"]  # fmt: skip
    args = [a for setting in settings for a in ("--set", setting)]
    first = CliRunner().invoke(app, ["run", "gym-cartpole-realtime", "--out", str(out), "--quiet",
                                     *args])  # fmt: skip
    assert first.exit_code == 0, first.output
    saved = json.loads((out / "checkpoint.json").read_text())["population"]
    assert saved["reproductions"] > saved["ticks"]  # several replacements an env step
    result = CliRunner().invoke(app, ["resume", str(out), "--reproductions", "200", "--quiet"])
    assert result.exit_code == 0, result.output
    assert json.loads((out / "summary.json").read_text())["reproductions"] == 200


ENV_MODULE = """
import gymnasium as gym
import numpy as np


class Raising(gym.Env):
    observation_space = gym.spaces.Box(-1, 1, (2,))
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(2, dtype=np.float32), {}

    def step(self, action):
        self.t += 1
        if self.t > 12:
            raise RuntimeError("the env's own bug")
        return np.zeros(2, dtype=np.float32), 1.0, False, False, {}


gym.register("RaisingLater-v0", entry_point="rtneat_test_envs:Raising")
"""


@pytest.mark.parametrize(
    ("setting", "words"),
    [
        ('task.env_id="rtneat_test_envs:RaisingLater-v0"',
         "a real-time step failed (RuntimeError: the env's own bug)"),
        ('task.env_id="rtneat_no_such_module:Env-v0"',
         "cannot be made (ModuleNotFoundError: No module named 'rtneat_no_such_module'"),
        ("task.env_kwargs={max_episode_steps=-5}", "task.env_kwargs: 'CartPole-v1' with"),
    ],
)  # fmt: skip
def test_realtime_env_errors_are_one_line_and_exit_2(tmp_path, monkeypatch, setting, words):
    """The caller's env, found in the current directory (as a python task's fitness is)."""
    (tmp_path / "rtneat_test_envs.py").write_text(ENV_MODULE)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr("sys.path", [p for p in __import__("sys").path if p not in ("", ".")])
    settings = [
        setting,
        "task.solve_return=1e9",
        "population.size=8",
        "population.min_lifetime=4.0",
    ]
    args = [a for s in settings for a in ("--set", s)]
    result = CliRunner().invoke(app, ["run", "gym-cartpole-realtime", "--out", "run", "--quiet",
                                      *args])  # fmt: skip
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.startswith("error: ")]
    assert len(lines) == 1 and words in lines[0], result.output
    assert "Traceback" not in result.output


def test_play_renders_the_best_genome_playing_an_episode_to_a_gif(tmp_path):
    from PIL import Image

    out = tmp_path / "run"
    config = rtneat.load_config("gym-cartpole", {"population.size": 12, "run.reproductions": 12})
    result = rtneat.run(config, seed=1, out=out)
    gif = tmp_path / "play.gif"
    done = CliRunner().invoke(app, ["play", str(out / "best.json"), "--env", "CartPole-v1",
                                    "--gif", str(gif), "--seed", "3"])  # fmt: skip
    assert done.exit_code == 0, done.output
    actions, _ = check_env("CartPole-v1", {}, "sigmoid")  # the same episode, unrendered:
    returns, steps = play_episodes(EnvBatch("CartPole-v1", {}, 1, actions),
                                   result.best.network().activate, [3])  # fmt: skip
    played = float(returns[0])
    assert f"in {steps} steps" in done.output
    assert f"return {played:.1f}" in done.output
    with Image.open(gif) as image:
        assert image.n_frames > 1 and image.size[0] > 100
    wrong = CliRunner().invoke(app, ["play", str(out / "best.json"), "--env", "Acrobot-v1",
                                     "--gif", str(gif)])  # fmt: skip
    assert wrong.exit_code == 2
    assert "Acrobot-v1 takes 6 inputs and 3 outputs; the genome has 4 and 2" in wrong.output


def test_real_time_in_gymnasiums_async_vector_env_gives_the_same_bits():
    """`evaluation.workers` in real time: the sub-envs in subprocesses (AsyncVectorEnv)."""
    values = {"population.size": 10, "population.min_lifetime": 8.0, "run.reproductions": 30,
              "task.solve_return": 1e9}  # fmt: skip
    here = rtneat.run(rtneat.load_config("gym-cartpole-realtime", values), seed=3)
    config = rtneat.load_config("gym-cartpole-realtime", {**values, "evaluation.workers": 2})
    assert config.evaluation.batch == 1  # (no batches in real time)
    apart = rtneat.run(config, seed=3)
    assert here.metrics == apart.metrics and here.best == apart.best
    assert here.reproductions == 30
    assert max(row["best_fitness"] for row in here.metrics) > 1  # returns, not their ranks
