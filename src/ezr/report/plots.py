"""Figures of patterns and simulations (matplotlib, non-interactive backend).

Every function takes the data to draw and a path, writes a PNG atomically and returns
the path. Angles are shown in degrees, lengths in metres.
"""

from __future__ import annotations

import io
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ezr.io import write_atomic
from ezr.pattern import SUPPORT_DOUBLE, SUPPORT_LEFT, Pattern
from ezr.robots.registry import get_robot

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "MARGINS_IN",
    "PLAN_LAYOUTS",
    "PNG_COMPRESS_LEVEL",
    "PREPARED_TICKS",
    "TITLE_Y",
    "Layout",
    "new_figure",
    "plot_pattern_timeseries",
    "plot_pattern_xy",
    "prepare_figures",
    "save_figure",
    "shade_phases",
    "sole_outline",
    "write_png",
]

_LEFT_COLOR = "tab:blue"
_RIGHT_COLOR = "tab:red"


class Layout(NamedTuple):
    """:func:`new_figure`'s arguments as one value: ``Layout.of(3, 1, figsize=(10, 8))``."""

    grid: tuple[Any, ...]
    figsize: tuple[float, float]
    options: tuple[tuple[str, Any], ...]

    @classmethod
    def of(cls, *grid: Any, figsize: tuple[float, float], **options: Any) -> Layout:
        """The layout of ``new_figure(*grid, figsize=figsize, **options)``."""
        return cls(grid, figsize, tuple(sorted(options.items())))

    def figure(self) -> tuple[Figure, Any]:
        """:func:`new_figure` of this layout."""
        return new_figure(*self.grid, figsize=self.figsize, **dict(self.options))


#: Figures made before their data (:func:`prepare_figures`), by layout, in this process.
_PREPARED: dict[Layout, list[tuple[Figure, Any]]] = {}

#: Major ticks :func:`prepare_figures` makes on each axis (this module's axes use 5-9).
PREPARED_TICKS = 9


def new_figure(*args: Any, figsize: tuple[float, float], **kwargs: Any) -> tuple[Figure, Any]:
    """A figure of ``figsize`` [in] and its axes (``Figure.subplots``' arguments).

    A plain :class:`~matplotlib.figure.Figure` drawn by Agg, without pyplot (whose import
    and figure manager a written PNG does not need). One made ahead with the same
    arguments (:func:`prepare_figures`) is taken first.
    """
    if _PREPARED:
        try:
            spare = _PREPARED.get(Layout.of(*args, figsize=figsize, **kwargs))
        except TypeError:  # unhashable arguments (a dict): never prepared
            spare = None
        if spare:
            return spare.pop()
    return _made(args, figsize, kwargs)


def _made(grid: tuple[Any, ...], figsize: tuple[float, float], options: dict[str, Any]) -> Any:
    """A new figure and its axes (never a prepared one)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    return fig, fig.subplots(*grid, **options)


def prepare_figures(layouts: Iterable[Layout]) -> None:
    """Make a figure of each layout ahead, for :func:`new_figure` to take, in this process.

    What a figure costs before its data is drawn is paid here: its axes and
    :data:`PREPARED_TICKS` major ticks on each axis (a tenth of a figure's time). Work
    that waits for its data (the figure worker while the walk is planned) does it
    meanwhile. A figure drawn on a prepared one is the one drawn on a new one, to the
    byte (``tests/test_outputs.py``).
    """
    for layout in layouts:
        fig, axes = _made(layout.grid, layout.figsize, dict(layout.options))
        for ax in np.atleast_1d(axes).ravel():
            ax.xaxis.get_major_ticks(PREPARED_TICKS)
            ax.yaxis.get_major_ticks(PREPARED_TICKS)
        _PREPARED.setdefault(layout, []).append((fig, axes))


#: zlib level of the PNGs written: 1 encodes a figure in 60 % of the default level 6's
#: time (29-44 against 48-75 ms), for files 6-33 % larger.
PNG_COMPRESS_LEVEL = 1

#: A title's height in its axes: given, matplotlib does not search the axes' tick labels
#: for room above them at every draw (a tenth of a figure's time); our axes have none
#: there, so the title is where that search puts it.
TITLE_Y = 1.0

#: Margins of a figure saved with ``tight=False``: left, right, bottom, top [in].
MARGINS_IN = (0.75, 0.2, 0.5, 0.35)

#: The layouts of this module's figures: three rows (time series, multibody ZMP), two
#: (joints), the plan view of a long walk and of a turning or short one.
_ROWS3 = Layout.of(3, 1, figsize=(10, 8), sharex=True)
_ROWS2 = Layout.of(2, 1, figsize=(10, 6.5), sharex=True)
_WIDE = Layout.of(figsize=(10, 3.6))
_SQUARE = Layout.of(figsize=(7, 7))

#: The layouts of ``ezr plan``'s figures, each as often as it is drawn (both plan views:
#: which one is drawn depends on the walk).
PLAN_LAYOUTS = (_ROWS3, _WIDE, _SQUARE, _ROWS2, _ROWS3)


def save_figure(fig: Figure, path: str | Path, tight: bool = True) -> Path:
    """Save ``fig`` as a PNG at ``path`` (atomically), close it and return the path.

    ``tight`` crops the figure to what is drawn, legends outside the axes included (the
    figure is drawn twice); without it the axes get fixed margins (:data:`MARGINS_IN`),
    for figures whose legends are inside their axes.
    """
    if not tight:
        width, height = fig.get_size_inches()
        left, right, bottom, top = MARGINS_IN
        fig.subplots_adjust(left=left / width, right=1 - right / width, bottom=bottom / height,
                            top=1 - top / height, hspace=0.12)  # fmt: skip

    try:
        return write_atomic(path, lambda tmp: write_png(fig, tmp, dpi=130, tight=tight))
    finally:
        if "matplotlib.pyplot" in sys.modules:  # a figure of pyplot's: let it go
            sys.modules["matplotlib.pyplot"].close(fig)


_MPL_URL = "https://matplotlib.org/"


def write_png(fig: Figure, path: str | Path, dpi: float, tight: bool = False) -> None:
    """Draw ``fig`` by Agg at ``dpi`` and write it as a PNG, RGB where it is opaque.

    What ``fig.savefig(path, format="png", dpi=dpi)`` writes, pixel for pixel and with
    its metadata, but without the alpha channel where every pixel is opaque (a figure's
    white face): a quarter less to encode (27 against 36 ms at 1300 × 1040 px and
    :data:`PNG_COMPRESS_LEVEL`, a tenth of the figure's time; files a tenth smaller).
    ``tight``: cropped to what is drawn.
    """
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image
    from PIL.PngImagePlugin import PngInfo

    canvas = FigureCanvasAgg(fig)
    canvas.print_figure(io.BytesIO(), format="rgba", dpi=dpi,
                        bbox_inches="tight" if tight else None)  # fmt: skip
    rgba = np.asarray(canvas.buffer_rgba())  # the buffer just printed
    size = (rgba.shape[1], rgba.shape[0])
    if rgba[..., 3].min() == 255:
        image = Image.frombytes("RGB", size, rgba, "raw", "RGBX")  # the alpha left out
    else:
        image = Image.frombuffer("RGBA", size, rgba, "raw", "RGBA", 0, 1)
    info = PngInfo()  # matplotlib's own
    info.add_text("Software", f"Matplotlib version{matplotlib.__version__}, {_MPL_URL}")
    image.save(path, format="png", dpi=(dpi, dpi), pnginfo=info,
               compress_level=PNG_COMPRESS_LEVEL)  # fmt: skip


def shade_phases(ax: Axes, t: np.ndarray, support: np.ndarray, label: bool = True) -> None:
    """Shade single-support intervals: left support blue, right support red.

    One collection of spans per side (rather than one artist per phase).
    """
    edges = np.flatnonzero(np.diff(support) != 0) + 1
    starts = np.r_[0, edges]
    ends = np.r_[edges, len(t) - 1]
    kinds = support[starts]
    order = [int(k) for k in dict.fromkeys(kinds.tolist()) if k != SUPPORT_DOUBLE]
    for kind in order:
        pick = kinds == kind
        spans = np.column_stack([t[starts[pick]], t[ends[pick]] - t[starts[pick]]])
        left = kind == SUPPORT_LEFT
        ax.broken_barh(
            spans.tolist(), (0.0, 1.0), transform=ax.get_xaxis_transform(),
            color=_LEFT_COLOR if left else _RIGHT_COLOR, alpha=0.08, lw=0,
            label=("left support" if left else "right support") if label else None,
        )  # fmt: skip


def sole_outline(x: float, y: float, yaw: float, length: float, width: float) -> NDArray[Any]:
    """(5, 2) closed outline of a sole rectangle centered at (x, y), turned by ``yaw``."""
    corners = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1], [1, 1]]) * [length / 2, width / 2]
    c, s = np.cos(yaw), np.sin(yaw)
    return np.column_stack([x + c * corners[:, 0] - s * corners[:, 1],
                            y + s * corners[:, 0] + c * corners[:, 1]])  # fmt: skip


def _foot_rectangles(ax: Axes, pattern: Pattern, length: float, width: float) -> None:
    for phase in pattern.phases:
        if phase["kind"] != "single":
            continue
        cx, cy = phase["sole_center"][:2]
        color = _LEFT_COLOR if phase["support"] == "left" else _RIGHT_COLOR
        outline = sole_outline(cx, cy, float(phase.get("sole_yaw", 0.0)), length, width)
        ax.plot(outline[:, 0], outline[:, 1], color=color, lw=1)
    yaw = pattern.headings
    for foot, col, color in ((pattern.foot_left, 1, _LEFT_COLOR),
                             (pattern.foot_right, 2, _RIGHT_COLOR)):  # fmt: skip
        for i in (0, -1):
            outline = sole_outline(foot[i, 0], foot[i, 1], yaw[i, col], length, width)
            ax.plot(outline[:, 0], outline[:, 1], color=color, lw=1, ls=":")


def plot_pattern_xy(pattern: Pattern, path: str | Path) -> Path:
    """CoM, ZMP reference and footprints in the x-y plane."""
    robot = pattern.config.robot
    span = np.ptp(np.vstack([pattern.foot_left[:, :2], pattern.foot_right[:, :2]]), axis=0)
    wide = span[0] >= 2.0 * span[1]  # a long straight walk, or a turning one
    fig, ax = (_WIDE if wide else _SQUARE).figure()
    _foot_rectangles(ax, pattern, robot.foot_length_m, robot.foot_width_m)
    ax.plot(pattern.com_pos[:, 0], pattern.com_pos[:, 1], color="k", lw=1.5, label="CoM")
    ax.plot(pattern.zmp_ref[:, 0], pattern.zmp_ref[:, 1], color="tab:green", lw=1.0,
            label="ZMP reference")  # fmt: skip
    ax.plot([], [], color=_LEFT_COLOR, lw=1, label="left footprints")
    ax.plot([], [], color=_RIGHT_COLOR, lw=1, label="right footprints")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"EZR walking pattern, IAMR mode '{pattern.meta['iamr_mode']}'", y=TITLE_Y)
    ax.legend(loc="upper left", fontsize=8, ncols=4)
    ax.grid(alpha=0.3)
    return save_figure(fig, path, tight=False)


def plot_pattern_timeseries(pattern: Pattern, path: str | Path) -> Path:
    """CoM and ZMP reference x and y against time, feet x and z, phases shaded."""
    fig, axes = _ROWS3.figure()
    t = pattern.t
    for ax, axis, name in ((axes[0], 0, "x"), (axes[1], 1, "y")):
        shade_phases(ax, t, pattern.support, label=axis == 0)
        ax.plot(t, pattern.com_pos[:, axis], color="k", lw=1.5, label=f"CoM {name}")
        ax.plot(t, pattern.zmp_ref[:, axis], color="tab:green", lw=1, label=f"ZMP ref {name}")
        ax.plot(t, pattern.foot_left[:, axis], color=_LEFT_COLOR, lw=0.8, ls="--",
                label=f"left sole {name}")  # fmt: skip
        ax.plot(t, pattern.foot_right[:, axis], color=_RIGHT_COLOR, lw=0.8, ls="--",
                label=f"right sole {name}")  # fmt: skip
        ax.set_ylabel(f"{name} [m]")
        ax.legend(loc="upper left", fontsize=8, ncols=3)
        ax.grid(alpha=0.3)
    shade_phases(axes[2], t, pattern.support, label=False)
    axes[2].plot(t, pattern.foot_left[:, 2], color=_LEFT_COLOR, label="left sole z")
    axes[2].plot(t, pattern.foot_right[:, 2], color=_RIGHT_COLOR, label="right sole z")
    axes[2].set_ylabel("z [m]")
    axes[2].set_xlabel("t [s]")
    axes[2].legend(loc="upper left", fontsize=8)
    axes[2].grid(alpha=0.3)
    mode = pattern.meta["iamr_mode"]
    axes[0].set_title(f"CoM, ZMP reference and feet, IAMR mode '{mode}'", y=TITLE_Y)
    return save_figure(fig, path, tight=False)


def plot_joints(pattern: Pattern, path: str | Path) -> Path:
    """Joint angles of both legs against time [deg], phases shaded."""
    if pattern.q is None or pattern.joint_names is None:
        raise ValueError("the pattern has no joint motion")
    names = [str(n) for n in pattern.joint_names]
    legs = get_robot(pattern.robot).leg_joints
    fig, axes = _ROWS2.figure()
    for ax, side in zip(axes, ("right", "left"), strict=True):
        shade_phases(ax, pattern.t, pattern.support, label=side == "right")
        for name in legs[side]:
            ax.plot(pattern.t, np.degrees(pattern.q[:, names.index(name)]), lw=1.1,
                    label=name.removeprefix(f"{side}_"))  # fmt: skip
        ax.set_ylabel(f"{side} leg [deg]")
        ax.legend(loc="upper left", fontsize=8, ncols=4)
        ax.grid(alpha=0.3)
    axes[1].set_xlabel("t [s]")
    axes[0].set_title("Joint angles from the CoM-based inverse kinematics (heuristic (17))",
                      y=TITLE_Y)  # fmt: skip
    return save_figure(fig, path, tight=False)


def plot_multibody_zmp(pattern: Pattern, path: str | Path) -> Path:
    """ZMP reference against the ZMP of the whole multibody motion, x and y."""
    mb = pattern.extra["multibody_zmp"]
    fig, axes = _ROWS3.figure()
    t = pattern.t
    for ax, axis in zip(axes[:2], (0, 1), strict=True):
        shade_phases(ax, t, pattern.support, label=axis == 0)
        ax.plot(t, pattern.zmp_ref[:, axis], color="tab:green", lw=1.2, label="ZMP reference")
        ax.plot(t, mb[:, axis], color="k", lw=0.9, label="multibody ZMP (inverse dynamics)")
        ax.set_ylabel(f"{'xy'[axis]} [m]")
        ax.legend(loc="upper left", fontsize=8, ncols=3)
        ax.grid(alpha=0.3)
    shade_phases(axes[2], t, pattern.support, label=False)
    l_mb = pattern.extra["multibody_angmom_rate"]
    axes[2].plot(t, pattern.iamr[:, 0], color="tab:red", lw=1.2, label="planner L̇x")
    axes[2].plot(t, pattern.iamr[:, 1], color="tab:blue", lw=1.2, label="planner L̇y")
    axes[2].plot(t, l_mb[:, 0], color="tab:red", lw=0.8, ls=":", label="multibody L̇x")
    axes[2].plot(t, l_mb[:, 1], color="tab:blue", lw=0.8, ls=":", label="multibody L̇y")
    axes[2].set_ylabel("L̇ about CoM [N·m]")
    axes[2].set_xlabel("t [s]")
    axes[2].legend(loc="upper left", fontsize=8, ncols=4)
    axes[2].grid(alpha=0.3)
    mode = pattern.meta["iamr_mode"]
    axes[0].set_title(f"Planned ZMP against the multibody motion, IAMR mode '{mode}'", y=TITLE_Y)
    return save_figure(fig, path, tight=False)
