"""A sweep's figures and ``summary.md``, from its result rows.

Per study, over the axes that take more than one value: with two, a heat map (one panel
per mode, a row of panels per robot, stabilizer and profile): cells coloured by mean
speed where the robot walked, hatched where a support foot tilted past the clean limit,
dark red with × where it fell, grey where the walk could not be planned; a star marks
the fastest clean walk. With one, the speed against it, a line per mode (× a fall).
``summary.md`` gives per study the fastest clean walk of each mode, robot, stabilizer
and profile, and for each perturbation axis the largest perturbation survived from the
nominal value outward.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ezr.errors import EzrError
from ezr.io import write_atomic
from ezr.provenance import source_line
from ezr.sim.perturb import MAGNITUDES, Perturbation
from ezr.sim.verdict import CLEAN_AIRBORNE_S, CLEAN_DISTANCE_TOL, CLEAN_SLIP_M
from ezr.sweep.spec import Axis, Spec, Study, check_name
from ezr.sweep.store import REPLAYS

__all__ = ["write_report"]

_GROUP = ("robot", "stabilizer", "profile")


def _value_text(values: Sequence[Any]) -> str:
    return "/".join(f"{v:g}" if isinstance(v, float) else str(v) for v in values)


def _point(row: Mapping[str, Any], axis: Axis) -> tuple[Any, ...]:
    return tuple(row[k] for k in axis.keys)


def _survived(row: Mapping[str, Any]) -> bool:
    return not row["error"] and not row["fell"]


def _clean(row: Mapping[str, Any]) -> bool:
    return bool(row.get("clean"))


def _groups(rows: Sequence[Mapping[str, Any]]) -> list[tuple[Any, ...]]:
    return list(dict.fromkeys(tuple(r[k] for k in _GROUP) for r in rows))


def _group_title(group: tuple[Any, ...], groups: Sequence[tuple[Any, ...]]) -> str:
    """The parts of a (robot, stabilizer, profile) group that vary across the study."""
    parts = [str(g) for i, g in enumerate(group) if len({x[i] for x in groups}) > 1]
    return ", ".join(parts)


def _speed(row: Mapping[str, Any]) -> float:
    """The walk's steady speed (its mean speed for a walk too short to have one) [m/s]."""
    steady = row.get("steady_speed_mps")
    return float(row["mean_speed_mps"] if steady is None else steady)


def _fastest(rows: Sequence[Mapping[str, Any]]) -> Mapping[str, Any] | None:
    clean = [r for r in rows if r["clean"]]
    return max(clean, key=_speed) if clean else None


def _plotted(study: Study) -> list[Axis]:
    """The axes a figure shows: those with more than one value (random ones included)."""
    return [a for a in study.axes if a.random or len(a.values) > 1]


def _heatmap(study: Study, rows: Sequence[Mapping[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import Normalize

    ax_x, ax_y = _plotted(study)
    xs = [p for p in ax_x.values]
    ys = [p for p in ax_y.values]
    groups = _groups(rows)
    modes = list(study.modes)
    speeds = [_speed(r) for r in rows if not r["error"] and not r["fell"]]
    norm = Normalize(0.0, max(max(speeds, default=1.0), 1e-9))
    cmap = plt.get_cmap("viridis")
    fig, axes = plt.subplots(
        len(groups), len(modes), squeeze=False, layout="constrained",
        figsize=(2.0 + 0.6 * len(xs) * len(modes), 1.0 + max(1.6, 0.4 * len(ys)) * len(groups)),
    )  # fmt: skip
    for (gi, group), (mi, mode) in itertools.product(enumerate(groups), enumerate(modes)):
        ax = axes[gi][mi]
        panel = [r for r in rows if r["mode"] == mode and tuple(r[k] for k in _GROUP) == group]
        cells = {(_point(r, ax_x), _point(r, ax_y)): r for r in panel}
        best = _fastest(panel)
        for (i, x), (j, y) in itertools.product(enumerate(xs), enumerate(ys)):
            r = cells.get((x, y))
            face: Any  # a colour: a name, a grey level or an RGBA tuple
            if r is None:
                face, text, hatch = "white", "", None
            elif r["error"]:
                face, text, hatch = "0.8", "–", None
            elif r["fell"]:
                face, text, hatch = "#7a1010", "×", None
            else:
                face, text = cmap(norm(_speed(r))), f"{_speed(r):.2f}"
                hatch = None if r["clean"] else "///"
            ax.add_patch(plt.Rectangle((i - 0.5, j - 0.5), 1, 1, facecolor=face,
                                       hatch=hatch, edgecolor="0.3", linewidth=0.5))  # fmt: skip
            if r is not None and text:
                dark = r["fell"] or (not r["error"] and norm(_speed(r)) < 0.6)
                ax.text(i, j, text, ha="center", va="center", fontsize=6.5,
                        color="white" if dark else "black")  # fmt: skip
            if best is not None and r is best:
                ax.plot(i + 0.32, j + 0.28, marker="*", color="white", markersize=10,
                        markeredgecolor="black", markeredgewidth=0.8)  # fmt: skip
        ax.set_xlim(-0.5, len(xs) - 0.5)
        ax.set_ylim(-0.5, len(ys) - 0.5)
        ax.set_xticks(range(len(xs)), [_value_text(x) for x in xs], fontsize=7, rotation=45)
        ax.set_yticks(range(len(ys)), [_value_text(y) for y in ys], fontsize=7)
        title = _group_title(group, groups)
        ax.set_title(mode + (f" ({title})" if title else ""), fontsize=9)
        if gi == len(groups) - 1:
            ax.set_xlabel(ax_x.label, fontsize=8)
        if mi == 0:
            ax.set_ylabel(ax_y.label.replace(" / ", " /\n"), fontsize=7)
    fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=cmap), ax=axes, shrink=0.8,
                 label="steady speed [m/s]")  # fmt: skip
    fig.suptitle(
        f"{study.name}: speed where it walked; /// support foot tilted, × fell, – no plan; "
        "★ fastest clean walk", fontsize=9,
    )  # fmt: skip
    write_atomic(path, lambda p: fig.savefig(p, dpi=130, bbox_inches="tight"))
    plt.close(fig)


def _lines(study: Study, rows: Sequence[Mapping[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    (axis,) = _plotted(study)
    categorical = len(axis.keys) > 1 or not all(
        isinstance(v[0], int | float) and not isinstance(v[0], bool) for v in axis.values
    )
    position = {p: i for i, p in enumerate(axis.values)}
    groups = _groups(rows)
    fig, ax = plt.subplots(figsize=(6.4, 3.6), layout="constrained")
    for i, (mode, group) in enumerate(itertools.product(study.modes, groups)):
        line = sorted(
            (r for r in rows if r["mode"] == mode and tuple(r[k] for k in _GROUP) == group
             and not r["error"]),
            key=lambda r: position.get(_point(r, axis), 0),
        )  # fmt: skip
        if not line:
            continue
        x = [position[_point(r, axis)] if categorical else r[axis.keys[0]] for r in line]
        title = _group_title(group, groups)
        # A fall's mean speed is the fall's, not the walk's: a gap in the line, a × below.
        speed = [math.nan if r["fell"] else _speed(r) for r in line]
        (handle,) = ax.plot(x, speed, "-o", markersize=3,
                            label=mode + (f" ({title})" if title else ""))  # fmt: skip
        falls = [xi for xi, r in zip(x, line, strict=True) if r["fell"]]
        if falls:
            ax.plot(falls, [-0.004 * (1 + i)] * len(falls), "x", color=handle.get_color(),
                    markersize=8, markeredgewidth=2)  # fmt: skip
    if categorical:
        ax.set_xticks(range(len(axis.values)), [_value_text(v) for v in axis.values])
    ax.set_xlabel(axis.label)
    ax.set_ylabel("steady speed [m/s]")
    ax.set_title(f"{study.name}: mean speed of the walks that did not fall; × fell", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    write_atomic(path, lambda p: fig.savefig(p, dpi=130, bbox_inches="tight"))
    plt.close(fig)


def _survived_range(
    rows: Sequence[Mapping[str, Any]], key: str, nominal: float, ok: Any = _survived
) -> tuple[str, str]:
    """Values where ``ok`` holds contiguous from the nominal outward, and the first past them.

    ``ok`` is :func:`_survived` (no fall) by default.
    """
    ordered = sorted(rows, key=lambda r: r[key])
    text, falls = [], []
    for side in (+1, -1):
        beyond = [r for r in ordered if (r[key] - nominal) * side > 0 or r[key] == nominal]
        beyond.sort(key=lambda r: abs(r[key] - nominal))
        reached = None
        for r in beyond:
            if not ok(r):
                if r[key] != nominal:
                    falls.append(f"{r[key]:g}")
                break
            reached = r[key]
        text.append(reached)
    low, high = text[1], text[0]
    if all(r["error"] for r in rows):
        return "not planned", "-"
    if low is None and high is None:
        return "none", ", ".join(falls) or "-"
    values = sorted({v for v in (low, high) if v is not None})
    span = f"{values[0]:g}" if len(values) == 1 else f"{values[0]:g} to {values[-1]:g}"
    return span, ", ".join(falls) or "none in the grid"


def _study_md(spec: Spec, study: Study, rows: Sequence[Mapping[str, Any]]) -> list[str]:
    axes = ", ".join(
        f"{a.label} ({len(a.values)} values)" if not a.random else f"{a.label} (random)"
        for a in study.axes
    )
    n_err = sum(1 for r in rows if r["error"])
    n_fell = sum(1 for r in rows if r["fell"])
    lines = [
        f"## Study `{study.name}`",
        "",
        f"{len(rows)} walks over {axes or 'no axis'}; modes {', '.join(study.modes)}; "
        f"{n_fell} fell, {n_err} could not be planned or simulated.",
        "",
        "| robot | stabilizer | profile | mode | clean walks | fastest clean walk | steady "
        "speed [m/s] | Froude |",
        "|---|---|---|---|---|---|---|---|",
    ]
    keys = [k for a in study.axes for k in a.keys]
    for group, mode in itertools.product(_groups(rows), study.modes):
        part = [r for r in rows if r["mode"] == mode and tuple(r[k] for k in _GROUP) == group]
        best = _fastest(part)
        clean = sum(1 for r in part if r["clean"])
        where = "-" if best is None else ", ".join(f"{k} = {best[k]:g}" if isinstance(
            best[k], float) else f"{k} = {best[k]}" for k in keys) or "the base walk"  # fmt: skip
        speed = "-" if best is None else f"{_speed(best):.3f}"
        froude = "-" if best is None or best["froude"] is None else f"{best['froude']:.4f}"
        lines.append(f"| {' | '.join(map(str, group))} | {mode} | {clean} of {len(part)} | "
                     f"{where} | {speed} | {froude} |")  # fmt: skip
    nominal = Perturbation().to_dict()
    perturbed = [k for k in keys if k.removeprefix("perturb.") in MAGNITUDES]
    if perturbed:
        lines += [
            "",
            "Largest perturbation survived, from the nominal value outward without a gap, "
            "for each value of the other axes: *survived* with no fall (the walk planned), "
            "*clean* as defined in the first paragraph; the "
            "first value past them that fell (or was not clean); for a push, the linear "
            "inverted pendulum's bound on one of its direction and timing (no controller "
            "stops more: the ZMP on the sole's far edge from the push's first instant, one "
            "step moved as far as the stabilizer's footstep adjustment allows; "
            "`ezr.sim.capture`):",
            "",
            "| robot | stabilizer | profile | mode | perturbation | other axes | survived | "
            "first fall | clean | first not clean | pendulum's bound |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for key in perturbed:
            others = [k for k in keys if k != key]
            combos = dict.fromkeys(
                (tuple(r[k] for k in _GROUP), r["mode"], tuple(r[k] for k in others)) for r in rows
            )
            for group, mode, other in combos:
                part = [r for r in rows if tuple(r[k] for k in _GROUP) == group and
                        r["mode"] == mode and tuple(r[k] for k in others) == other]  # fmt: skip
                value = float(nominal[key.removeprefix("perturb.")])
                span, falls = _survived_range(part, key, value)
                clean_span, unclean = _survived_range(part, key, value, _clean)
                where = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                                  for k, v in zip(others, other, strict=True)) or "-"  # fmt: skip
                bounds = [r.get("push_bound_n") for r in part]
                bound = next((f"{b:.0f}" for b in bounds if b is not None), "-")
                lines.append(f"| {' | '.join(map(str, group))} | {mode} | {key} | {where} | "
                             f"{span} | {falls} | {clean_span} | {unclean} | "
                             f"{bound} |")  # fmt: skip
    errors: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        if r["error"]:
            errors.setdefault(r["error"], []).append(r)
    if errors:
        lines += ["", "| error | walks | first message |", "|---|---|---|"]
        for name, part in errors.items():
            message = str(part[0]["message"]).replace("|", "\\|").replace("\n", " ")
            lines.append(f"| {name} | {len(part)} | {message[:160]} |")
    return [*lines, ""]


def _figure_path(out: Path, name: str, kind: str) -> Path:
    """``out/<name>_<kind>.png``, for a study name that is a safe file name only.

    Raises:
        ConfigError: ``name`` cannot name a file (:func:`ezr.sweep.schema.check_name`).
        EzrError: the path would leave ``out`` (cannot happen for a checked name).
    """
    path = out / f"{check_name(name, 'sweep spec study name')}_{kind}.png"
    if path.parent != out:
        raise EzrError(f"figure {str(path)!r} would be written outside {str(out)!r}")
    return path


def _replays_md(spec: Spec, rows: Sequence[Mapping[str, Any]], out: Path) -> list[str]:
    """A table linking each walk's replay in ``out/replays`` (none without such files)."""
    folder = out / REPLAYS
    if not folder.is_dir():
        return []
    shown = [r for r in rows if r.get("id") and (folder / f"{r['id']}.html").is_file()]
    if not shown:
        return []
    lines = [
        "## Replays",
        "",
        "Each walk's browser replay (open from disk; `ezr sweep --replays`):",
        "",
        "| study | robot | stabilizer | profile | mode | values | fell | clean | replay |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    axes = {s.name: [k for a in s.axes for k in a.keys] for s in spec.studies}
    for r in shown:
        values = ", ".join(
            f"{k} = {r[k]:g}" if isinstance(r[k], float) else f"{k} = {r[k]}"
            for k in axes.get(r["study"], [])
        )
        group = " | ".join(str(r[k]) for k in _GROUP)
        lines.append(
            f"| {r['study']} | {group} | {r['mode']} | {values or '-'} | "
            f"{'yes' if r['fell'] else 'no'} | {'yes' if r['clean'] else 'no'} | "
            f"[{r['id']}]({REPLAYS}/{r['id']}.html) |"
        )
    return [*lines, ""]


def write_report(spec: Spec, rows: Sequence[Mapping[str, Any]], out: Path) -> list[Path]:
    """``summary.md`` and a figure per study into ``out``; the paths written."""
    written = []
    source = f"`{spec.source}`" if spec.source is not None else "a mapping"
    n_err = sum(1 for r in rows if r["error"])
    lines = [
        f"# Sweep `{spec.name}`",
        "",
        f"Measured by {source_line()}.",
        "",
        f"Spec {source}; {len(rows)} walks done; {sum(1 for r in rows if r['fell'])} fell, "
        f"{n_err} could not be planned or simulated. A walk is *clean* with no fall, no "
        f"planned support foot tilting more than {spec.clean_tilt_deg:g}°, both feet off "
        f"the floor for at most {CLEAN_AIRBORNE_S * 1e3:g} ms, no planted foot sliding more "
        f"than {CLEAN_SLIP_M * 1e3:g} mm and the plan's distance walked to within "
        f"{CLEAN_DISTANCE_TOL:.0%} (column `not_clean` says why not). Speeds and Froude "
        "numbers v²/(g · leg length) are the steady gait's: the CoM over every step but "
        "the first and last two (a walk of under five steps shows its mean speed and no "
        "Froude number). Every row is in `results.parquet` / `results.csv`.",
        "",
    ]
    for study in spec.studies:
        part = [r for r in rows if r["study"] == study.name]
        if not part:
            continue
        lines += _study_md(spec, study, part)
        plotted = _plotted(study)
        path = None
        if len(plotted) == 2 and not any(a.random for a in plotted):
            path = _figure_path(out, study.name, "heatmap")
            _heatmap(study, part, path)
        elif len(plotted) == 1 and not plotted[0].random:
            path = _figure_path(out, study.name, "lines")
            _lines(study, part, path)
        if path is not None:
            written.append(path)
            lines += [f"Figure: `{path.name}`.", ""]
    lines += _replays_md(spec, rows, out)
    summary = out / "summary.md"
    write_atomic(summary, lambda p: p.write_text("\n".join(lines), encoding="utf-8"))
    return [summary, *written]
