"""rtNEAT in the real-time game (thesis §5.2): the session, headless runs and the `rtneat game` CLI."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from PIL import Image
from typer.testing import CliRunner

from rtneat.cli import app
from rtneat.experiments.registry import load_experiment
from rtneat.game.session import GameSession
from rtneat.tasks.game import (
    METRICS_FIELDS,
    EvolvingGame,
    min_lifetime_ticks,
    run_headless,
)

runner = CliRunner()


def small_game(agents: int = 40, seed: int = 3, name: str = "game-circle-100") -> EvolvingGame:
    return EvolvingGame(load_experiment(name), seed=seed, num_agents=agents)


def test_evolving_game_is_a_game_session_with_thesis_timing() -> None:
    game = small_game()
    assert isinstance(game, GameSession)
    assert min_lifetime_ticks(game.config) == 180  # 3.0 s × 60 ticks (§5.2)
    assert game.config.population.ineligible_fraction == 0.25
    for _ in range(179):
        assert game.step() == []  # nobody has lived the 3.0 s yet
    # eq. 11: n = 180 / (40 · 0.25) = 18 ticks between replacements: ticks 180, 198, ..., 360
    done = sum(len(game.step()) for _ in range(181))
    assert done == 11 and game.reproductions == 11


def test_ages_of_the_core_and_the_world_stay_equal() -> None:
    game = small_game()
    for _ in range(600):
        game.step()
    np.testing.assert_array_equal(game.core.agents.age, game.world.ages)


def test_brain_swap_keeps_the_body_where_it_is_and_restarts_age_and_fitness() -> None:
    game = small_game()
    for _ in range(180):
        game.step()
    before = None
    for _ in range(50):
        before = game.world.positions.copy()
        replaced = game.step()
        if replaced:
            break
    assert replaced, "no replacement within 50 ticks after the minimum lifetime"
    slot = replaced[0]
    # The body moved one tick with its old brain and then kept its place: no respawn at the spawn.
    moved = np.linalg.norm(game.world.positions[slot] - before[slot])
    assert moved <= game.world.max_speed * np.sqrt(2) * game.world.dt + 1e-9
    assert game.world.ages[slot] == 0 and game.world.fitness_sum[slot] == 0.0
    assert game.core.agents.age[slot] == 0 and game.core.agents.fitness[slot] == 0.0
    # The brain in the slot is the child's: the batched network agrees with a fresh one.
    assert_brains_are_the_genomes(game)


def test_restart_replays_the_run_exactly_and_move_objective_moves_it() -> None:
    game = small_game()
    for _ in range(400):
        game.step()
    positions = game.world.positions.copy()
    game.restart()
    for _ in range(400):
        game.step()
    np.testing.assert_array_equal(game.world.positions, positions)
    game.move_objective(100.0, 500.0)
    assert game.world.objective.centre == (100.0, 500.0)


def test_the_population_finds_the_circle_of_radius_100() -> None:
    """Seed 1, 100 agents: from 0 % inside to most agents inside within 80 simulated seconds."""
    run = run_headless(load_experiment("game-circle-100"), seed=1, ticks=4800)
    first, last = run.rows[0], run.rows[-1]
    assert first["fraction_inside"] == 0.0
    assert last["fraction_inside"] >= 0.6, last
    assert last["mean_fitness"] > 20 * max(run.rows[3]["mean_fitness"], 1e-9)


def _run_cli(out: Path, *extra: str) -> object:
    return runner.invoke(
        app,
        ["game", "game-circle-100", "--headless", "--ticks", "600", "--agents", "30", "--out"]
        + [str(out), "--seed", "4", *extra],
    )


def test_headless_cli_writes_metrics_summary_frame_and_config(tmp_path: Path) -> None:
    result = _run_cli(tmp_path / "run")
    assert result.exit_code == 0, result.output
    assert len(result.output.strip().splitlines()) == 1
    assert "game-circle-100 seed 4, 30 agents: 600 ticks" in result.output
    run = tmp_path / "run"
    with (run / "metrics.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert tuple(rows[0]) == METRICS_FIELDS
    assert [int(r["tick"]) for r in rows] == list(range(0, 601, 60))  # one row a simulated second
    summary = json.loads((run / "summary.json").read_text())
    for key in ("fraction_inside", "first_tick_90", "ticks_per_s", "experiment", "seed", "agents"):
        assert key in summary
    assert summary["agents"] == 30 and summary["ticks"] == 600 and summary["seed"] == 4
    assert Image.open(run / "final.png").size == (800, 600)
    config = load_experiment(str(run / "config.toml"))
    assert config.population.size == 30 and config.task.type == "game"


def test_same_seed_gives_identical_metrics_and_a_gif_changes_nothing(tmp_path: Path) -> None:
    assert _run_cli(tmp_path / "a").exit_code == 0
    gif = tmp_path / "run.gif"
    result = _run_cli(tmp_path / "b", "--gif", str(gif), "--gif-every", "30")
    assert result.exit_code == 0, result.output
    a, b = ((tmp_path / d / "metrics.csv").read_bytes() for d in "ab")
    assert a == b
    assert Image.open(gif).n_frames == 20


def test_bad_game_input_is_one_line_and_exit_2_before_any_work(tmp_path: Path) -> None:
    out = tmp_path / "never"
    cases = [
        ["game", "xor3", "--headless", "--ticks", "5", "--out", str(out)],
        ["game", "--headless", "--out", str(out)],
        ["game", "--set", "game.radius=-3", "--headless", "--ticks", "5", "--out", str(out)],
        ["game", "--set", "game.centre_x=9000", "--headless", "--ticks", "5", "--out", str(out)],
        ["game", "--agents", "1", "--headless", "--ticks", "5", "--out", str(out)],
        ["game", "--headless", "--ticks", "5", "--screenshot", "x.png", "--out", str(out)],
        ["run", "game-circle-20"],
    ]
    for args in cases:
        result = runner.invoke(app, args)
        assert result.exit_code == 2, (args, result.output)
        assert result.output.count("\n") == 1 and result.output.startswith("error:"), result.output
    assert not out.exists()


def test_schedule_mutations_re_set_the_brains_and_restart_their_lives() -> None:
    """After a replacement the core's schedule (game-combined-2: exploit ranks 10-30 %, explore
    the worst 20 %) mutates agents in place; each mutated slot gets its new brain and is a
    newborn again, in the core and in the world, its body where it was."""
    game = small_game(name="game-combined-2")
    for _ in range(179):
        assert game.step() == []
    before = game.world.positions.copy()
    replaced = game.step()  # tick 180: the first replacement, then the schedule's passes
    assert len(replaced) == 1 and game.schedule_mutations > 0
    newborn = np.flatnonzero(game.world.ages == 0).tolist()
    assert len(newborn) == 1 + game.schedule_mutations and set(replaced) < set(newborn)
    np.testing.assert_array_equal(game.core.agents.age, game.world.ages)
    assert (game.world.fitness_sum[newborn] == 0.0).all()
    moved = np.linalg.norm(game.world.positions[newborn] - before[newborn], axis=1)
    assert (moved <= game.world.max_speed * np.sqrt(2) * game.world.dt + 1e-9).all()
    assert_brains_are_the_genomes(game)


def assert_brains_are_the_genomes(game: EvolvingGame) -> None:
    """The batched brains answer as networks built afresh from the core's genomes."""
    from rtneat.network.population import PopulationNetwork

    genomes = [game.genome(slot) for slot in range(game.num_agents)]
    fresh = PopulationNetwork.from_genomes(genomes, dtype=game.brains.dtype)
    obs = game.world.observe()
    np.testing.assert_allclose(game.brains.activate(obs), fresh.activate(obs))


def test_a_game_without_the_compiler_runs_the_same_bits(tmp_path: Path) -> None:
    """RTNEAT_NO_JIT=1 runs the same source as plain Python: the same float32 brains, the same
    replacements, the same metrics (43 reproductions here)."""
    args = ["game", "game-combined-2", "--headless", "--ticks", "1200", "--agents", "30"]
    metrics = {}
    for no_jit in ("0", "1"):
        out = tmp_path / no_jit
        subprocess.run(
            [sys.executable, "-m", "rtneat", *args, "--seed", "3", "--out", str(out)],
            env=os.environ | {"RTNEAT_NO_JIT": no_jit},
            check=True,
            capture_output=True,
            timeout=900,
        )
        metrics[no_jit] = (out / "metrics.csv").read_text()
    assert metrics["0"] == metrics["1"]
    assert metrics["0"].splitlines()[-1].split(",")[1] == "43"
