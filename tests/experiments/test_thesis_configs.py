"""The thesis's experiments are fixed by their TOML files, whatever rtneat's own defaults are:
each states every key of the sections a default could move, and its config hash is pinned (the
hashes of docs/results/xor3/report.md among them). rtneat's own experiments are named apart."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

from rtneat.config import (
    ADDED_KEYS,
    ADDED_SECTIONS,
    config_from_dict,
    section_types,
    with_added_keys,
)
from rtneat.experiments.registry import load_experiment, shipped

ROOT = Path(__file__).resolve().parents[2]

# rtneat's own experiments, on its tuned defaults; every other shipped experiment is the thesis's.
# rtneat's own experiments on its defaults (each states only its task, budget and the network's
# output activation where the action needs one).
OWN = {"xor2-tuned", "xor3-tuned", "gym-cartpole", "gym-lunarlander", "gym-lunarlander-continuous",
       "gym-pendulum", "gym-bipedalwalker"}  # fmt: skip
# rtneat's experiments whose figures (README Results) were measured with the settings they state:
# they state every key of the sections they use, so no default moves them.
MEASURED = {"gym-cartpole-realtime"}
MEASURED_SECTIONS = ("population", "speciation", "mutation", "network")

# The sections whose defaults are rtneat's own, so a thesis TOML states each of their keys.
STATED = ("population", "speciation", "mutation", "explore_mutation", "exploit_mutation", "network")

# Each thesis experiment's config hash, as it was before rtneat had defaults of its own.
PINNED = {
    "game-circle-100": "5d95496fb41b8f46",
    "game-circle-20": "520acdd51ed5cf0c",
    "game-circle-60": "6974190d82e0e160",
    "game-combined-1": "00009f2b4b076ab6",
    "game-combined-2": "2e985a2f7c7c9487",
    "game-combined-2-unprotected": "ab89e601696d689b",
    "game-combined-3": "21aeed372e2fabda",
    "game-eda-1": "79a8355d66cedb81",
    "game-eda-2": "4291912aa592519f",
    "game-eda-3": "25270779b479243a",
    "game-rectangle": "814e8ea3b477b648",
    "vector-agents": "8fb801a4766f6d12",
    "xor2-connected": "14dafeb7e51c436a",
    "xor2-empty": "c700757944599f87",
    "xor3": "8ae3e9c4ac75f0b2",
    "xor3-combined-1": "2d121b8d4741fc35",
    "xor3-combined-2": "85b3ed563e798849",
    "xor3-combined-3": "d4e1223da2f25ba6",
    "xor3-eda-0-10": "15f30fbecc1e4046",
    "xor3-eda-10-30": "07ab828f8a74a5ba",
    "xor3-eda-20-60": "958965b23339c456",
    # Readings of §4.4 (issue 14, item 5): the EDA ones gated per agent by table 3's 0.05.
    "xor3-eda-gated-0-10": "a52426b689784171",
    "xor3-eda-gated-10-30": "b2d2dd3af79be382",
    "xor3-eda-gated-20-60": "b61ffc8658458d1e",
    "xor3-exploit-0-10": "2486a59055cfb26d",
    "xor3-exploit-10-30": "b5c6ddfaedbf2ee9",
    "xor3-exploit-20-60": "408abbe30aa3b9ca",
    "xor3-explore-10": "0aadcfffee18e02c",
    "xor3-explore-20": "5075aa06507edc25",
    "xor3-explore-40": "238f8f27e0608a0f",
}


def test_every_shipped_experiment_is_the_thesiss_or_rtneats_own():
    assert set(shipped()) == set(PINNED) | OWN | MEASURED
    assert not set(PINNED) & OWN and not (set(PINNED) | OWN) & MEASURED


@pytest.mark.parametrize("name", sorted(PINNED))
def test_a_thesis_experiment_states_every_key_a_default_could_move(name):
    stated = tomllib.loads(shipped()[name].read_text(encoding="utf-8"))
    for section in STATED:
        fields = section_types()[section].__dataclass_fields__
        missing = [key for key in fields if key not in stated.get(section, {})]
        assert not missing, f"{name}: [{section}] does not state {missing}"


@pytest.mark.parametrize("name", sorted(PINNED))
def test_a_thesis_experiment_keeps_its_config_hash(name):
    assert load_experiment(name).digest() == PINNED[name]


def test_the_published_xor3_results_name_the_hashes_the_experiments_still_have():
    report = (ROOT / "docs/results/xor3/report.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| (xor3[a-z0-9-]*) +\| ([0-9a-f]{16}) \|", report, re.MULTILINE)
    thesis = [(name, digest) for name, digest in rows if name not in OWN]
    assert len(thesis) == 13
    for name, digest in thesis:
        assert load_experiment(name, ["run.reproductions=5000"]).digest() == digest, name


def test_a_key_added_later_is_left_out_of_the_hash_only_at_its_earlier_value():
    """So a config saved before the key existed hashes as it did, and resumes with its value."""
    thesis = load_experiment("xor3").to_dict()
    # The task's added keys belong to python tasks; an offset or scale needs its transform.
    python = {**thesis, "task": {**thesis["task"], "type": "python", "inputs": 3, "outputs": 1}}
    companions = {"fitness_offset": {"fitness_transform": "offset"},
                  "fitness_scale": {"fitness_transform": "softplus"}}  # fmt: skip
    # The Gymnasium task's keys, each moved to another value its type allows.
    gym = {"env_id": "CartPole-v1", "env_kwargs": {"continuous": True}, "mode": "realtime",
           "episodes": 2, "eval_episodes": 50, "solve_return": 100.0}  # fmt: skip
    for section, keys in ADDED_KEYS.items():
        base = python if section in ("task", "evaluation") else thesis  # (batches: python)
        for key, earlier in keys.items():
            other = gym[key] if section == "task" and key in gym else {
                "normal": "uniform", "one": "each", "": "module:f", "none": "softplus",
                "rtneat": "neat",
            }.get(earlier, earlier + 1 if type(earlier) is int else 0.5)  # fmt: skip
            changes = {key: other, **companions.get(key, {})}
            moved = config_from_dict({**base, section: {**base[section], **changes}})
            assert moved.digest() != config_from_dict(base).digest(), (section, key)
            saved_before = {**base, section: dict(base[section])}
            del saved_before[section][key]
            assert with_added_keys(saved_before) == base
    # A section added later ([neat]), absent from a config saved before it, hashes the same.
    absent = {name: values for name, values in thesis.items() if name not in ADDED_SECTIONS}
    assert config_from_dict(absent).digest() == config_from_dict(thesis).digest()


def test_configs_defaults_are_the_tuned_ones_published_in_docs_results_defaults():
    """`make defaults` reported on these values; a default changed without retuning fails here."""
    chosen = tomllib.loads((ROOT / "docs/results/defaults/chosen.toml").read_text("utf-8"))
    for section, values in chosen.items():
        defaults = section_types()[section]()
        for key, value in values.items():
            assert getattr(defaults, key) == value, f"{section}.{key}"


@pytest.mark.parametrize("name", sorted(OWN))
def test_rtneats_own_experiments_state_only_their_task_budget_start_and_size(name):
    stated = tomllib.loads(shipped()[name].read_text(encoding="utf-8"))
    assert {"experiment", "run", "task"} <= set(stated) <= {"experiment", "run", "population",
                                                            "task", "network"}  # fmt: skip
    assert set(stated.get("population", {})) <= {"initial_connections", "size"}
    assert set(stated.get("network", {})) <= {"activation"}  # a Box action's output range


@pytest.mark.parametrize("name", sorted(MEASURED))
def test_a_measured_experiment_states_every_key_of_the_sections_it_uses(name):
    stated = tomllib.loads(shipped()[name].read_text(encoding="utf-8"))
    assert stated.get("schedule", {}).get("kind", "none") == "none"  # no schedule sections used
    for section in MEASURED_SECTIONS:
        fields = section_types()[section].__dataclass_fields__
        missing = [key for key in fields if key not in stated.get(section, {})]
        assert not missing, f"{name}: [{section}] does not state {missing}"
