"""The shipped experiments: TOML files inside the package, found by name."""

from __future__ import annotations

from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

from rtneat.config import Config, load_config, read_toml
from rtneat.errors import ConfigError


def configs_dir() -> Path:
    return Path(str(resources.files("rtneat.experiments") / "configs"))


def shipped() -> dict[str, Path]:
    return {p.stem: p for p in sorted(configs_dir().glob("*.toml"), key=lambda p: p.stem)}


def descriptions() -> dict[str, str]:
    return {
        name: str(read_toml(path).get("experiment", {}).get("description", ""))
        for name, path in shipped().items()
    }


def resolve(name_or_file: str) -> Path:
    """A path to an experiment file: an existing file, or the name of a shipped experiment."""
    candidate = Path(name_or_file)
    if candidate.suffix == ".toml" or candidate.exists():
        if not candidate.is_file():
            raise ConfigError(f"{name_or_file}: no such experiment file")
        return candidate
    known = shipped()
    if name_or_file not in known:
        raise ConfigError(
            f"experiment {name_or_file!r} is not shipped and is not a file "
            f"(shipped: {', '.join(known)}; see `rtneat list`)"
        )
    return known[name_or_file]


def load_experiment(
    name_or_file: str, overrides: list[str] | None = None, values: Mapping[str, Any] | None = None
) -> Config:
    """Load a shipped experiment or a user's file; its name defaults to the file's stem.
    `overrides` are `--set` texts, `values` Python values by "section.key"."""
    path = resolve(name_or_file)
    config = load_config(path, overrides, values)
    if config.experiment.name == "custom":
        config = config.replace(
            experiment=type(config.experiment)(path.stem, config.experiment.description)
        )
    return config
