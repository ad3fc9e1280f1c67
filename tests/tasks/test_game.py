"""rtNEAT in the real-time game (thesis §5.2): the session, headless runs and the `rtneat game` CLI."""

from __future__ import annotations

import csv
import json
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
    assert game.loop.population.ineligible_fraction == 0.25
    for _ in range(179):
        assert game.step() == []  # nobody has lived the 3.0 s yet
    # eq. 11: n = 180 / (40 · 0.25) = 18 ticks between replacements: ticks 180, 198, ..., 360
    done = sum(len(game.step()) for _ in range(181))
    assert done == 11 and game.loop.reproductions == 11


def test_ages_of_the_loop_and_the_world_stay_equal() -> None:
    game = small_game()
    for _ in range(600):
        game.step()
    np.testing.assert_array_equal(game.loop.age, game.world.ages)


def test_brain_swap_keeps_the_body_where_it_is_and_restarts_age_and_fitness() -> None:
    game = small_game()
    for _ in range(180):
        game.step()
    before = None
    for _ in range(50):
        before = game.world.positions.copy()
        replacements = game.step()
        if replacements:
            break
    assert replacements, "no replacement within 50 ticks after the minimum lifetime"
    slot = replacements[0].slot
    # The body moved one tick with its old brain and then kept its place: no respawn at the spawn.
    moved = np.linalg.norm(game.world.positions[slot] - before[slot])
    assert moved <= game.world.max_speed * np.sqrt(2) * game.world.dt + 1e-9
    assert game.world.ages[slot] == 0 and game.world.fitness_sum[slot] == 0.0
    # The brain in the slot is the child's: the batched network agrees with a fresh one.
    from rtneat.network.population import PopulationNetwork

    fresh = PopulationNetwork.from_genomes(game.loop.genomes, dtype=game.brains.dtype)
    obs = game.world.observe()
    np.testing.assert_allclose(game.brains.activate(obs), fresh.activate(obs))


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


def test_a_schedule_hook_re_sets_the_mutated_brains_and_restarts_their_lives() -> None:
    """Hooks run after each replacement; a mutated slot gets its new brain and is a newborn again."""
    mutated: list[int] = []

    def hook(loop, rng):  # a stand-in schedule: perturb the oldest agent's first weight
        slot = int(np.argmax(loop.age))
        connections = loop.genomes[slot].connections
        key = next(iter(connections))
        connections[key] = connections[key]._replace(weight=connections[key].weight + 1.0)
        mutated.append(slot)
        return [slot]

    config = load_experiment("game-circle-100")
    game = EvolvingGame(config, seed=3, num_agents=40, hooks=lambda c, r: [hook])
    for _ in range(200):
        replacements = game.step()
        if replacements:
            break
    slot = mutated[-1]
    assert game.world.ages[slot] == 0 and game.loop.age[slot] == 0
    from rtneat.network.population import PopulationNetwork

    obs = game.world.observe()
    fresh = PopulationNetwork.from_genomes(game.loop.genomes, dtype=game.brains.dtype).activate(obs)
    np.testing.assert_allclose(game.brains.activate(obs), fresh)
