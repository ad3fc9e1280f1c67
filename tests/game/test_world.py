"""The headless game world (thesis §4.3, §5.2, eq. 14): bodies, walls, fitness, brain swap."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rtneat.config import GameConfig
from rtneat.errors import ConfigError
from rtneat.game import Circle, RectangleFrame, World, check_world, fraction_inside
from rtneat.game.objectives import eq14_fitness


def make_world(n: int = 50, **kwargs: object) -> World:
    world = World(n, **kwargs)  # type: ignore[arg-type]
    world.reset(seed=7)
    return world


def test_agents_spawn_in_a_cluster_at_the_bottom_left() -> None:
    world = make_world(500, spawn_centre=(50.0, 50.0), spawn_radius=40.0)
    distance = np.linalg.norm(world.positions - [50.0, 50.0], axis=1)
    assert distance.max() <= 40.0 + 1e-9
    assert distance.mean() > 15.0  # spread over the disc, not piled on its centre
    assert world.tick == 0 and not world.ages.any()


def test_observations_are_positions_mapped_to_minus_one_one() -> None:
    world = make_world(3)
    world.positions[:] = [[0.0, 0.0], [400.0, 300.0], [800.0, 600.0]]
    np.testing.assert_allclose(world.observe(), [[-1, -1], [0, 0], [1, 1]])


def test_velocity_is_tanh_of_the_action_times_max_speed() -> None:
    world = make_world(2, max_speed=120.0)
    world.positions[:] = [[400.0, 300.0], [400.0, 300.0]]
    world.step(np.array([[0.5, -2.0], [0.0, 30.0]]))
    expected = np.tanh([[0.5, -2.0], [0.0, 30.0]]) * 120.0
    np.testing.assert_allclose(world.velocities, expected)
    np.testing.assert_allclose(world.positions, [400.0, 300.0] + expected / 60.0)


def test_bodies_clamp_at_walls_and_slide_along_them() -> None:
    world = make_world(1, max_speed=600.0)
    world.positions[:] = [[2.0, 300.0]]
    world.step(np.array([[-50.0, 50.0]]))  # hard left and up: the left wall stops only x
    assert world.positions[0, 0] == 0.0
    assert world.positions[0, 1] == pytest.approx(310.0)
    assert world.velocities[0, 0] == 0.0 and world.velocities[0, 1] == pytest.approx(600.0)
    for _ in range(200):
        world.step(np.array([[50.0, 50.0]]))
    np.testing.assert_array_equal(world.positions[0], [800.0, 600.0])


def test_circle_fitness_is_eq14_with_d_measured_from_the_centre() -> None:
    circle = Circle((400.0, 300.0), 100.0)
    points = np.array([[400, 300], [499, 300], [400, 400], [600, 300], [400, 0]], dtype=float)
    np.testing.assert_allclose(circle.fitness(points), [100.0, 100.0, 100.0, 0.5, 100.0 / 300.0])
    np.testing.assert_array_equal(circle.inside(points), [True, True, True, False, False])


def test_eq14_radius_20_pays_five_just_outside() -> None:
    assert eq14_fitness(np.array([20.0, 20.0 + 1e-9, 40.0]), 20.0).tolist() == pytest.approx(
        [100.0, 5.0, 2.5]
    )


def test_frame_is_the_band_around_its_centre_line() -> None:
    frame = RectangleFrame((400.0, 300.0), 200.0, 100.0, 20.0)
    points = np.array(
        [
            [600.0, 300.0],  # on the right side of the centre line
            [400.0, 215.0],  # in the band, 15 above the bottom line
            [400.0, 300.0],  # the hollow middle: 100 from the nearest line
            [650.0, 300.0],  # outside, 50 from the right line
            [630.0, 430.0],  # off a corner: (30, 30) from the corner
        ]
    )
    np.testing.assert_allclose(
        frame.fitness(points), [100.0, 100.0, 1.0, 2.0, 100.0 / math.hypot(30.0, 30.0)]
    )
    np.testing.assert_array_equal(frame.inside(points), [True, True, False, False, False])


def test_lifetime_fitness_is_the_mean_of_instantaneous_fitness() -> None:
    world = make_world(1, objective=Circle((400.0, 300.0), 10.0), max_speed=60.0)
    world.positions[:] = [[400.0, 300.0]]
    rewards = [world.step(np.array([[30.0, 0.0]]))[1][0] for _ in range(40)]  # 1 px a tick east
    assert world.ages[0] == 40
    assert world.lifetime_fitness()[0] == pytest.approx(np.mean(rewards))
    assert rewards[0] == 100.0 and rewards[-1] == pytest.approx(100.0 / 40.0)


def test_respawn_brain_keeps_the_body_and_restarts_age_and_fitness() -> None:
    world = make_world(5)
    for _ in range(10):
        world.step(np.ones((5, 2)))
    before = world.positions.copy()
    world.respawn_brain(2)
    np.testing.assert_array_equal(world.positions, before)
    assert world.ages.tolist() == [10, 10, 0, 10, 10]
    assert world.lifetime_fitness()[2] == 0.0 and world.lifetime_fitness()[0] > 0.0
    world.step(np.ones((5, 2)))
    assert world.ages[2] == 1
    assert world.lifetime_fitness()[2] == pytest.approx(world.last_reward[2])
    with pytest.raises(IndexError):
        world.respawn_brain(5)


def test_same_seed_same_run_and_different_seed_different_spawn() -> None:
    def run(seed: int) -> np.ndarray:
        world = World(20)
        world.reset(seed=seed)
        actions = np.random.default_rng(seed).normal(size=(30, 20, 2))
        for a in actions:
            world.step(a)
        return world.positions.copy()

    np.testing.assert_array_equal(run(3), run(3))
    assert not np.array_equal(run(3), run(4))


def test_moving_the_objective_moves_the_fitness_landscape() -> None:
    world = make_world(1)
    world.positions[:] = [[100.0, 100.0]]
    assert not world.inside()[0]
    world.objective.move_to(110.0, 90.0)
    assert world.objective.centre == (110.0, 90.0)
    assert world.inside()[0] and world.fraction_inside() == 1.0
    assert world.step(np.zeros((1, 2)))[1][0] == 100.0


def test_fraction_inside_counts_agents_within_the_objective() -> None:
    circle = Circle((0.0, 0.0), 1.0)
    assert fraction_inside(circle, [[0, 0], [0.5, 0.5], [2, 0], [0, 3]]) == 0.5


def test_world_and_both_objectives_pass_check_world() -> None:
    check_world(World(64))
    check_world(World(64, objective=RectangleFrame((400.0, 300.0), 200.0, 120.0, 20.0)))
    check_world(World(16, dtype=np.float32))


def test_step_rejects_bad_actions_and_step_before_reset() -> None:
    with pytest.raises(RuntimeError, match="reset"):
        World(2).step(np.zeros((2, 2)))
    world = make_world(2)
    with pytest.raises(ValueError, match="shape"):
        world.step(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="agent 1"):
        world.step(np.array([[0.0, 0.0], [np.nan, 0.0]]))


def test_world_from_config_builds_the_configured_objective() -> None:
    world = World.from_config(GameConfig(objective="circle", radius=20.0), 10)
    assert isinstance(world.objective, Circle) and world.objective.radius == 20.0
    frame = World.from_config(GameConfig(objective="frame"), 10).objective
    assert isinstance(frame, RectangleFrame)
    with pytest.raises(ConfigError, match="game.centre_x"):
        World.from_config(GameConfig(centre_x=900.0), 10)
    with pytest.raises(ConfigError, match="game.frame_half_thickness"):
        World.from_config(GameConfig(objective="frame", frame_half_thickness=500.0), 10)
