"""A walk's replay as one HTML file that opens from disk: the robot in 3-D and its signals.

The page carries everything it needs inline (no server, no network): three.js with orbit
controls from MeshCat's viewer bundle (the ``meshcat`` package), plotly.js for the time
series (the ``plotly`` package), the walk's arrays (:mod:`ezr.report.replay_scene`) and
``replay_assets/replay.js``, which draws the robot as simulated and its plan as a ghost,
the support polygon, planned and measured ZMP, CoM and its ground projection, DCM,
footsteps planned and landed and the contact forces, with play/pause, speed and a time
slider that also moves the cursor of the plots (a click on a plot moves the slider).
"""

from __future__ import annotations

import functools
import html
import importlib.util
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ezr.errors import EzrError
from ezr.io import write_atomic
from ezr.report.replay_scene import DEFAULT_FPS, scene

if TYPE_CHECKING:
    import mujoco

    from ezr.pattern import Pattern
    from ezr.sim.result import SimulationResult

__all__ = ["REPLAY_NAME", "replay_run", "write_replay"]

#: The replay's file name in a run folder (beside ``walk.mp4``).
REPLAY_NAME = "replay.html"

_ASSETS = Path(__file__).with_name("replay_assets")


def _package_file(package: str, relative: str) -> Path:
    """A file shipped inside an installed package, found without importing the package."""
    spec = importlib.util.find_spec(package)
    roots = [] if spec is None else list(spec.submodule_search_locations or [])
    for root in roots:
        path = Path(root) / relative
        if path.is_file():
            return path
    raise EzrError(
        f"the replay needs {relative!r} from the {package!r} package, which is not installed: "
        f"pip install {package}"
    )


@functools.cache
def _scripts() -> tuple[str, str, str]:
    """three.js (MeshCat's bundle), plotly.js and the page's own script."""
    three = _package_file("meshcat", "viewer/dist/main.min.js").read_text(encoding="utf-8")
    plotly = _package_file("plotly", "package_data/plotly.min.js").read_text(encoding="utf-8")
    own = (_ASSETS / "replay.js").read_text(encoding="utf-8")
    return three, plotly, own


def page(data: dict[str, Any]) -> str:
    """The replay's HTML for :func:`ezr.report.replay_scene.scene`'s ``data``."""
    three, plotly, own = _scripts()
    template = (_ASSETS / "replay.html").read_text(encoding="utf-8")
    payload = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    template = template.replace("@TITLE@", html.escape(data["title"])).replace(
        "@STYLE@", (_ASSETS / "replay.css").read_text(encoding="utf-8")
    )
    parts = {  # in the template's order; each once (the scripts may contain anything)
        "@THREE@": three,
        "@PLOTLY@": plotly,
        "@DATA@": payload,
        "@REPLAY@": own,
    }
    out = []
    rest = template
    for key, value in parts.items():
        before, _, rest = rest.partition(key)
        out += [before, value]
    return "".join([*out, rest])


def write_replay(
    result: SimulationResult,
    path: str | Path,
    *,
    model: mujoco.MjModel | None = None,
    pattern: Pattern | None = None,
    fps: float = DEFAULT_FPS,
) -> Path:
    """Write the replay of a simulated walk to ``path`` (atomically).

    Args:
        result: the simulated walk.
        path: the HTML file to write.
        model: the robot's model (the packaged one of the walk's robot when None).
        pattern: the plan, drawn as a ghost (none when None).
        fps: frames per second of walk; tips and the fall are kept as frames besides.

    Returns:
        ``path``.

    Raises:
        EzrError: the robot's model cannot be loaded or does not fit the walk.
    """
    from ezr.robots.model import load_model

    if model is None:
        model = load_model(robot=result.meta["parameters"]["robot"]["name"])
    text = page(scene(result, model, pattern, fps))
    return write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def _run_pattern(run_dir: Path, iamr_mode: str) -> Path | None:
    """The walk's plan: the folder's ``pattern.npz``, or its mode's (``euler+dcm`` → ``euler``)."""
    for folder in (run_dir, run_dir.parent / iamr_mode):
        if (folder / "pattern.npz").is_file():
            return folder / "pattern.npz"
    return None


def replay_run(run_dir: str | Path, out: str | Path | None = None,
               fps: float = DEFAULT_FPS) -> Path:  # fmt: skip
    """Write the replay of a run folder (``sim.npz``, and its ``pattern.npz`` for the ghost).

    Args:
        run_dir: a folder written by ``ezr simulate`` or one mode's folder of ``ezr compare``
            / ``ezr demo``.
        out: the HTML file (``run_dir/replay.html`` when None).
        fps: frames per second of walk.

    Returns:
        The file written.

    Raises:
        EzrError: ``run_dir`` has no readable ``sim.npz``, or its robot is not known here.
    """
    from ezr.pattern import Pattern
    from ezr.sim.result import SimulationResult

    folder = Path(run_dir)
    if not (folder / "sim.npz").is_file():
        raise EzrError(
            f"run folder {str(folder)!r} has no sim.npz: give a folder written by ezr simulate, "
            "or one mode's folder of ezr compare / ezr demo"
        )
    result = SimulationResult.load(folder / "sim.npz")
    plan = _run_pattern(folder, result.iamr_mode)
    pattern = None if plan is None else Pattern.load(plan)
    target = folder / REPLAY_NAME if out is None else Path(out)
    if target.suffix.lower() not in (".html", ".htm"):
        raise EzrError(f"--out {str(target)!r} must be an .html file")
    return write_replay(result, target, pattern=pattern, fps=fps)
