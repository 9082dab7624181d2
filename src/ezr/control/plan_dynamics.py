"""The stabilizer's tables from the plan's inverse dynamics, computed as the ticks come.

The feed-forward torques (:func:`ezr.control.feedforward.servo_offsets`) and the load
split's rows (:class:`ezr.control.soft_servos.LoadSplit`) follow the plan: when a stretch
of it changes (a replan at a touch-down, the CoM calibration's corrected model from the
first double support to the end of the walk), their rows must be computed again from the
new motion's inverse dynamics. :class:`PlanDynamics` does not compute them when the plan
changes but :data:`CHUNK_TICKS` rows at a time, when a control tick first reads one: a
replan has the plan to make at once, the dynamics of its rows only tick by tick, and the
calibration's refresh of the whole walk (15,441 rows on the G1's 20-step walk) is spread
over the walk instead of stalling one tick.

Every row is the one the whole stretch computed at once gives, to the bit: a chunk's
velocities and accelerations are the stretch's central differences, taken over the chunk
with two ticks of margin on each side (one-sided at the stretch's own ends, as there), and
the rest of the inverse dynamics is per row. A chunk reads the reference when it is
computed; a replan overwrites it only from its own tick on, and every row before the
current tick has been read, so the rows are those of the reference the stretch was
scheduled on.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ezr.control.feedforward import inverse_dynamics, servo_offsets

if TYPE_CHECKING:
    import mujoco

    from ezr.control.records import Reference
    from ezr.control.soft_servos import LoadSplit

__all__ = ["CHUNK_TICKS", "PlanDynamics"]

#: Rows computed at once when a tick reads one that is not yet computed: a chunk's fixed
#: cost (slicing, differences, the least-norm split) is shared by this many rows.
CHUNK_TICKS = 50


@dataclass
class _Stretch:
    """Rows ``first`` to ``stop``, from the plan's ticks ``first`` to ``last``; made to ``done``."""

    first: int
    stop: int
    last: int
    done: int
    model: mujoco.MjModel | None = None
    ramp: int = 0
    dt: float = 0.0

    def margins(self, upto: int) -> tuple[int, int, int]:
        """The rows to make next, to ``upto`` at most, and the plan's ticks they read from.

        Two ticks of margin on each side (central differences twice), none past the
        stretch's own ends (one-sided there, as the whole stretch's).
        """
        b = min(upto, self.stop)
        return b, max(self.first, self.done - 2), min(self.last, b + 2)


class _Stretches:
    """A table's stretches still owed, newest last (a newer one replaces the rows it covers)."""

    def __init__(self, chunk: int) -> None:
        self.chunk = chunk
        self.owed: list[_Stretch] = []

    def add(self, stretch: _Stretch) -> None:
        """Owe ``stretch``; earlier stretches' rows from its first on are not made."""
        for older in self.owed:
            older.stop = min(older.stop, stretch.first)
        self.owed = [s for s in self.owed if s.done < s.stop]
        self.owed.append(stretch)

    def due(self, k: int) -> tuple[_Stretch, int] | None:
        """The stretch owing row ``k``, and how far to make it (a chunk at least)."""
        for stretch in self.owed:
            if stretch.done <= k < stretch.stop:
                return stretch, min(max(k + 1, stretch.done + self.chunk), stretch.stop)
        return None

    def made(self, stretch: _Stretch, b: int) -> None:
        """Rows to ``b`` of ``stretch`` are made."""
        stretch.done = b
        if b >= stretch.stop:
            self.owed.remove(stretch)


class PlanDynamics:
    """The rows of the feed-forward torques and the load split, computed on demand.

    Args:
        ref: the reference whose arrays the plan's changes are written into.
        sole_sites: each foot's sole site, by side.
        feedforward: (K, nj) the feed-forward servo offsets, updated in place (or None).
        load_split: the double support's load split, its rows updated (or None).
        chunk: rows computed at once.
    """

    def __init__(
        self,
        ref: Reference,
        sole_sites: dict[str, str],
        feedforward: NDArray[np.float64] | None,
        load_split: LoadSplit | None,
        chunk: int = CHUNK_TICKS,
    ) -> None:
        self._ref, self._sites = ref, sole_sites
        self._feedforward, self._load_split = feedforward, load_split
        self._stretches = _Stretches(chunk)
        self._data: tuple[mujoco.MjModel, mujoco.MjData] | None = None

    def schedule(self, k0: int, stop: int, model: mujoco.MjModel, ramp: int = 0) -> None:
        """Rows ``k0`` to ``stop`` are to come from the plan on ``model``.

        The plan's ticks ``k0`` to ``stop`` and two more (the differences' margin) are the
        stretch; its new feed-forward torques are taken over ``ramp`` ticks from the old.
        Rows of earlier stretches from ``k0`` on are not computed.
        """
        last = min(stop + 2, self._ref.t.shape[0])
        if (self._feedforward is None and self._load_split is None) or last - k0 <= 2:
            return
        if ramp > 0:  # the ramp starts from the old rows: those still owed are made now
            for stretch in self._stretches.owed:
                self._compute(stretch, max(stretch.stop, stretch.done))
        dt = float(self._ref.t[k0 + 1] - self._ref.t[k0])  # as the whole stretch's
        self._stretches.add(_Stretch(k0, stop, last, k0, model, ramp, dt))

    def __call__(self, k: int) -> None:
        """Make row ``k`` (and the rest of its chunk) if it is owed."""
        due = self._stretches.due(k)
        if due is not None:
            self._compute(*due)
            self._stretches.made(due[0], due[0].done)

    def pending(self) -> int:
        """Rows scheduled and not yet computed."""
        return sum(s.stop - s.done for s in self._stretches.owed)

    def _compute(self, stretch: _Stretch, upto: int) -> None:
        """Rows ``stretch.done`` to ``upto`` of a stretch."""
        a = stretch.done
        b, lo, hi = stretch.margins(upto)
        if b <= a:
            return
        assert stretch.model is not None
        part = self._ref.rows(slice(lo, hi))
        if self._data is None or self._data[0] is not stretch.model:
            import mujoco

            self._data = stretch.model, mujoco.MjData(stretch.model)
        dynamics = inverse_dynamics(stretch.model, part, self._sites, stretch.dt, self._data[1])
        rows = slice(a - lo, b - lo)
        if self._feedforward is not None:
            new = servo_offsets(dynamics, part)[rows]
            if stretch.ramp > 0:
                ticks = np.arange(a - stretch.first + 1, b - stretch.first + 1)
                share = np.minimum(ticks / stretch.ramp, 1.0)[:, None]
                new = self._feedforward[a:b] + share * (new - self._feedforward[a:b])
            self._feedforward[a:b] = new
        if self._load_split is not None:
            self._load_split.refresh(a, b, part.rows(rows), dynamics.rows(rows))
        stretch.done = b


class OffsetAcceleration:
    """The plan's horizontal acceleration of the CoM relative to the pelvis, at every tick.

    What the estimator adds to the pelvis's acceleration (which the IMU measures) to have
    the CoM's: ``com − pelvis`` of the reference twice differenced (numpy's gradient,
    one-sided at the ends). The start computes every row; a replan's stretch
    (:meth:`schedule`, its derivatives taken over its own rows: across its first tick the
    reference may jump a little, and differenced the jump was a kick) is computed
    :data:`CHUNK_TICKS` rows at a time as the ticks read them, each row the one the whole
    stretch gives, to the bit (as :class:`PlanDynamics`'s: two ticks of margin).

    Args:
        ref: the reference.
        dt: the control period [s].
        chunk: rows computed at once.
    """

    def __init__(self, ref: Reference, dt: float, chunk: int = CHUNK_TICKS) -> None:
        self._ref, self._dt = ref, dt
        n = ref.t.shape[0]
        self._rows: NDArray[np.float64] = np.zeros((n, 2))
        self._stretches = _Stretches(chunk)
        if n > 2:
            rate = np.gradient(ref.com[:, :2] - ref.base_pos[:, :2], dt, axis=0)
            self._rows[:] = np.gradient(rate, dt, axis=0)

    def schedule(self, k0: int, stop: int) -> None:
        """Rows ``k0`` to ``stop`` are to come from the reference's ticks ``k0`` to ``stop + 2``."""
        last = min(stop + 2, self._ref.t.shape[0])
        if last - k0 > 2:
            self._stretches.add(_Stretch(k0, stop, last, k0))

    def __call__(self, k: int) -> NDArray[np.float64]:
        """Row ``k`` (made with the rest of its chunk if it is owed)."""
        due = self._stretches.due(k)
        if due is not None:
            stretch, upto = due
            a, (b, lo, hi) = stretch.done, stretch.margins(upto)
            ref = self._ref
            rate = np.gradient(ref.com[lo:hi, :2] - ref.base_pos[lo:hi, :2], self._dt, axis=0)
            self._rows[a:b] = np.gradient(rate, self._dt, axis=0)[a - lo : b - lo]
            self._stretches.made(stretch, b)
        row: NDArray[np.float64] = self._rows[k]
        return row
