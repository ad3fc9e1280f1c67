"""The README documents what the code has: every config key, every command, every experiment."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from rtneat.cli import app
from rtneat.config import section_types
from rtneat.experiments.registry import shipped

README = Path(__file__).parents[1] / "README.md"


@pytest.fixture(scope="module")
def readme() -> str:
    if not README.exists():
        pytest.skip("README.md is not beside the tests (installed package)")
    return README.read_text()


def test_every_config_section_and_key_is_in_the_readme(readme):
    for name, cls in section_types().items():
        assert f"`[{name}]`" in readme, name
        for f in dataclasses.fields(cls):
            assert f"`{f.name}`" in readme, f"{name}.{f.name}"


def test_every_command_is_in_the_readme(readme):
    for command in app.registered_commands:
        name = command.name or command.callback.__name__
        assert f"rtneat {name}" in readme, name


def test_every_shipped_experiment_is_in_the_readme(readme):
    for name in shipped():
        assert f"`{name}`" in readme, name
