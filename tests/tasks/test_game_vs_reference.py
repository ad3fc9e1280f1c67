"""The game on the core (`rtneat.tasks.game.EvolvingGame`) is the dict-based reference game
(`reference.game.EvolvingGame`) tick by tick: the same slots replaced, the bodies in the same
places, and in the end the same genomes, with and without a mutation schedule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from reference.game import EvolvingGame as ReferenceGame
from rtneat.experiments.registry import load_experiment
from rtneat.io.jsonio import genome_to_dict
from rtneat.tasks.game import EvolvingGame, min_lifetime_ticks
from rtneat.tasks.realtime import replacement_rate

TICKS = 700  # nobody may be replaced before 180 ticks (3.0 s)


@pytest.mark.parametrize(
    ("experiment", "agents"),
    [("game-circle-100", 100), ("game-combined-2", 60), ("game-eda-2", 60)],
)
def test_the_game_on_the_core_is_the_reference_game_tick_by_tick(experiment, agents) -> None:
    config = load_experiment(experiment)
    game = EvolvingGame(config, seed=2, num_agents=agents)
    reference = ReferenceGame(config, seed=2, num_agents=agents)
    assert min_lifetime_ticks(config) == 180
    replaced = 0
    for tick in range(1, TICKS + 1):
        slots = game.step()
        assert slots == [r.slot for r in reference.step()], f"tick {tick}"
        np.testing.assert_array_equal(game.world.positions, reference.world.positions)
        replaced += len(slots)
    # Every replacement eq. 11 makes due from tick 180 on happens: 44 at 60 agents, 73 at 100.
    rate = replacement_rate(agents, config.population.ineligible_fraction, 180)
    due = math.floor(TICKS * rate) - math.floor(179 * rate)
    assert replaced == game.reproductions == reference.loop.reproductions == due
    assert game.species == len(reference.loop.speciation.species)
    assert game.schedule_mutations == reference.schedule_mutations
    if config.schedule.kind != "none":
        assert game.schedule_mutations > 0
    np.testing.assert_array_equal(game.core.agents.age, reference.loop.age)
    np.testing.assert_array_equal(game.core.agents.fitness, reference.loop.fitness)
    for slot in range(agents):
        assert game.genome(slot) == reference.loop.genomes[slot]
        assert genome_to_dict(game.genome(slot)) == genome_to_dict(reference.loop.genomes[slot])
