"""Fitness functions the Python-task tests name as `fitness_examples:NAME` (tests/ is on the path:
pytest puts it there, and the CLI tests set PYTHONPATH)."""

from __future__ import annotations

import math
import os
import signal
from typing import Any

import numpy as np

from rtneat.tasks.python import Task
from rtneat.tasks.truth_table import parity_one_hot

_rows, _expected = parity_one_hot(3)
XOR3_INPUTS = np.array(_rows)
XOR3_EXPECTED = [e[0] for e in _expected]


def xor3(network: Any) -> float:
    """Eq. 13 on 3-input XOR, summed in the truth-table scorer's order (row by row, libm exp,
    one division): the same bits as `[task] type = "truth_table"`."""
    outputs = network.activate(XOR3_INPUTS)
    total = 0.0
    for r, want in enumerate(XOR3_EXPECTED):
        d = want - outputs[r, 0]
        total += math.exp(-(d * d))
    return total / len(XOR3_EXPECTED)


def xor3_shifted(network: Any) -> float:
    """`xor3` minus 0.5: a natural score that can be negative (task.fitness_offset = 0.5)."""
    return xor3(network) - 0.5


def xor3_minus_one(network: Any) -> float:
    """`xor3` − 1: negative for every imperfect network."""
    return xor3(network) - 1.0


calls = 0


def misbehaving(network: Any) -> Any:
    """`xor3`, until call number $RTNEAT_TEST_AT, which does what $RTNEAT_TEST_DO says: raise,
    nan, negative, text, sigint (Ctrl-C from the terminal) or interrupt (KeyboardInterrupt
    raised by the fitness itself)."""
    global calls
    calls += 1
    if calls != int(os.environ.get("RTNEAT_TEST_AT", "0")):
        return xor3(network)
    action = os.environ.get("RTNEAT_TEST_DO", "")
    if action == "raise":
        raise ZeroDivisionError("the user's bug")
    if action == "nan":
        return math.nan
    if action == "negative":
        return -0.25
    if action == "text":
        return "high"
    if action == "sigint":
        os.kill(os.getpid(), signal.SIGINT)
        return xor3(network)
    if action == "interrupt":
        raise KeyboardInterrupt
    return xor3(network)


class ReachesNinety(Task):
    """A task object: solved once any child scores ≥ 0.9, counting its evaluations in its
    checkpointed state and its summary."""

    name = "stop-at-0.9"

    def __init__(self) -> None:
        super().__init__(3, 1)
        self.evaluations = 0
        self.reached = False

    def evaluate(self, network: Any) -> float:
        self.evaluations += 1
        value = xor3(network)
        self.reached = self.reached or value >= 0.9
        return value

    def solved(self) -> bool:
        return self.reached

    def state(self) -> dict[str, Any]:
        return {"evaluations": self.evaluations, "reached": self.reached}

    def load_state(self, data: dict[str, Any]) -> None:
        self.evaluations = int(data["evaluations"])
        self.reached = bool(data["reached"])

    def summary(self) -> dict[str, Any]:
        return {"evaluations": self.evaluations}
