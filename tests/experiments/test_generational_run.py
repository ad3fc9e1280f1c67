"""`run.algorithm = "neat"` everywhere a truth-table run goes: `rtneat run` and `resume`,
`rtneat.evolve` and `rtneat.run`, the metrics' generation column, one-line refusals of what it
does not run yet, and the offspring each species gets (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

import rtneat
from fitness_examples import xor3
from rtneat.cli import app
from rtneat.errors import ConfigError
from rtneat.evolution.generation import offspring_counts
from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import GENERATION_METRICS_FIELDS, GenerationalRun

NEAT = ["--set", "run.algorithm=neat", "--set", "population.size=20", "--quiet"]


def invoke(*args: str):
    return CliRunner().invoke(app, list(args))


def test_rtneat_run_with_neat_writes_a_generation_a_metrics_row(tmp_path):
    out = tmp_path / "run"
    result = invoke("run", "xor3", "--out", str(out), "--set", "run.reproductions=110", *NEAT)
    assert result.exit_code == 0, result.output
    lines = (out / "metrics.csv").read_text().splitlines()
    assert lines[0] == ",".join(GENERATION_METRICS_FIELDS)
    rows = [line.split(",")[:2] for line in lines[1:]]
    assert rows == [[str(20 * g), str(g)] for g in range(6)]  # 110 births: 5 generations of 20


def test_rtneat_resume_of_a_neat_run_is_the_straight_run_byte_for_byte(tmp_path):
    every = ["--set", "run.checkpoint_every=40", "--seed", "3", *NEAT]
    part, straight = tmp_path / "part", tmp_path / "straight"
    assert invoke("run", "xor3-combined-2", "--out", str(part),
                  "--set", "run.reproductions=60", *every).exit_code == 0  # fmt: skip
    assert invoke("resume", str(part), "--reproductions", "200").exit_code == 0
    assert invoke("run", "xor3-combined-2", "--out", str(straight),
                  "--set", "run.reproductions=200", *every).exit_code == 0  # fmt: skip
    for name in ("metrics.csv", "best.json"):
        assert (part / name).read_bytes() == (straight / name).read_bytes(), name


def test_evolve_with_eq_13_in_python_is_the_truth_table_run_bit_for_bit():
    """`rtneat.evolve` and `rtneat.run` take the algorithm, and score the same generations."""
    values = {"run.algorithm": "neat", "run.reproductions": 200, "population.size": 20,
              "run.stop_fitness": 1.5}  # fmt: skip
    python = dict(values, **{"task.type": "python", "task.inputs": 3, "task.outputs": 1})
    evolved = rtneat.evolve(rtneat.load_config("xor3-tuned", python), xor3, progress=False)
    table = rtneat.run(rtneat.load_config("xor3-tuned", values))
    assert [row["generation"] for row in table.metrics] == list(range(11))
    assert evolved.metrics == table.metrics and evolved.best == table.best


@pytest.mark.parametrize(
    ("experiment", "overrides"),
    [
        ("vector-agents", []),
    ],
)
def test_neat_refuses_the_tasks_it_does_not_run_yet_in_one_line(experiment, overrides):
    with pytest.raises(
        ConfigError, match=r"^run\.algorithm: 'neat' runs truth-table, python, gymnasium and game"
    ):
        load_experiment(experiment, ["run.algorithm=neat", *overrides])
    with pytest.raises(ConfigError, match=r"^run\.algorithm: 'neat' replaces the whole population"):
        load_experiment("gym-cartpole-realtime", ["run.algorithm=neat"])


def test_a_gymnasium_generation_is_one_batch_the_same_bits_on_two_workers() -> None:
    pytest.importorskip("gymnasium", reason="a gym task needs the optional rtneat[gym] extra")
    values = {"run.algorithm": "neat", "population.size": 10, "run.reproductions": 40,
              "task.env_id": "Acrobot-v1", "task.solve_return": 1e9}  # fmt: skip
    here = rtneat.run(rtneat.load_config("gym-cartpole", values), seed=2)
    pooled = rtneat.run(rtneat.load_config("gym-cartpole", {**values, "evaluation.workers": 2}),
                        seed=2)  # fmt: skip
    assert [row["generation"] for row in here.metrics] == list(range(5))
    assert here.metrics == pooled.metrics and here.best == pooled.best
    assert max(row["best_fitness"] for row in here.metrics) < 0  # Acrobot's returns, unranked


@pytest.mark.parametrize(
    ("override", "message"),
    [
        (
            "run.algorithm=generational",
            "run.algorithm: 'generational' is not one of 'rtneat', 'neat'",
        ),
        ("neat.elitism_min_size=0", "neat.elitism_min_size: 0 must be at least 1"),
        ("neat.stagnation=-1", "neat.stagnation: -1 must be at least 0"),
        (
            "neat.interspecies_mating_rate=1.5",
            "neat.interspecies_mating_rate: 1.5 is not a probability",
        ),
    ],
)
def test_bad_neat_settings_name_the_key_the_value_and_what_is_allowed(override, message):
    with pytest.raises(ConfigError, match="^" + message.replace(".", r"\.")):
        load_experiment("xor3", [override])


@pytest.fixture(scope="module")
def generational_run() -> GenerationalRun:
    return GenerationalRun(load_experiment("xor3-tuned", ["run.algorithm=neat"]), 5, None)


@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_offspring_fill_the_population_in_proportion_to_summed_adjusted_fitness(
    data, generational_run
):
    """|P| children in all; a stagnant species (but the best genome's) none; every other
    species its quota |P|·F̄ₖ/ΣF̄ rounded down or up."""
    core, lineage = generational_run.core, generational_run.lineage
    size = core.agents.fitness.shape[0]
    count = int(data.draw(st.integers(1, 6)))
    of = np.array(data.draw(st.lists(st.integers(0, count - 1), min_size=size, max_size=size)))
    fitness = np.array(data.draw(st.lists(st.sampled_from([0.0, 0.25, 0.5, 1.0, 3.0]),
                                          min_size=size, max_size=size)))  # fmt: skip
    present = sorted(set(of.tolist()))
    species = core.species
    species.count[0] = len(present)
    species.ids[: len(present)] = present
    species.pos[:] = -1
    species.pos[present] = np.arange(len(present))
    species.of[:] = of
    species.members[:] = 0
    np.add.at(species.members, of, 1)
    core.agents.fitness[:] = fitness
    generation = 20
    improved = data.draw(st.lists(st.sampled_from([0, 19]), min_size=count, max_size=count))
    lineage.improved[:count] = improved  # 0: stagnant for 20 generations (limit 15), 19: not
    counts = offspring_counts(core, lineage, generation)
    assert counts.sum() == size
    champion = int(of[np.argmax(fitness)])
    allowed = [sid == champion or improved[sid] == 19 for sid in present]
    means = np.array([fitness[of == sid].mean() for sid in present])
    share = np.where(allowed, means, 0.0)
    quota = (
        size * share / share.sum() if share.sum() > 0 else size * np.array(allowed) / sum(allowed)
    )
    for k in range(len(present)):
        if not allowed[k]:
            assert counts[k] == 0
        else:
            assert np.floor(quota[k]) - 1e-9 <= counts[k] <= np.floor(quota[k]) + 1


def test_a_sweep_records_a_neat_run_and_reports_it(tmp_path):
    from rtneat.analysis.report import write_report
    from rtneat.sweeps.results import RESULTS_FILE, ResultsDB
    from rtneat.sweeps.sweep import execute_run

    config = load_experiment("xor2-tuned", ["run.algorithm=neat", "run.reproductions=100"])
    outcome = execute_run(config.to_dict(), 1)
    with ResultsDB(tmp_path / RESULTS_FILE) as db:
        key = (config.experiment.name, 1, config.digest())
        assert db.record(key, config.to_dict(), outcome["summary"], outcome["metrics"], "0")
        (recorded,) = db.runs()
    assert [row["reproduction"] for row in recorded.metrics] == [0, 50, 100]
    write_report(tmp_path)
    assert (tmp_path / "report.md").is_file()


def test_a_real_time_population_refuses_neat_in_one_line():
    config = rtneat.load_config(
        "xor3-tuned",
        {
            "run.algorithm": "neat",
            "task.type": "python",
            "task.inputs": 2,
            "task.outputs": 1,
            "run.stop_fitness": 1.0,
        },  # fmt: skip
    )
    with pytest.raises(ConfigError, match=r"^run\.algorithm: 'neat'; rtneat\.Population"):
        rtneat.Population(config)


def test_the_game_in_generations_replaces_every_brain_at_once_every_m_ticks() -> None:
    from rtneat.tasks.game import run_headless
    from rtneat.tasks.realtime import min_lifetime_ticks

    config = load_experiment("game-circle-20", ["run.algorithm=neat", "population.size=20"])
    m = min_lifetime_ticks(config)
    run = run_headless(config, seed=2, ticks=3 * m, num_agents=20)
    population = run.game.population
    assert population.generational and population.ticks == 3 * m  # one tick a tick
    assert population.reproductions == 3 * 20  # three generations of |P| births
    rows = run.rows  # bit for bit the same run again
    assert run_headless(config, seed=2, ticks=3 * m, num_agents=20).rows == rows
