"""The whole walk as one :class:`Pattern`: arrays sampled at the control period.

A pattern is saved as ``pattern.npz`` (the format other tools read; see the README) and
``pattern.csv``, and loaded back with :meth:`Pattern.load`.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ezr.io import load_npz, save_npz, write_atomic

__all__ = ["SUPPORT_DOUBLE", "SUPPORT_LEFT", "SUPPORT_RIGHT", "Pattern"]

SUPPORT_DOUBLE = 0
SUPPORT_LEFT = 1
SUPPORT_RIGHT = 2

_REQUIRED = (
    "t",
    "com_pos",
    "com_vel",
    "com_acc",
    "zmp_ref",
    "foot_left",
    "foot_right",
    "support",
    "iamr",
)
_JOINTS = ("q", "joint_names", "base_pos", "base_quat")


@dataclass
class Pattern:
    """A walking pattern, world frame, sampled every ``meta["dt"]`` seconds.

    Attributes:
        t: (N,) time [s].
        com_pos: (N, 3) CoM position [m].
        com_vel: (N, 3) CoM velocity [m/s].
        com_acc: (N, 3) CoM acceleration [m/s²].
        zmp_ref: (N, 2) ZMP reference [m]; in double support, the point-mass ZMP of the
            CoM polynomial.
        foot_left: (N, 3) sole center of the left foot [m].
        foot_right: (N, 3) sole center of the right foot [m].
        support: (N,) 0 double support, 1 left foot supporting, 2 right foot supporting.
        iamr: (N, 2) IAMR (L̇x, L̇y) about the CoM used by the planner [N·m] (0 in
            double support, where the planning model is a point mass).
        meta: version, ``iamr_mode``, ``dt``, ``gravity``, ``mass``, ``com_height``,
            ``inertia_init``, ``phases`` and the full ``config``.
        q: (N, 13) joint angles in model order [rad], once inverse kinematics has run.
        joint_names: (13,) joint names in model order.
        base_pos: (N, 3) pelvis position [m].
        base_quat: (N, 4) pelvis orientation (w, x, y, z).
        extra: further named arrays saved alongside (e.g. multibody figures).
    """

    t: NDArray[np.float64]
    com_pos: NDArray[np.float64]
    com_vel: NDArray[np.float64]
    com_acc: NDArray[np.float64]
    zmp_ref: NDArray[np.float64]
    foot_left: NDArray[np.float64]
    foot_right: NDArray[np.float64]
    support: NDArray[np.int64]
    iamr: NDArray[np.float64]
    meta: dict[str, Any]
    q: NDArray[np.float64] | None = None
    joint_names: NDArray[np.str_] | None = None
    base_pos: NDArray[np.float64] | None = None
    base_quat: NDArray[np.float64] | None = None
    extra: dict[str, NDArray[Any]] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def phases(self) -> list[dict[str, Any]]:
        """The phase list of ``meta`` (kind, t_start, t_end, support, sole_center, …)."""
        return list(self.meta["phases"])

    @property
    def dt(self) -> float:
        """Sampling period [s]."""
        return float(self.meta["dt"])

    def arrays(self) -> dict[str, NDArray[Any]]:
        """Every array by its name in ``pattern.npz`` (``meta`` excluded)."""
        out: dict[str, NDArray[Any]] = {name: getattr(self, name) for name in _REQUIRED}
        for name in _JOINTS:
            value = getattr(self, name)
            if value is not None:
                out[name] = value
        out.update(self.extra)
        return out

    def with_joints(
        self,
        q: NDArray[np.float64],
        joint_names: NDArray[np.str_] | list[str] | tuple[str, ...],
        base_pos: NDArray[np.float64],
        base_quat: NDArray[np.float64],
    ) -> Pattern:
        """A copy with the joint motion and pelvis pose added."""
        return dataclasses.replace(
            self,
            q=np.asarray(q, dtype=float),
            joint_names=np.asarray(joint_names, dtype=str),
            base_pos=np.asarray(base_pos, dtype=float),
            base_quat=np.asarray(base_quat, dtype=float),
        )

    def save(self, path: str | Path) -> Path:
        """Write ``pattern.npz`` (atomically) and return its path."""
        return save_npz(path, self.arrays(), json.dumps(self.meta, sort_keys=True))

    def save_csv(self, path: str | Path) -> Path:
        """Write the sampled pattern as CSV with a header row (atomically)."""
        columns: list[tuple[str, NDArray[Any]]] = [("t", self.t)]
        for name, labels in (
            ("com_pos", "xyz"),
            ("com_vel", "xyz"),
            ("com_acc", "xyz"),
            ("zmp_ref", "xy"),
            ("foot_left", "xyz"),
            ("foot_right", "xyz"),
        ):
            values = getattr(self, name)
            columns += [(f"{name}_{c}", values[:, i]) for i, c in enumerate(labels)]
        columns.append(("support", self.support))
        columns += [("iamr_x", self.iamr[:, 0]), ("iamr_y", self.iamr[:, 1])]
        if self.q is not None and self.joint_names is not None:
            columns += [(f"q_{n}", self.q[:, i]) for i, n in enumerate(self.joint_names)]
        table = np.column_stack([c[1] for c in columns])
        header = ",".join(c[0] for c in columns)

        def write(tmp: Path) -> None:
            np.savetxt(tmp, table, delimiter=",", header=header, comments="", fmt="%.9g")

        return write_atomic(path, write)

    @classmethod
    def load(cls, path: str | Path) -> Pattern:
        """Load a ``pattern.npz`` written by :meth:`save`.

        Raises:
            EzrError: the file is missing, unreadable or lacks a required array.
        """
        arrays, meta = load_npz(path, "pattern", _REQUIRED)
        fields: dict[str, Any] = {k: arrays.pop(k) for k in _REQUIRED}
        joints: dict[str, Any] = {k: arrays.pop(k, None) for k in _JOINTS}
        return cls(**fields, meta=meta, **joints, extra=arrays)
