"""`rtneat.jit.Compiled`: a compiled function typed once, safe when its arguments' types change."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rtneat.jit import Compiled, argument_kind, jit


class Pair(NamedTuple):
    a: np.ndarray
    b: np.ndarray


@jit
def pair_total(pair: Pair) -> float:
    return pair.a.sum() + pair.b.sum()


def test_a_compiled_entry_follows_its_arguments_when_their_types_change() -> None:
    """Typed once, an entry point would read an int64 array as float64, a 2-D or strided one
    as the first rows, and crash on another type: a change of type goes through the
    dispatcher again."""
    call = Compiled(pair_total)
    assert call(Pair(np.zeros(3), np.ones(2))) == 2.0
    for pair in (
        Pair(np.arange(3, dtype=np.int64), np.ones(2)),
        Pair(np.ones((3, 2)), np.ones(2)),
        Pair(np.ones(6)[::2], np.ones(2)),
        Pair(np.zeros(3), np.ones(2, dtype=np.float32)),
    ):
        assert call(pair) == pair.a.sum() + pair.b.sum()
    same = Pair(np.full(3, 2.0), np.ones(2))
    assert call(same) == call(same) == 8.0
    assert argument_kind(same) == argument_kind(Pair(np.zeros(3), np.zeros(2)))
    assert argument_kind(same) != argument_kind(Pair(np.zeros(3), np.zeros((1, 2))))
    assert argument_kind(np.zeros(4)[1:]) == argument_kind(np.zeros(3))  # a view: same type
    frozen = np.zeros(3)
    frozen.setflags(write=False)
    assert argument_kind(frozen) != argument_kind(np.zeros(3))
    assert argument_kind(np.zeros((2, 3)).T) != argument_kind(np.zeros((3, 2)))
