"""Python tasks: a user's fitness scored inside the compiled steady-state loop, from the API
(`rtneat.evolve`) and from the command line (`[task] type = "python"`)."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import fitness_examples
import rtneat
from rtneat.config import Config, TaskConfig
from rtneat.errors import ConfigError, FitnessError
from rtneat.experiments.runner import Run
from rtneat.tasks.python import (
    FitnessInterrupted,
    check_scores,
    transform_array,
    transform_fitness,
)

TESTS = Path(__file__).parents[1]
SMALL = {"run.reproductions": 300, "population.size": 20, "run.checkpoint_every": 100}
PYTHON_TASK = {
    "task.type": "python",
    "task.inputs": 3,
    "task.outputs": 1,
    "task.fitness": "fitness_examples:xor3",
    "run.stop_fitness": 0.98,  # eq. 13's, as the truth table's
}


def small(name: str = "xor3", **more: object) -> Config:
    return rtneat.load_config(name, {**SMALL, **more})


def files(directory: Path) -> tuple[str, str]:
    return (directory / "metrics.csv").read_text(), (directory / "best.json").read_text()


def cli(*args: str, cwd: Path, **env: str) -> subprocess.CompletedProcess[str]:
    path = os.pathsep.join([str(Path(rtneat.__file__).parents[1]), str(TESTS)])
    return subprocess.run(
        [sys.executable, "-m", "rtneat", *args],
        env={**os.environ, "PYTHONPATH": path, **env},
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
    )


def one_error_line(result: subprocess.CompletedProcess[str]) -> str:
    assert result.returncode == 2, result.stdout + result.stderr
    assert "Traceback" not in result.stderr, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    return lines[0]


# -- the same machinery as the built-in tasks ----------------------------------------------------


@pytest.mark.parametrize("name", ["xor3", "xor3-explore-10", "xor3-eda-10-30"])
def test_a_python_fitness_of_eq13_is_the_truth_table_run_bit_for_bit(tmp_path, name) -> None:
    """The child is scored by the user's function in the compiled loop: with eq. 13 written in
    Python the run is the built-in truth-table run, schedules included."""
    config = small(name)
    built_in = rtneat.run(config, seed=4, out=tmp_path / "table")
    python = rtneat.evolve(config, fitness_examples.xor3, seed=4, out=tmp_path / "python",
                           progress=False)  # fmt: skip
    assert files(tmp_path / "table") == files(tmp_path / "python")
    assert python.best_fitness == built_in.best_fitness
    assert python.reproductions == built_in.reproductions
    assert python.metrics == built_in.metrics
    assert python.best == built_in.best


def test_evolve_writes_what_rtneat_run_of_a_python_task_writes(tmp_path) -> None:
    config = small(**PYTHON_TASK)
    result = rtneat.evolve(config, fitness_examples.xor3, seed=2, out=tmp_path / "api",
                           progress=False)  # fmt: skip
    (tmp_path / "mine.toml").write_text(config.to_toml())
    ran = cli("run", "mine.toml", "--seed", "2", "--out", "cli", "--quiet", cwd=tmp_path)
    assert ran.returncode == 0, ran.stderr
    assert files(tmp_path / "api") == files(tmp_path / "cli")
    written = rtneat.load_config(tmp_path / "api" / "config.toml")
    assert written.task.fitness == "fitness_examples:xor3"
    assert result.out_dir == tmp_path / "api"
    assert json.loads((tmp_path / "api" / "summary.json").read_text())["reproductions"] == 300


def test_a_python_task_resumes_from_the_command_line_and_sweeps(tmp_path) -> None:
    config = small(**PYTHON_TASK)
    rtneat.evolve(config, fitness_examples.xor3, seed=5, out=tmp_path / "full", progress=False)
    (tmp_path / "mine.toml").write_text(config.to_toml())
    args = ["--seed", "5", "--out", "part", "--quiet", "--set", "run.reproductions=150"]
    assert cli("run", "mine.toml", *args, cwd=tmp_path).returncode == 0
    # the budget is the config's: resume to 300 from the directory of a 150-reproduction run
    resumed = cli("resume", "part", "--reproductions", "300", "--quiet", cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert (tmp_path / "part" / "metrics.csv").read_text() == (
        tmp_path / "full" / "metrics.csv"
    ).read_text()
    swept = cli("sweep", "mine.toml", "--seeds", "2", "--out", "sweep", "--workers", "1",
                "--quiet", cwd=tmp_path)  # fmt: skip
    assert swept.returncode == 0, swept.stderr
    assert (tmp_path / "sweep" / "results.sqlite").is_file()


def test_a_task_object_stops_the_run_when_solved_and_adds_to_the_summary(tmp_path) -> None:
    task = fitness_examples.ReachesNinety()
    config = small("xor3-tuned", **{"run.stop_fitness": 1.0, "run.reproductions": 3000})
    result = rtneat.evolve(config, task, seed=1, out=tmp_path / "run", progress=False)
    assert result.solved and task.reached
    assert result.reproductions < 3000
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["evaluations"] == task.evaluations == result.summary["evaluations"]
    assert summary["solved"] is True
    state = json.loads((tmp_path / "run" / "checkpoint.json").read_text())["problem"]["task"]
    assert state == {"evaluations": task.evaluations, "reached": True}


# -- the fitness rules ---------------------------------------------------------------------------


@given(st.floats(-1e6, 1e6), st.floats(0.01, 100.0))
def test_softplus_gives_every_finite_score_a_positive_raw_fitness_in_order(score, scale) -> None:
    task = TaskConfig(type="python", fitness_transform="softplus", fitness_scale=scale)
    raw = transform_fitness(task, score)
    assert raw >= 0.0 and math.isfinite(raw)
    assert raw >= score - 1e-12 * abs(score)  # softplus lies above the identity ...
    assert transform_fitness(task, score + scale) >= raw  # ... and is monotone
    assert transform_array(task, np.array([score]))[0] == pytest.approx(raw, rel=1e-12, abs=1e-300)


@pytest.mark.parametrize(
    ("value", "words"),
    [(math.nan, "nan is not a finite number"), (-0.5, "-0.5 is negative"), (math.inf, "inf")],
)
def test_a_bad_raw_fitness_is_refused_naming_the_slot_and_the_value(value, words) -> None:
    with pytest.raises(FitnessError, match=rf"slot 1: fitness {words}.*task.fitness_transform"):
        check_scores(TaskConfig(), np.array([0.5, value, 0.2]))


def test_a_fitness_so_large_that_the_population_sum_overflows_is_refused() -> None:
    with pytest.raises(FitnessError, match=r"slot 0: fitness 1e\+307 is above 1e\+100"):
        check_scores(TaskConfig(), np.full(20, 1e307))  # the mean of these is inf
    assert check_scores(TaskConfig(), np.full(20, 1e100)).sum() < math.inf


class RaisingFloat(float):
    def __float__(self) -> float:
        raise RuntimeError("no float today")


@pytest.mark.parametrize(
    ("value", "words"),
    [
        ("0.5", r"returned '0\.5' \(str\), not a number"),
        (True, r"returned True \(bool\), not a number"),
        (np.bool_(False), r"returned (np\.)?False_? \(bool_?\), not a number"),
        (np.array([0.5]), r"returned array\(\[0\.5\]\) \(ndarray\), not a number"),
        (RaisingFloat(0.5), r"returned 0\.5 \(RaisingFloat\), not a number"),
        (None, r"returned None \(NoneType\), not a number"),
        (1e307, r"fitness 1e\+307 is above 1e\+100"),
    ],
)  # fmt: skip
def test_a_fitness_that_is_not_a_usable_real_number_is_a_fitness_error(value, words) -> None:
    config = small(**PYTHON_TASK, **{"run.reproductions": 30})
    with pytest.raises(FitnessError, match=rf"^slot 0: .*{words}"):
        rtneat.evolve(config, lambda network: value, progress=False)


@pytest.mark.parametrize("value", [1, np.float32(0.25), np.int64(2), np.float64(0.5)])
def test_ints_floats_and_numpy_scalars_are_fitness(value) -> None:
    config = small(**PYTHON_TASK, **{"run.reproductions": 30})
    result = rtneat.evolve(config, lambda network: value, progress=False)
    assert result.best_fitness == float(value)


def test_an_offset_makes_a_negative_natural_score_usable_and_is_no_clamp() -> None:
    offset = {**PYTHON_TASK, "task.fitness_transform": "offset", "task.fitness_offset": 0.5}
    shifted = rtneat.evolve(small(**offset), fitness_examples.xor3_shifted, seed=3, progress=False)
    best = shifted.best.network()  # what is reported is the score itself, not its transform
    assert shifted.best_fitness == pytest.approx(fitness_examples.xor3_shifted(best))
    assert shifted.best_fitness < 0.5 < shifted.best_fitness + 0.5
    offset["task.fitness_offset"] = 0.0
    with pytest.raises(FitnessError, match=r"slot 0: fitness -0\.\d+ \(raw -0\.\d+\) is negative"):
        rtneat.evolve(small(**offset), fitness_examples.xor3_minus_one, seed=3, progress=False)


@pytest.mark.parametrize(
    ("action", "words", "cli_words"),
    [
        ("raise", r"fitness_examples:misbehaving raised ZeroDivisionError: the user's bug",
         "raised ZeroDivisionError: the user's bug"),
        ("nan", r"fitness nan is not a finite number", "fitness nan is not a finite number"),
        ("negative", r"fitness -0.25 is negative", "fitness -0.25 is negative"),
        ("text", r"fitness_examples:misbehaving returned 'high' \(str\), not a number",
         "returned 'high' (str)"),
    ],
)  # fmt: skip
def test_a_misbehaving_fitness_is_a_fitness_error_and_one_line_from_the_cli(
    tmp_path, monkeypatch, action, words, cli_words
) -> None:
    for at in ("5", "60"):  # in the initial population, and in the loop
        monkeypatch.setenv("RTNEAT_TEST_AT", at)
        monkeypatch.setenv("RTNEAT_TEST_DO", action)
        fitness_examples.calls = 0
        with pytest.raises(FitnessError, match=rf"slot \d+: {words}") as caught:
            rtneat.evolve(small(), fitness_examples.misbehaving, seed=1, out=tmp_path / at,
                          progress=False)  # fmt: skip
        assert not (tmp_path / at).exists()  # a failed run leaves no directory
        if action == "raise":
            assert isinstance(caught.value.__cause__, ZeroDivisionError)
    task = {**PYTHON_TASK, "task.fitness": "fitness_examples:misbehaving"}
    sets = [f"--set={k}={json.dumps(v)}" for k, v in task.items()]
    result = cli("run", "xor3", "--out", "run", "--quiet", "--set", "run.reproductions=200", *sets,
                 cwd=tmp_path, RTNEAT_TEST_AT="60", RTNEAT_TEST_DO=action)  # fmt: skip
    line = one_error_line(result)
    assert "error: slot " in line and cli_words in line
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize(
    ("fitness", "words"),
    [
        ("no_such_module:f", "cannot import no_such_module (ModuleNotFoundError"),
        ("fitness_examples:nope", "fitness_examples has no 'nope'"),
        ("fitness_examples:XOR3_EXPECTED", "is a list, not a function"),
        ("not a name", 'is not "package.module:function"'),
        ("", "a python task names its fitness function"),
    ],
)
def test_a_fitness_that_cannot_be_imported_is_refused_before_any_work(tmp_path, fitness, words):
    sets = [
        f"--set={k}={json.dumps(v)}" for k, v in {**PYTHON_TASK, "task.fitness": fitness}.items()
    ]
    result = cli("run", "xor3", "--out", "run", "--quiet", *sets, cwd=tmp_path)
    assert words in one_error_line(result)
    assert not (tmp_path / "run").exists()
    with pytest.raises(ConfigError, match="task.fitness"):
        rtneat.run(small(**{**PYTHON_TASK, "task.fitness": fitness}))


def test_a_default_or_incomplete_config_is_refused_by_name_never_an_index_error() -> None:
    with pytest.raises(
        ConfigError, match="task.inputs: a truth table needs at least one input row"
    ):
        Run(Config(), 0, None)
    with pytest.raises(ConfigError, match="task.inputs"):
        rtneat.evolve(Config(), fitness_examples.xor3, progress=False)
    with pytest.raises(ConfigError, match="task.inputs: \\[\\] is not a count"):
        rtneat.evolve(Config(task=TaskConfig(type="python")), fitness_examples.xor3)
    with pytest.raises(TypeError, match="fitness must be a function"):
        rtneat.evolve(small(), 3.0)  # type: ignore[arg-type]


# -- interrupted inside the user's fitness --------------------------------------------------------


@pytest.mark.parametrize("action", ["sigint", "interrupt"])
def test_an_interrupt_inside_the_fitness_leaves_a_checkpoint_that_resumes_exactly(
    tmp_path, monkeypatch, action
) -> None:
    """Ctrl-C during an evaluation stops the run after that replacement and saves it; a
    KeyboardInterrupt the fitness raises itself leaves the last checkpoint. Either resumes to
    the straight run's files."""
    straight = tmp_path / "straight"
    rtneat.evolve(small(), fitness_examples.xor3, seed=6, out=straight, progress=False)
    monkeypatch.setenv("RTNEAT_TEST_AT", "150")  # 20 initial evaluations, then 130 births
    monkeypatch.setenv("RTNEAT_TEST_DO", action)
    fitness_examples.calls = 0
    target = tmp_path / "stopped"
    expected = KeyboardInterrupt if action == "sigint" else FitnessInterrupted
    with pytest.raises(expected):
        rtneat.evolve(small(), fitness_examples.misbehaving, seed=6, out=target, progress=False)
    checkpoint = json.loads((target / "checkpoint.json").read_text())
    done = checkpoint["population"]["reproductions"]
    assert done == (130 if action == "sigint" else 100)  # the births finished, or the last save
    run = Run.from_checkpoint(target / "checkpoint.json")
    run.advance(300)
    run.write_outputs()
    assert files(target) == files(straight)


def test_a_run_whose_fitness_has_no_importable_name_warns_and_resumes_from_python(tmp_path):
    config = small(**{**PYTHON_TASK, "run.reproductions": 150, "run.stop_fitness": 2.0})
    score = lambda network: fitness_examples.xor3(network)  # noqa: E731 - not importable
    straight = rtneat.evolve(config, fitness_examples.xor3, seed=4, progress=False)
    short = config.replace(run=dataclasses.replace(config.run, reproductions=100))
    with pytest.warns(rtneat.ConfigWarning, match=r"rtneat.resume\('.*', fitness=\.\.\.\)"):
        rtneat.evolve(short, score, seed=4, out=tmp_path / "run", progress=False)
    with pytest.raises(ConfigError, match=r"continue it from Python, rtneat.resume\("):
        rtneat.resume(tmp_path / "run")  # nothing names the function
    resumed = rtneat.resume(tmp_path / "run", score, reproductions=150)
    assert resumed.reproductions == 150 and resumed.best == straight.best
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["reproductions"] == 150


@pytest.mark.parametrize("seed", [None, 2**70, -1, True, 1.5])
def test_evolve_and_run_refuse_a_seed_resume_would_refuse(tmp_path, seed):
    config = small(**PYTHON_TASK)
    with pytest.raises(ConfigError, match=r"seed: .* is not an integer in \[0, 2\*\*62\]"):
        rtneat.evolve(config, fitness_examples.xor3, seed=seed, out=tmp_path, progress=False)
    with pytest.raises(ConfigError, match=r"seed: "):
        rtneat.run(config, seed=seed)
    assert list(tmp_path.iterdir()) == []
