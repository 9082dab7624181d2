"""The steady gait's speed: the walk's start and stop left out, its sway cancelled."""

import numpy as np
import pytest

from ezr.sim.speed import steady_speed

DT = 0.001


def _walk(steps: int, v: float, sway: float = 0.02):
    """A CoM at speed ``v`` with a lateral sway of one period per two steps (0.6 s each)."""
    cycle = 0.6
    t = np.arange(0, steps * cycle + 1.0, DT)
    com = np.zeros((t.size, 3))
    com[:, 0] = v * t
    com[:, 1] = sway * np.sin(np.pi * t / cycle)
    starts = [0.5 + k * cycle for k in range(steps)]
    return t, com, starts


def test_a_steady_walk_measures_its_speed_whatever_its_sway():
    t, com, starts = _walk(10, 0.13)
    assert steady_speed(t, com, com, starts) == pytest.approx(0.13, rel=1e-9)


def test_the_start_and_stop_do_not_count():
    t, com, starts = _walk(10, 0.13)
    slow = com.copy()
    slow[t < starts[2], 0] *= 0.1  # a slow start and an end at rest outside the window
    slow[t > starts[-2], 0] = slow[np.searchsorted(t, starts[-2]), 0]
    assert steady_speed(t, slow, com, starts) == pytest.approx(0.13, rel=1e-3)


def test_too_few_steps_or_a_fall_in_the_window_give_none():
    t, com, starts = _walk(4, 0.13)
    assert steady_speed(t, com, com, starts) is None
    t, com, starts = _walk(10, 0.13)
    assert steady_speed(t, com, com, starts, fall_time=starts[5]) is None
    assert steady_speed(t, com, com, starts, fall_time=starts[-1]) is not None
