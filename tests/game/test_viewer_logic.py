"""The viewer's window-free logic: the fixed-timestep accumulator and the speed steps."""

from __future__ import annotations

import pytest

viewer = pytest.importorskip("rtneat.game.viewer", reason="arcade is not installed")


def test_one_frame_at_60_fps_runs_one_tick_at_speed_one() -> None:
    assert viewer.ticks_due(0.0, 1 / 60, 1.0, 1 / 60) == (1, 0.0)


def test_slow_frames_carry_the_remainder_and_speed_multiplies_ticks() -> None:
    count, carry = viewer.ticks_due(0.0, 0.01, 1.0, 1 / 60)
    assert count == 0 and carry == pytest.approx(0.01)
    count, carry = viewer.ticks_due(carry, 0.01, 1.0, 1 / 60)
    assert count == 1 and carry == pytest.approx(0.02 - 1 / 60)
    assert viewer.ticks_due(0.0, 1 / 30, 4.0, 1 / 60)[0] == 8


def test_a_long_stall_is_capped_instead_of_spiralling() -> None:
    assert viewer.ticks_due(0.0, 10.0, 1.0, 1 / 60, cap=64) == (64, 0.0)


def test_speed_steps_up_and_down_within_bounds() -> None:
    assert viewer._next_speed(1.0, +1) == 2.0
    assert viewer._next_speed(1.0, -1) == 0.5
    assert viewer._next_speed(viewer.SPEEDS[-1], +1) == viewer.SPEEDS[-1]
    assert viewer._next_speed(viewer.SPEEDS[0], -1) == viewer.SPEEDS[0]
