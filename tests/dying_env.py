"""A Gymnasium env for the worker tests: CartPole, except that in a worker process whose
marker file does not exist yet it creates it and kills its own process at the first step (a
worker that dies mid-batch, once)."""

from __future__ import annotations

import multiprocessing
import os
from pathlib import Path
from typing import Any

import gymnasium as gym
from gymnasium.envs.classic_control.cartpole import CartPoleEnv


class DyingCartPole(CartPoleEnv):
    def __init__(self, marker: str = "", **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.marker = Path(marker) if marker else None

    def step(self, action: Any) -> Any:
        in_worker = multiprocessing.parent_process() is not None
        if in_worker and self.marker is not None and not self.marker.exists():
            self.marker.write_text(str(os.getpid()))
            os._exit(1)
        return super().step(action)


gym.register("DyingCartPole-v1", entry_point=DyingCartPole, max_episode_steps=500,
             reward_threshold=475.0)  # fmt: skip
