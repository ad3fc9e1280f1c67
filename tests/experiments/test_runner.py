"""Runs are deterministic, checkpoints round-trip, and a resumed run equals a straight one."""

from __future__ import annotations

import json

import pytest

from rtneat.errors import CheckpointError
from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import Run, run_experiment
from rtneat.io.checkpoint import seal
from rtneat.io.jsonio import genome_from_dict


def test_the_same_seed_gives_byte_identical_metrics_and_best(tmp_path, tiny_config):
    run_experiment(tiny_config, 3, tmp_path / "a")
    run_experiment(tiny_config, 3, tmp_path / "b")
    for name in ("metrics.csv", "best.json", "checkpoint.json"):
        a, b = (tmp_path / d / name for d in ("a", "b"))
        if name == "checkpoint.json":  # holds the wall time; everything else must match
            da, db = json.loads(a.read_text()), json.loads(b.read_text())
            for key in ("wall_s", "digest"):  # the digest covers the wall time
                da.pop(key), db.pop(key)
            assert da == db
        else:
            assert a.read_bytes() == b.read_bytes()


def test_another_seed_gives_another_run(tmp_path, tiny_config):
    run_experiment(tiny_config, 3, tmp_path / "a")
    run_experiment(tiny_config, 4, tmp_path / "b")
    assert (tmp_path / "a/metrics.csv").read_bytes() != (tmp_path / "b/metrics.csv").read_bytes()


def test_a_run_writes_every_output_file(tmp_path, tiny_config):
    run_experiment(tiny_config, 1, tmp_path)
    for name in (
        "config.toml",
        "metrics.csv",
        "best.json",
        "checkpoint.json",
        "fitness.png",
        "summary.json",
    ):
        assert (tmp_path / name).stat().st_size > 0
    header = (tmp_path / "metrics.csv").read_text().splitlines()[0]
    assert (
        header
        == "reproduction,best_fitness,mean_fitness,species,threshold,best_nodes,best_connections"
    )
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary) == {
        "experiment",
        "seed",
        "solved",
        "reproductions",
        "best_fitness",
        "wall_s",
    }
    rows = (tmp_path / "metrics.csv").read_text().splitlines()[1:]
    assert [int(r.split(",")[0]) for r in rows][:3] == [0, 10, 20]


@pytest.mark.parametrize("first_budget", [60, 75])
def test_a_stopped_and_resumed_run_equals_one_run_straight_through(
    tmp_path, tiny_config, first_budget
):
    config = tiny_config.replace(
        run=tiny_config.run.__class__(reproductions=150, stop_fitness=2.0, checkpoint_every=50)
    )
    run_experiment(config, 7, tmp_path / "straight")
    short = config.replace(
        run=config.run.__class__(reproductions=first_budget, stop_fitness=2.0, checkpoint_every=50)
    )
    run_experiment(short, 7, tmp_path / "resumed")
    resumed = Run.from_checkpoint(tmp_path / "resumed/checkpoint.json")
    resumed.advance(150, on_checkpoint=resumed.write_checkpoint)
    resumed.write_outputs()
    for name in ("metrics.csv", "best.json"):
        assert (tmp_path / "straight" / name).read_bytes() == (
            tmp_path / "resumed" / name
        ).read_bytes()


def stopped_at_40(tmp_path, tiny_config) -> tuple[Run, Run]:
    """A 100-reproduction run straight through, and the same run stopped at 40, its checkpoint
    written in `tmp_path`."""
    config = tiny_config.replace(
        run=tiny_config.run.__class__(reproductions=100, stop_fitness=2.0, checkpoint_every=40)
    )
    straight = run_experiment(config, 5)
    partial = Run(config, 5, tmp_path)
    partial.write_config()
    partial.advance(40)
    partial.write_checkpoint()
    return straight, partial


def test_a_run_resumed_from_a_mid_run_checkpoint_continues_bit_for_bit(tmp_path, tiny_config):
    straight, _ = stopped_at_40(tmp_path, tiny_config)
    resumed = Run.from_checkpoint(tmp_path / "checkpoint.json")
    resumed.advance(100)
    assert resumed.metrics == straight.metrics
    assert resumed.core.agents.fitness.tolist() == straight.core.agents.fitness.tolist()


def test_checkpoints_hold_genomes_in_columns_and_older_ones_in_rows_still_resume(
    tmp_path, tiny_config
):
    """A checkpoint writes each genome as columns (genome version 2); one whose genomes are
    rows (version 1, as rtneat wrote them before) resumes the same, bit for bit."""
    straight, partial = stopped_at_40(tmp_path, tiny_config)
    path = tmp_path / "checkpoint.json"
    data = json.loads(path.read_text())
    population = data["population"]
    assert {genome["version"] for genome in population["genomes"]} == {2}
    rows = partial.genomes
    assert [genome_from_dict(g) for g in population["genomes"]] == [
        genome_from_dict(g) for g in rows
    ]
    population["genomes"] = rows
    for k, species in enumerate(population["speciation"]["species"]):
        species["representative"] = partial.problem.encode(partial.core.species.reps, k)
    path.write_text(json.dumps(seal(data)))
    resumed = Run.from_checkpoint(path)
    resumed.advance(100)
    assert resumed.metrics == straight.metrics
    assert resumed.genomes == straight.genomes


def test_a_stop_fitness_above_any_reachable_fitness_runs_the_whole_budget(tiny_config):
    config = load_experiment("xor2-connected", ["run.reproductions=80", "run.stop_fitness=1.5"])
    run = run_experiment(config, 1)
    assert run.reproductions == 80 and not run.solved


def test_a_corrupt_checkpoint_is_refused(tmp_path, tiny_config):
    run_experiment(tiny_config, 1, tmp_path)
    path = tmp_path / "checkpoint.json"
    data = json.loads(path.read_text())
    del data["population"]["fitness"]
    path.write_text(json.dumps(data))
    with pytest.raises(CheckpointError, match="does not match its digest"):
        Run.from_checkpoint(path)
    path.write_text(json.dumps(seal(data)))  # digest renewed: the state check names the field
    with pytest.raises(CheckpointError, match="population: missing field 'fitness'"):
        Run.from_checkpoint(path)
    path.write_text(path.read_text()[:100])
    with pytest.raises(CheckpointError, match="truncated"):
        Run.from_checkpoint(path)
