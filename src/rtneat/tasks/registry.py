"""The task types scored in Python, by the factory that builds each one's task from the config
and a seed sequence of its own (the run's fourth stream, `SeedSequence(seed).spawn(4)[3]`).

In a module of its own so the tasks point one way: `tasks.gym`'s task is a `tasks.python.Task`,
and this registry names both.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from rtneat.config import Config
from rtneat.tasks.gym_steady import GymTask
from rtneat.tasks.python import SteadyTask, function_task


def gymnasium_task(config: Config, seeds: np.random.SeedSequence) -> SteadyTask:
    """`[task] type = "gymnasium"`: episodes of the env `task.env_id` (`tasks.gym` imports
    Gymnasium only when an env is made)."""
    return GymTask(config, seeds)


STEADY_TASKS: dict[str, Callable[[Config, np.random.SeedSequence], SteadyTask]] = {
    "python": function_task,
    "gymnasium": gymnasium_task,
}
