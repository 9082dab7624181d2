"""The stabilizer's tables from the plan's inverse dynamics, made as the ticks come."""

from __future__ import annotations

import numpy as np
import pytest

from ezr import robots, walk
from ezr.control.feedforward import inverse_dynamics, servo_offsets
from ezr.control.plan_dynamics import PlanDynamics
from ezr.control.soft_servos import LoadSplit


@pytest.fixture(scope="module")
def mari3_ref():  # type: ignore[no-untyped-def]
    from ezr.sim.loop import _ClosedLoop

    config = robots.config("mari3").replace(gait={"steps": 3}, stabilizer={"type": "dcm"})
    models = walk.models("mari3")
    pattern = walk.plan(config, models).pattern
    return models.planning, _ClosedLoop(pattern, models.scene, None).reference


def _at_once(model, ref, k0, stop, old, ramp):  # type: ignore[no-untyped-def]
    """The rows as computed all at once: the whole stretch's dynamics, ramped from ``old``."""
    sites = robots.get_robot("mari3").sole_sites
    part = ref.rows(slice(k0, min(stop + 2, ref.t.shape[0])))
    dynamics = inverse_dynamics(model, part, sites)
    new = servo_offsets(dynamics, part)[: stop - k0]
    if ramp > 0:
        share = np.minimum(np.arange(1, stop - k0 + 1) / ramp, 1.0)[:, None]
        new = old[k0:stop] + share * (new - old[k0:stop])
    split = LoadSplit(ref, inverse_dynamics(model, ref, sites), 1.0, 0.0)
    split.refresh(k0, stop, part, dynamics)
    return new, split.rows[k0:stop].copy(), split.planned[k0:stop].copy()


@pytest.mark.parametrize("ramp", [0, 200])
def test_rows_made_tick_by_tick_are_the_stretchs_to_the_bit(mari3_ref, ramp: int) -> None:  # type: ignore[no-untyped-def]
    model, ref = mari3_ref
    sites = robots.get_robot("mari3").sole_sites
    whole = inverse_dynamics(model, ref, sites)
    old = servo_offsets(whole, ref) * 0.5  # rows a ramp starts from
    feedforward, split = old.copy(), LoadSplit(ref, whole, 1.0, 0.0)
    tables = PlanDynamics(ref, sites, feedforward, split, chunk=25)
    k0, stop = 401, 1377  # a double support's and a single support's rows, odd ends
    tables.schedule(k0, stop, model, ramp)
    assert tables.pending() == stop - k0
    assert np.array_equal(feedforward, old)  # nothing is made before a tick reads it
    tables(k0)  # the first tick makes its chunk only
    assert tables.pending() == stop - k0 - 25
    assert np.array_equal(feedforward[k0 + 25 :], old[k0 + 25 :])
    for k in range(k0, stop):
        tables(k)
    assert tables.pending() == 0
    new, rows, planned = _at_once(model, ref, k0, stop, old, ramp)
    assert np.array_equal(feedforward[k0:stop], new)
    assert np.array_equal(split.rows[k0:stop], rows)
    assert np.array_equal(split.planned[k0:stop], planned)
    assert np.array_equal(feedforward[:k0], old[:k0]) and np.array_equal(
        feedforward[stop:], old[stop:]
    )


def test_a_later_stretch_takes_the_rows_from_its_tick_on(mari3_ref) -> None:  # type: ignore[no-untyped-def]
    model, ref = mari3_ref
    sites = robots.get_robot("mari3").sole_sites
    feedforward = np.zeros((ref.t.shape[0], len(ref.joint_names)))
    tables = PlanDynamics(ref, sites, feedforward, None, chunk=40)
    tables.schedule(300, 1000, model)
    for k in range(300, 610):
        tables(k)
    tables.schedule(610, 1200, model)  # the rows the first stretch had made past 610 are owed again
    assert tables.pending() == 1200 - 610
    for k in range(610, 1300):
        tables(k)
    assert np.array_equal(
        feedforward[300:610], _at_once(model, ref, 300, 1000, feedforward, 0)[0][:310]
    )
    assert np.array_equal(feedforward[610:1200], _at_once(model, ref, 610, 1200, feedforward, 0)[0])
    assert not np.any(feedforward[1200:])
