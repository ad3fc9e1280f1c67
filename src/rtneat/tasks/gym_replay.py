"""A genome playing one seeded episode of a Gymnasium env, rendered to a GIF through the env's
`rgb_array` mode (`rtneat play`): what a run learned, to look at."""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rtneat.errors import EnvSpaceError, UnknownEnvError
from rtneat.io.jsonio import Genome, atomic_path
from rtneat.network.network import Network
from rtneat.tasks.gym import action_map, make_env

MAX_FRAMES = 2_000  # frames kept in the GIF (every `every`-th step)


@dataclass(frozen=True)
class Episode:
    """What one replayed episode gave: its return, its steps and the frames written."""

    episode_return: float
    steps: int
    frames: int


def _activation(genome: Genome) -> str:
    outputs = {genome.nodes[i].activation for i in genome.output_ids}
    return outputs.pop() if len(outputs) == 1 else "identity"


def play_to_gif(genome: Genome, env_id: str, gif: Path, *, seed: int = 0, every: int = 2,
                env_kwargs: Mapping[str, Any] | None = None, fps: int = 30) -> Episode:  # fmt: skip
    """Play one episode from `reset(seed=seed)` with the genome's network, keeping every
    `every`-th rendered frame (at most `MAX_FRAMES`), and write them to `gif`."""
    from PIL import Image

    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # pygame draws off screen: no display,
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")  # and no sound device, asked for
    try:
        env = make_env(env_id, {**dict(env_kwargs or {}), "render_mode": "rgb_array"})
    except UnknownEnvError as exc:
        if "render_mode" in str(exc):
            raise UnknownEnvError(f"--env: {env_id!r} renders no rgb_array frames") from None
        raise
    try:
        actions = action_map(env.observation_space, env.action_space, _activation(genome), env_id)
        if (actions.inputs, actions.outputs) != (len(genome.input_ids), len(genome.output_ids)):
            raise EnvSpaceError(
                f"--env: {env_id} takes {actions.inputs} inputs and {actions.outputs} outputs; "
                f"the genome has {len(genome.input_ids)} and {len(genome.output_ids)}"
            )
        network = Network.from_genome(genome)
        observation, _ = env.reset(seed=seed)
        frames: list[Any] = []
        total, steps, done = 0.0, 0, False
        while not done:
            if steps % every == 0 and len(frames) < MAX_FRAMES:
                frames.append(Image.fromarray(np.asarray(env.render(), dtype=np.uint8)))
            row = actions.observe(np.ravel(observation)[np.newaxis])
            action = actions.act(network.activate(row))[0]
            observation, reward, terminated, truncated, _ = env.step(
                int(action) if actions.discrete else action
            )
            total += float(reward)
            steps += 1
            done = terminated or truncated
        frames.append(Image.fromarray(np.asarray(env.render(), dtype=np.uint8)))
    finally:
        env.close()
    first, *rest = [f.convert("P", palette=Image.Palette.ADAPTIVE) for f in frames]
    with atomic_path(gif) as tmp:
        first.save(tmp, format="GIF", save_all=True, append_images=rest, loop=0,
                   duration=max(20, round(1000 * every / fps)))  # fmt: skip
    return Episode(total, steps, len(frames))
