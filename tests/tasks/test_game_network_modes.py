"""The game runs every network mode the config allows (recurrent brains give finite actions)."""

from __future__ import annotations

import numpy as np
import pytest

from rtneat.experiments.registry import load_experiment
from rtneat.network.population import PopulationNetwork
from rtneat.tasks.game import EvolvingGame, run_headless


@pytest.mark.parametrize("seed", [1, 2])
def test_recurrent_brains_play_600_ticks_with_finite_actions(seed: int) -> None:
    """`rtneat game game-circle-100 --headless --ticks 600 --set network.mode=recurrent` used to
    die with "agent 51: non-finite action [-inf, ...]": identity outputs on a loop of gain > 1
    overflowed float32. Now their state stops at the bound, which the world's tanh maps to ±1."""
    config = load_experiment("game-circle-100", ["network.mode=recurrent"])
    run = run_headless(config, seed=seed, ticks=600)
    game = run.game
    assert game.brains.recurrent
    assert game.reproductions > 0
    actions = game.brains.activate(game.world.observe())
    assert np.isfinite(actions).all()
    assert np.isfinite(game.world.lifetime_fitness()).all()


@pytest.mark.parametrize("mode", ["feedforward", "recurrent"])
def test_brains_swapped_from_rows_equal_brains_built_from_the_genomes(mode: str) -> None:
    """After many replacements and schedule passes, every slot's brain (set from its store row)
    gives the bits of a population built afresh from the genomes those rows hold."""
    game = EvolvingGame(
        load_experiment("game-circle-100", [f"network.mode={mode}"]), seed=4, num_agents=60
    )
    for _ in range(400):
        game.step()
    assert game.reproductions > 0
    genomes = [game.genome(slot) for slot in range(game.num_agents)]
    fresh = PopulationNetwork.from_genomes(genomes, dtype=game.brains.dtype)
    observations = game.world.observe()
    if mode == "recurrent":  # the game's brains carry state; compare from zero state
        game.brains.reset_all()
    assert np.array_equal(
        game.brains.activate(observations).view(np.uint8),
        fresh.activate(observations).view(np.uint8),
    )
