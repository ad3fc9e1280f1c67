"""`rtneat.Population`: real-time rtNEAT for a world of one's own (tasks/realtime.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rtneat
from rtneat.errors import CheckpointError, ConfigError, FitnessError
from rtneat.io.jsonio import genome_to_dict, save_checkpoint
from rtneat.tasks.realtime import Replacement, replacement_rate

M = 10  # minimum lifetime, in ticks


def config(**more: object) -> rtneat.Config:
    return rtneat.load_config(
        "xor3",
        {
            "task.type": "python",
            "run.stop_fitness": 1.0,
            "task.inputs": 2,
            "task.outputs": 1,
            "population.size": 20,
            "population.min_lifetime": float(M),
            **more,
        },
    )


class World:
    """Each agent's fitness is the mean of exp(−(action − 0.8)²) over its life; observations
    depend on the tick only, so two runs fed the same brains see the same world."""

    def __init__(self, size: int) -> None:
        self.total = np.zeros(size)
        self.age = np.zeros(size)
        self.tick = 0

    def observe(self) -> np.ndarray:
        phase = self.tick + np.arange(self.total.shape[0])
        return np.stack([np.sin(phase), np.cos(0.3 * phase)], axis=1)

    def step(self, actions: np.ndarray) -> np.ndarray:
        self.tick += 1
        self.total += np.exp(-((actions[:, 0] - 0.8) ** 2))
        self.age += 1
        return self.total / self.age

    def restart(self, slot: int) -> None:
        self.total[slot] = self.age[slot] = 0.0


def live(population: rtneat.Population, world: World, ticks: int) -> list[list[Replacement]]:
    """`ticks` ticks of the world with `population`'s brains; the replacements of each."""
    changes = []
    for _ in range(ticks):
        population.fitness[:] = world.step(population.activate(world.observe()))
        tick = population.tick()
        for change in tick:
            world.restart(change.slot)
        changes.append(tick)
    return changes


def test_replacements_follow_eq11_from_the_minimum_lifetime_on() -> None:
    population = rtneat.Population(config(), seed=1)
    assert (population.size, population.inputs, population.outputs) == (20, 2, 1)
    rate = replacement_rate(20, 0.25, M)  # |P|·I/m = 0.5 a tick: one every n = 2 ticks
    changes = live(population, World(20), 60)
    for tick, replaced in enumerate(changes, start=1):
        due = math.floor(tick * rate) - math.floor((tick - 1) * rate) if tick >= M else 0
        assert len(replaced) == due, f"tick {tick}"
        assert all(r.reason == "replaced" for r in replaced)
    assert population.reproductions == math.floor(60 * rate) - math.floor((M - 1) * rate)
    for change in changes[-1]:
        assert population.core.agents.age[change.slot] == 0
        assert population.fitness[change.slot] == 0.0


def test_the_schedule_runs_inside_tick_and_restarts_what_it_mutated() -> None:
    """Each changed brain is swapped in, and its age and fitness restart: the caller only
    restarts its world's part."""
    settings = {"schedule.kind": "explore", "schedule.explore_fraction": 0.2}
    population = rtneat.Population(config(**settings), seed=2)
    world = World(20)
    mutated = 0
    for _ in range(80):
        (changes,) = live(population, world, 1)
        x = world.observe()
        brains = population.activate(x)
        for change in (c for c in changes if c.reason == "schedule"):
            mutated += 1
            assert population.core.agents.age[change.slot] == 0
            assert population.fitness[change.slot] == 0.0
            network = population.genome(change.slot).network()
            np.testing.assert_allclose(brains[change.slot], network.activate(x[change.slot]),
                                       atol=1e-12)  # fmt: skip
    assert mutated > 0 and population.schedule_mutations == mutated


def acting(population: rtneat.Population, world: World, ticks: int) -> tuple[list, list]:
    """`live`, also keeping every tick's actions."""
    changes, actions = [], []
    for _ in range(ticks):
        acts = population.activate(world.observe())
        actions.append(acts)
        population.fitness[:] = world.step(acts)
        changes.append(population.tick())
        for change in changes[-1]:
            world.restart(change.slot)
    return changes, actions


@pytest.mark.parametrize("mode", ["feedforward", "recurrent"])
def test_a_saved_population_continues_bit_for_bit(tmp_path, mode) -> None:
    """N ticks, save, load, M more: the same replacements, actions, fitness, genomes and saved
    state as N + M ticks straight; a recurrent brain's next step reads its last one, so its
    cells are saved too."""
    settings = {"schedule.kind": "explore", "network.mode": mode}
    straight = rtneat.Population(config(**settings), seed=3)
    world = World(20)
    expected, expected_actions = acting(straight, world, 90)

    first = rtneat.Population(config(**settings), seed=3)
    other = World(20)
    got, actions = acting(first, other, 40)
    first.save(tmp_path / "population.json")
    resumed = rtneat.Population.load(tmp_path / "population.json")
    assert resumed.state() == first.state()
    more, more_actions = acting(resumed, other, 50)
    got += more
    actions += more_actions

    assert got == expected
    for tick, (a, b) in enumerate(zip(actions, expected_actions, strict=True)):
        np.testing.assert_array_equal(a, b, err_msg=f"tick {tick}")
    np.testing.assert_array_equal(resumed.fitness, straight.fitness)
    np.testing.assert_array_equal(resumed.core.agents.fitness, straight.core.agents.fitness)
    np.testing.assert_array_equal(resumed.core.agents.age, straight.core.agents.age)
    for slot in range(20):
        assert genome_to_dict(resumed.genome(slot)) == genome_to_dict(straight.genome(slot))
    assert genome_to_dict(resumed.best()) == genome_to_dict(straight.best())
    assert resumed.state() == straight.state()
    if mode == "recurrent":  # the saved cells matter: zeroed, the brains act otherwise
        x = world.observe()
        fresh = rtneat.Population.load(tmp_path / "population.json")
        fresh.brains.reset_all()
        assert not np.array_equal(
            fresh.activate(x), rtneat.Population.load(tmp_path / "population.json").activate(x)
        )


def test_a_population_making_several_replacements_a_tick_loads_what_it_saved(tmp_path) -> None:
    """m < |P|·I (eq. 11's n < 1): 2.5 replacements a tick, saved and loaded, then bit for bit."""
    settings = {"population.min_lifetime": 2.0}
    assert replacement_rate(20, 0.25, 2) == 2.5
    straight = rtneat.Population(config(**settings), seed=5)
    expected, _ = acting(straight, World(20), 30)
    first = rtneat.Population(config(**settings), seed=5)
    world = World(20)
    got, _ = acting(first, world, 12)
    assert first.reproductions > first.ticks  # several a tick
    first.save(tmp_path / "population.json")
    resumed = rtneat.Population.load(tmp_path / "population.json")
    more, _ = acting(resumed, world, 18)
    assert got + more == expected
    assert resumed.state() == straight.state()
    too_many = first.state()
    too_many["population"]["reproductions"] = math.floor(first.ticks * 2.5) + 1
    with pytest.raises(CheckpointError, match="replacements eq. 11 makes in the 12 ticks"):
        rtneat.Population.load(resealed(tmp_path, too_many, "too_many.json"))


def resealed(tmp_path, state: dict, name: str) -> object:
    """`state` saved as a well-formed file (its digest matching), to test what it holds."""
    path = tmp_path / name
    save_checkpoint(path, state)
    return path


def test_a_damaged_or_inconsistent_saved_population_is_refused_in_one_line(tmp_path) -> None:
    population = rtneat.Population(config(**{"network.mode": "recurrent"}), seed=5)
    live(population, World(20), 30)
    path = tmp_path / "population.json"
    population.save(path)
    text = path.read_text()
    (tmp_path / "cut.json").write_text(text[: len(text) // 2])
    (tmp_path / "edited.json").write_text(text.replace('"seed":5', '"seed":6'))
    state = population.state()
    cells = state["network_state"]
    wrong = {
        "fitness.json": {**state, "fitness": state["fitness"][:-1]},
        "cells.json": {**state, "network_state": cells[:-1]},
        "cell.json": {**state, "network_state": [cells[0][:1], *cells[1:]]},
        "missing.json": {k: v for k, v in state.items() if k != "network_state"},
        "dtype.json": {**state, "dtype": "int8"},
        "inputs.json": {**state, "inputs": 1},
        "age.json": {**state, "population": {**state["population"], "age": [-1] * 20}},
        "backend.json": {**state, "network_backend": "numba"},
    }
    expected = {
        "cut.json": "corrupt or truncated JSON",
        "edited.json": "does not match its digest",
        "fitness.json": "fitness: 19 values, but population.size is 20",
        "cells.json": "network_state: 19 brains, but population.size is 20",
        "cell.json": "slot 0: a recurrent state of shape",
        "missing.json": "missing field 'network_state'",
        "dtype.json": "dtype: 'int8' is not float64 or float32",
        "inputs.json": "genomes of 2 inputs and 1 outputs, saved as 1 and 1",
        "age.json": r"population.age\[0\]: -1 is not an integer",
        "backend.json": "cells are in the order of an older rtneat",
    }
    for name, data in wrong.items():
        resealed(tmp_path, data, name)
    for name, message in expected.items():
        with pytest.raises(CheckpointError, match=message) as caught:
            rtneat.Population.load(tmp_path / name)
        assert "\n" not in str(caught.value) and name in str(caught.value)
    with pytest.raises(CheckpointError, match="not a saved Population"):
        rtneat.Population.from_state([1, 2])  # type: ignore[arg-type]


def test_bad_fitness_is_refused_naming_the_slot_and_a_transform_applies() -> None:
    population = rtneat.Population(config(), seed=4)
    population.fitness[:] = 0.5
    population.fitness[7] = np.nan
    with pytest.raises(FitnessError, match="slot 7: fitness nan is not a finite number"):
        population.tick()
    shifted = rtneat.Population(
        config(**{"task.fitness_transform": "offset", "task.fitness_offset": 2.0}), seed=4
    )
    shifted.fitness[:] = -1.5
    shifted.tick()
    np.testing.assert_array_equal(shifted.core.agents.fitness, np.full(20, 0.5))


def test_what_is_not_a_world_of_ones_own_is_refused(tmp_path) -> None:
    with pytest.raises(ConfigError, match="task.type: 'game'"):
        rtneat.Population(rtneat.load_config("game-circle-100"))
    with pytest.raises(ConfigError, match="task.type: 'vector_agents'"):
        rtneat.Population(rtneat.load_config("vector-agents"))
    population = rtneat.Population(config(), seed=0)
    with pytest.raises(ValueError, match=r"shape \(20, 2\)"):
        population.activate(np.zeros((20, 3)))
    run = rtneat.run(
        rtneat.load_config("xor2-empty", {"run.reproductions": 20}), out=tmp_path / "r"
    )
    assert run.out_dir is not None
    with pytest.raises(CheckpointError, match="not a saved Population"):
        rtneat.Population.load(tmp_path / "r" / "checkpoint.json")


def test_the_genomes_it_hands_out_are_rtneat_genomes_with_their_conveniences(tmp_path) -> None:
    """`rtneat.Genome` (io.jsonio) is the genome layer's edge form with its file and network;
    a Population's genomes, their copies and loaded files are all one."""
    population = rtneat.Population(config(), seed=0)
    live(population, World(20), 5)
    genome = population.best()
    assert type(genome) is rtneat.Genome and type(genome.copy()) is rtneat.Genome
    genome.save(tmp_path / "best.json")
    loaded = rtneat.Genome.load(tmp_path / "best.json")
    assert type(loaded) is rtneat.Genome
    assert genome_to_dict(loaded) == genome_to_dict(genome)
    x = np.array([[0.5, -0.25], [1.0, 0.0]])
    np.testing.assert_array_equal(loaded.network().activate(x), genome.network().activate(x))


def test_a_gymnasium_config_without_a_shape_is_refused_not_evolved_as_1_by_1() -> None:
    gym = rtneat.load_config("gym-cartpole")
    with pytest.raises(ConfigError, match="the env's spaces give the networks' shape"):
        rtneat.Population(gym)
    population = rtneat.Population(gym, inputs=4, outputs=1)
    assert (population.inputs, population.outputs) == (4, 1)
    with pytest.raises(ConfigError, match=r"inputs: 0 is not a count"):
        rtneat.Population(config(), inputs=0)
    with pytest.raises(ConfigError, match="rtneat.run"):
        rtneat.evolve(gym, lambda network: 1.0, progress=False)
