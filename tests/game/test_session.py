"""The session protocol the viewer drives, and the random-brain session used to develop it."""

from __future__ import annotations

import numpy as np

from rtneat.config import GameConfig
from rtneat.game.session import (
    GameSession,
    RandomBrainSession,
    evaluate_per_agent,
    evaluate_shared,
    random_game_networks,
)


def test_random_brain_session_is_a_game_session_and_replays_on_restart() -> None:
    session = RandomBrainSession(40, seed=3, swap_every=10)
    assert isinstance(session, GameSession)
    for _ in range(60):
        session.step()
    stats = session.stats()
    assert stats.tick == 60 and stats.reproductions == 6
    assert stats.simulated_time == 1.0
    after = session.world.positions.copy()
    session.restart()
    assert session.world.tick == 0
    for _ in range(60):
        session.step()
    np.testing.assert_array_equal(session.world.positions, after)


def test_shared_and_per_agent_evaluation_agree() -> None:
    rng = np.random.default_rng(0)
    networks = random_game_networks(3, rng)
    brain_of = rng.integers(3, size=10)
    obs = rng.uniform(-1, 1, (10, 2))
    per_agent = [networks[b] for b in brain_of]
    np.testing.assert_allclose(
        evaluate_shared(networks, brain_of, obs), evaluate_per_agent(per_agent, obs)
    )


def test_random_brains_can_move_in_every_direction() -> None:
    game = GameConfig(spawn_x=400.0, spawn_y=300.0)
    session = RandomBrainSession(300, seed=1, num_brains=16, game=game)
    session.step()
    v = session.world.velocities
    assert (v < 0).any(axis=0).all() and (v > 0).any(axis=0).all()
