"""Named groups of kernel inputs as numpy record arrays, which numba dispatches cheaply.

A compiled kernel called from Python pays for resolving its arguments' types on every
call: an array ~0.03 µs, a record array ~0.25 µs, a namedtuple ~0.2 µs per field (a
no-op kernel taking the estimator's 43 fields as namedtuples cost 9.1 µs a call, as
positional arguments 3.2 µs, as five MjData arrays and four record arrays 1.2 µs, on
the development machine). So the groups the Python side
passes on every tick are structured arrays: one element, a record dtype whose fields are
the group's named scalars and fixed-size sub-arrays, read ``group[0].field`` in the
kernels and ``group["field"][0]`` (a writable view for an array field) in Python. The
kernels' own helpers may still take namedtuples: built inside compiled code they cost
nothing.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["field_views", "float_group", "new_group"]


def new_group(dtype: np.dtype[Any], **values: Any) -> NDArray[np.void]:
    """A zeroed one-element record array of ``dtype``, the given fields set.

    Args:
        dtype: the group's record dtype.
        **values: field values (scalars, or arrays of the field's shape).
    """
    group = np.zeros(1, dtype)
    for name, value in values.items():
        group[name][0] = value
    return group


def float_group(values: NamedTuple) -> NDArray[np.void]:
    """A one-element record array of ``float64`` fields: a namedtuple's names and values."""
    dtype = np.dtype([(name, np.float64) for name in values._fields], align=True)
    return new_group(dtype, **values._asdict())


def field_views(group: NDArray[np.void]) -> dict[str, NDArray[Any]]:
    """Writable views of a group's array fields by name (``uint8`` flags as ``bool``).

    Scalar fields are left out: ``group["name"][0]`` reads one (a copy).
    """
    views: dict[str, NDArray[Any]] = {}
    names = group.dtype.names or ()
    for name in names:
        view = group[name][0]
        if isinstance(view, np.ndarray):
            views[name] = view.view(np.bool_) if view.dtype == np.uint8 else view
    return views
