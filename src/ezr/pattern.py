"""The whole walk as one :class:`Pattern`: arrays sampled at the control period.

A pattern is saved as ``pattern.npz`` (the format other tools read; see the docs' quick start) and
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

from ezr.config_file import config_from_dict
from ezr.errors import ConfigError, PatternError
from ezr.io import load_npz, save_npz, write_atomic
from ezr.params import Config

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
#: Arrays a pattern may carry beside the required ones (a straight walk has no ``yaw``,
#: a walk on flat feet no ``pitch``).
_OPTIONAL = ("yaw", "pitch")
#: Second dimension of each required array (0: one-dimensional), ``support`` aside.
_SHAPES = {
    "com_pos": 3,
    "com_vel": 3,
    "com_acc": 3,
    "zmp_ref": 2,
    "foot_left": 3,
    "foot_right": 3,
    "iamr": 2,
}
_SUPPORT_CODES = (0, 1, 2)
#: ``t`` starts at 0 and steps by ``meta["dt"]`` to within this [s].
_TIME_TOL_S = 1e-9
#: The soles start on the floor to within this [m].
_FLOOR_TOL_M = 1e-3


def _stored_config(meta: Any) -> Config:
    """The configuration saved in ``meta["config"]`` (removed from ``meta``)."""
    if not isinstance(meta, dict):
        raise PatternError(f"meta must be a JSON object, got {type(meta).__name__}")
    stored = meta.pop("config", None)
    if not isinstance(stored, dict):
        raise PatternError(
            f"meta config={stored!r:.60} must be an object of configuration sections"
        )
    try:
        return config_from_dict(stored)
    except ConfigError as exc:
        raise PatternError(f"meta config: {exc}") from None


def _check_array(name: str, value: Any, shape: tuple[int | None, ...] | None) -> int:
    """Check a real, finite array of ``shape`` (None: any); return its first dimension."""
    a = np.asarray(value)
    if a.dtype.kind not in "fiu" or a.dtype.kind == "b":
        raise PatternError(f"{name} must hold real numbers, got dtype {a.dtype}")
    if shape is not None and (
        a.ndim != len(shape)
        or any(e is not None and e != d for e, d in zip(shape, a.shape, strict=True))
    ):
        expected = "(" + ", ".join("N" if e is None else str(e) for e in shape) + ")"
        raise PatternError(f"{name} has shape {a.shape}: expected {expected}")
    if not np.all(np.isfinite(a)):
        raise PatternError(f"{name} holds non-finite values (NaN or infinity)")
    return int(a.shape[0]) if a.ndim else 0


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
            ``inertia_init``, ``steps`` and ``phases`` (and ``multibody``, the record of
            the ``multibody`` iteration).
        config: every parameter the walk was planned with (saved as ``meta["config"]``
            in ``pattern.npz``).
        q: (N, 13) joint angles in model order [rad], once inverse kinematics has run.
        joint_names: (13,) joint names in model order.
        base_pos: (N, 3) pelvis position [m].
        base_quat: (N, 4) pelvis orientation (w, x, y, z).
        yaw: (N, 3) headings of the pelvis, the left and the right sole about the vertical,
            world frame, unwrapped [rad]; None on a straight walk (every heading 0; see
            :attr:`headings`).
        pitch: (N, 2) pitch of the left and the right sole about its lateral axis, toe down
            positive (a heel lifted for toe-off; negative: toe up for a heel strike) [rad];
            None on flat feet (see :attr:`pitches`).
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
    config: Config
    q: NDArray[np.float64] | None = None
    joint_names: NDArray[np.str_] | None = None
    base_pos: NDArray[np.float64] | None = None
    base_quat: NDArray[np.float64] | None = None
    yaw: NDArray[np.float64] | None = None
    pitch: NDArray[np.float64] | None = None
    extra: dict[str, NDArray[Any]] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def phases(self) -> list[dict[str, Any]]:
        """The phase list of ``meta`` (kind, t_start, t_end, support, sole_center, …)."""
        return list(self.meta["phases"])

    @property
    def headings(self) -> NDArray[np.float64]:
        """(N, 3) pelvis, left and right sole headings [rad] (zeros on a straight walk)."""
        return np.zeros((len(self), 3)) if self.yaw is None else np.asarray(self.yaw)

    @property
    def pitches(self) -> NDArray[np.float64]:
        """(N, 2) left and right sole pitches [rad] (zeros on flat feet)."""
        return np.zeros((len(self), 2)) if self.pitch is None else np.asarray(self.pitch)

    @property
    def robot(self) -> str:
        """The packaged robot the pattern was planned for."""
        return self.config.robot.name

    @property
    def dt(self) -> float:
        """Sampling period [s]."""
        return float(self.meta["dt"])

    def arrays(self) -> dict[str, NDArray[Any]]:
        """Every array by its name in ``pattern.npz`` (``meta`` excluded)."""
        out: dict[str, NDArray[Any]] = {name: getattr(self, name) for name in _REQUIRED}
        for name in (*_JOINTS, *_OPTIONAL):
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
        meta = {**self.meta, "config": self.config.to_dict()}
        return save_npz(path, self.arrays(), json.dumps(meta, sort_keys=True))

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
        if self.yaw is not None:
            columns += [
                (f"yaw_{c}", self.yaw[:, i]) for i, c in enumerate(("pelvis", "left", "right"))
            ]
        if self.pitch is not None:
            columns += [(f"pitch_{c}", self.pitch[:, i]) for i, c in enumerate(("left", "right"))]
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
        """Load a ``pattern.npz`` written by :meth:`save`, validated (:meth:`validate`).

        Raises:
            PatternError: the file is missing or unreadable, or an array or ``meta`` is
                missing, of the wrong type or shape, or holds invalid values; the message
                names the key.
        """
        arrays, meta = load_npz(path, "pattern", _REQUIRED)
        fields: dict[str, Any] = {k: arrays.pop(k) for k in _REQUIRED}
        joints: dict[str, Any] = {k: arrays.pop(k, None) for k in (*_JOINTS, *_OPTIONAL)}
        try:
            config = _stored_config(meta)
            pattern = cls(**fields, meta=meta, config=config, **joints, extra=arrays)
            pattern.validate()
        except PatternError as exc:
            raise PatternError(f"pattern file {str(path)!r}: {exc}") from None
        return pattern

    def validate(self) -> None:
        """Check every array and the meta a consumer of the pattern relies on.

        Keys, dtypes (real numbers; integer support codes; string joint names), shapes
        (``(N,)``, ``(N, 3)``, ``(N, 2)``, ``q`` ``(N, len(joint_names))``), ``t`` strictly
        increasing, every value finite, support codes in {0, 1, 2}, pelvis quaternions of
        unit norm, and ``meta`` with ``dt`` > 0, ``iamr_mode`` and a list of ``phases``.

        Raises:
            PatternError: the first problem found, naming the key.
        """
        n = _check_array("t", self.t, (None,))
        if n < 3:
            raise PatternError(f"t has {n} samples: expected at least 3")
        if not np.all(np.diff(self.t) > 0.0):
            bad = int(np.flatnonzero(np.diff(self.t) <= 0.0)[0])
            raise PatternError(f"t is not strictly increasing (sample {bad + 1})")
        for name, width in _SHAPES.items():
            _check_array(name, getattr(self, name), (n, width) if width else (n,))
        self._check_physical()
        _check_array("support", self.support, (n,))
        support = np.asarray(self.support)
        if support.dtype.kind not in "iu" or not np.isin(support, _SUPPORT_CODES).all():
            raise PatternError(
                f"support must hold the integer codes 0, 1, 2 (dtype {support.dtype})"
            )
        self._check_joints(n)
        if self.yaw is not None:
            _check_array("yaw", self.yaw, (n, 3))
        if self.pitch is not None:
            _check_array("pitch", self.pitch, (n, 2))
            if np.abs(np.asarray(self.pitch)).max() >= np.pi / 2:
                raise PatternError("pitch must stay within ±90° (a sole facing the floor)")
        for name, value in self.extra.items():
            if np.asarray(value).dtype.kind in "fc":
                _check_array(name, value, None)
        self._check_meta()

    def _check_joints(self, n: int) -> None:
        joints = [self.q, self.joint_names, self.base_pos, self.base_quat]
        if any(j is not None for j in joints) and any(j is None for j in joints):
            missing = [k for k, j in zip(_JOINTS, joints, strict=True) if j is None]
            raise PatternError(f"the joint motion is incomplete: {', '.join(missing)} missing")
        if self.q is not None:
            names = np.asarray(self.joint_names)
            if names.ndim != 1 or names.dtype.kind not in "US" or names.size == 0:
                raise PatternError(
                    f"joint_names must be a 1-D array of names, got {names.dtype}{names.shape}"
                )
            _check_array("q", self.q, (n, names.size))
            _check_array("base_pos", self.base_pos, (n, 3))
            _check_array("base_quat", self.base_quat, (n, 4))
            norm = np.linalg.norm(np.asarray(self.base_quat, dtype=float), axis=1)
            if np.abs(norm - 1.0).max() > 1e-6:
                raise PatternError("base_quat must hold unit quaternions (w, x, y, z)")
            soles = np.maximum(self.foot_left[:, 2], self.foot_right[:, 2])
            below = np.flatnonzero(np.asarray(self.base_pos)[:, 2] <= soles)
            if below.size:
                raise PatternError(
                    f"base_pos is not above the soles at t={self.t[below[0]]:.6g} s: the "
                    "pelvis must stay above the feet"
                )

    def _check_physical(self) -> None:
        """The feet start on the floor (z = 0) and the CoM stays above it."""
        for name in ("foot_left", "foot_right"):
            z = float(np.asarray(getattr(self, name))[0, 2])
            if abs(z) > _FLOOR_TOL_M:
                raise PatternError(
                    f"{name} starts at z={z:.6g} m: a walk starts standing on the floor "
                    f"(|z| <= {_FLOOR_TOL_M} m)"
                )
        com_z = np.asarray(self.com_pos)[:, 2]
        if com_z.min() <= 0.0:
            raise PatternError(f"com_pos goes down to z={com_z.min():.6g} m, not above the floor")

    def _check_meta(self) -> None:
        meta = self.meta
        if not isinstance(meta, dict):
            raise PatternError(f"meta must be a JSON object, got {type(meta).__name__}")
        dt = meta.get("dt")
        if isinstance(dt, bool) or not isinstance(dt, int | float) or not 0.0 < dt < 1.0:
            raise PatternError(f"meta dt={dt!r} must be a number in (0, 1) s")
        steps = np.diff(np.asarray(self.t, dtype=float))
        if abs(float(self.t[0])) > _TIME_TOL_S or np.abs(steps - dt).max() > _TIME_TOL_S:
            raise PatternError(
                f"t must start at 0 and step by meta dt={dt} s (it starts at {self.t[0]:.6g} "
                f"s and steps by {steps.min():.6g} to {steps.max():.6g} s)"
            )
        if not isinstance(meta.get("iamr_mode"), str):
            raise PatternError(f"meta iamr_mode={meta.get('iamr_mode')!r} must be a string")
        phases = meta.get("phases")
        if not isinstance(phases, list) or not all(
            isinstance(p, dict)
            and p.get("kind") in ("single", "double")
            and all(isinstance(p.get(k), int | float) for k in ("t_start", "t_end"))
            and (p.get("kind") == "double" or p.get("support") in ("left", "right"))
            for p in phases
        ):
            raise PatternError(
                "meta phases must be a list of {kind, t_start, t_end, support} objects"
            )
