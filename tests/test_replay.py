"""The browser replay: its arrays against the simulation, and the page in a real browser.

The browser tests open the file from disk in headless Chromium (Debian's ``chromium``
package, which ``make test`` installs where it can; ``EZR_CHROMIUM`` names another binary)
through Playwright, with every request that is not the file itself refused.
"""

from __future__ import annotations

import base64
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

import ezr.walk as walk
from ezr.errors import EzrError
from ezr.params import Config
from ezr.report.replay import page, replay_run, write_replay
from ezr.report.replay_scene import frame_indices, scene
from ezr.robots.model import load_model
from ezr.sim.perturb import Perturbation
from ezr.sim.result import ZMP_EDGE_BAND_M, SimulationResult


def _f32(text: str, shape: tuple[int, ...]) -> np.ndarray:
    return np.frombuffer(base64.b64decode(text), dtype="<f4").reshape(shape)


@pytest.fixture(scope="module")
def straight() -> walk.Walk:
    return walk.run(Config().replace(gait={"steps": 2}))


@pytest.fixture(scope="module")
def pushed() -> walk.Walk:
    """A 4-step walk pushed sideways at mid single support: it tips, then falls."""
    push = Perturbation.from_dict({"push_force_n": 150.0, "push_direction_deg": 90.0})
    done = walk.run(Config().replace(gait={"steps": 4}), perturb=push)
    assert done.result.fell
    return done


def _tips(result: SimulationResult) -> np.ndarray:
    on_edge = np.nan_to_num(result.zmp_margin, nan=np.inf) <= ZMP_EDGE_BAND_M
    return np.flatnonzero(np.diff(on_edge.astype(int), prepend=0) == 1)


def test_frames_keep_every_tip_and_the_fall(pushed: walk.Walk) -> None:
    result = pushed.result
    idx = frame_indices(result.t, result.zmp_margin, 30.0, result.fall_time)
    tips = _tips(result)
    assert len(tips) > 0
    assert set(tips) <= set(idx)
    assert np.searchsorted(result.t, result.fall_time) in idx
    assert idx[-1] == len(result.t) - 1
    dt = result.t[1] - result.t[0]
    assert np.diff(result.t[idx]).max() <= 1 / 30.0 + dt + 1e-9  # never slower than the fps


def test_frame_rate_is_checked() -> None:
    t = np.arange(10) * 0.01
    with pytest.raises(EzrError, match="fps=0"):
        frame_indices(t, np.zeros(10), 0, None)


def test_scene_poses_are_the_simulated_ones(straight: walk.Walk) -> None:
    import mujoco

    model = load_model(robot="mari3")
    result = straight.result
    data = scene(result, model, straight.pattern)
    frames = data["frames"]
    idx = frame_indices(result.t, result.zmp_margin, 50.0, result.fall_time)
    assert frames["count"] == len(idx)
    bodies = [model.body(name).id for name in data["bodies"]]
    pos = _f32(frames["body"]["pos"], (len(idx), len(bodies), 3))
    quat = _f32(frames["body"]["quat"], (len(idx), len(bodies), 4))
    ghost = _f32(frames["ghost"]["pos"], (len(idx), len(bodies), 3))
    mj = mujoco.MjData(model)
    for k in (0, len(idx) // 2, len(idx) - 1):
        mj.qpos[:] = result.qpos[idx[k]]
        mujoco.mj_kinematics(model, mj)
        np.testing.assert_allclose(pos[k], mj.xpos[bodies], atol=1e-6)
        np.testing.assert_allclose(quat[k], mj.xquat[bodies], atol=1e-6)
    # The ghost is the plan: its pelvis follows the planned base.
    pelvis = data["bodies"].index("pelvis")
    planned = np.searchsorted(straight.pattern.t, result.t[idx] - 1e-9).clip(
        0, len(straight.pattern) - 1
    )
    np.testing.assert_allclose(ghost[:, pelvis], straight.pattern.base_pos[planned], atol=1e-6)
    assert data["series"]["samples"] == len(result.t)
    assert all(len(base64.b64decode(t["y"])) == 4 * len(result.t) for t in data["series"]["traces"])


def test_scene_refuses_another_robots_model(straight: walk.Walk) -> None:
    with pytest.raises(EzrError, match="not this walk's robot"):
        scene(straight.result, load_model(robot="g1"))


def test_page_is_self_contained(straight: walk.Walk) -> None:
    html = page(scene(straight.result, load_model(robot="mari3")))
    assert html.count("<script") == 4 and "@DATA@" not in html and "@THREE@" not in html
    for remote in ('src="http', "src='http", 'href="http', "import("):
        assert remote not in html.split('<script id="ezr-data"')[1].split("</script>")[1]


def test_view_of_a_run_folder(straight: walk.Walk, tmp_path: Path) -> None:
    straight.result.save(tmp_path / "sim.npz")
    straight.pattern.save(tmp_path / "pattern.npz")
    path = replay_run(tmp_path)
    assert path == tmp_path / "replay.html"
    assert '"ghost":{' in path.read_text(encoding="utf-8")
    with pytest.raises(EzrError, match=r"no sim\.npz"):
        replay_run(tmp_path / "missing")
    with pytest.raises(EzrError, match=r"must be an \.html file"):
        replay_run(tmp_path, tmp_path / "replay.txt")


# --- in a real browser ------------------------------------------------------------------


def _chromium() -> str | None:
    return os.environ.get("EZR_CHROMIUM") or shutil.which("chromium")


@pytest.fixture(scope="module")
def browser() -> Any:
    binary = _chromium()
    if binary is None:
        pytest.skip("no Chromium: install Debian's chromium package (make test does, as root)")
    sync = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
    with sync.sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=binary,
            args=["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                  "--disable-background-networking", "--disable-component-update",
                  "--disable-sync", "--no-first-run"],
        )  # fmt: skip
        yield browser
        browser.close()


class _Page:
    """A replay opened from disk with the network refused, its errors and requests kept."""

    def __init__(self, browser: Any, path: Path) -> None:
        self.context = browser.new_context(viewport={"width": 1200, "height": 700})
        self.requests: list[str] = []
        self.errors: list[str] = []

        def route(r: Any) -> None:
            if r.request.url.startswith("file:"):
                r.continue_()
            else:
                self.requests.append(r.request.url)
                r.abort()

        self.context.route("**/*", route)
        self.page = self.context.new_page()
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.goto(path.resolve().as_uri())
        self.page.wait_for_function("window.ezrReplay && window.ezrReplay.ready", timeout=60_000)
        self.page.wait_for_timeout(400)

    def pixels(self) -> np.ndarray:
        from io import BytesIO

        from PIL import Image

        png = self.page.locator("#scene canvas").screenshot()
        return np.asarray(Image.open(BytesIO(png)).convert("RGB")).astype(float)

    def robot_pixels_near(self, image: np.ndarray, point: list[float], half: int = 25) -> int:
        """Pixels of the robot's colour within ``half`` pixels of a world ``point``."""
        box = self.page.locator("#scene canvas").bounding_box()
        x, y = self.page.evaluate("p => ezrReplay.project(p)", point)
        col, row = round(x - box["x"]), round(y - box["y"])
        patch = image[max(row - half, 0) : row + half, max(col - half, 0) : col + half]
        from matplotlib.colors import rgb_to_hsv

        color = self.page.evaluate("ezrReplay.color")
        rgb = np.array([[int(color[i : i + 2], 16) for i in (1, 3, 5)]], dtype=float)
        hue = rgb_to_hsv(rgb / 255.0)[0, 0]
        # Lit or shaded, the robot's pixels keep its hue (the light is white).
        hsv = rgb_to_hsv(patch / 255.0)
        near = np.abs((hsv[..., 0] - hue + 0.5) % 1.0 - 0.5) < 12 / 360
        return int((near & (hsv[..., 1] > 0.3) & (hsv[..., 2] > 0.15)).sum())


@pytest.mark.slow
def test_replay_draws_the_robot_and_follows_the_slider(
    browser: Any, straight: walk.Walk, tmp_path: Path
) -> None:
    path = write_replay(straight.result, tmp_path / "replay.html", pattern=straight.pattern)
    view = _Page(browser, path)
    page = view.page
    samples = len(straight.result.t)
    lengths = page.evaluate("document.getElementById('plots').data.map(d => d.x.length)")
    assert lengths and set(lengths) == {samples}
    start = view.pixels()
    pelvis = page.evaluate("ezrReplay.bodyPosition(0, 0)")
    assert view.robot_pixels_near(start, pelvis) > 150
    page.focus("#slider")
    page.keyboard.press("End")
    page.wait_for_timeout(400)
    assert page.evaluate("ezrReplay.time()") == pytest.approx(straight.result.t[-1], abs=1e-3)
    end = view.pixels()
    moved = np.abs(end - start).max(axis=-1) > 30
    assert moved.mean() > 0.005, "the picture did not change with the slider"
    last = page.evaluate("ezrReplay.frames() - 1")
    pelvis_end = page.evaluate(f"ezrReplay.bodyPosition({last}, 0)")
    assert view.robot_pixels_near(end, pelvis_end) > 150
    cursor = page.evaluate("document.getElementById('plots').layout.shapes[0].x0")
    assert cursor == pytest.approx(straight.result.t[-1], abs=1e-3)
    assert view.errors == [] and view.requests == []
    view.context.close()


@pytest.mark.slow
def test_replay_shows_the_tip_and_the_fall(browser: Any, pushed: walk.Walk, tmp_path: Path) -> None:
    result = pushed.result
    path = write_replay(result, tmp_path / "replay.html", pattern=pushed.pattern)
    view = _Page(browser, path)
    page = view.page
    times = np.array(page.evaluate("ezrReplay.frameTimes()"))
    tip = float(result.t[_tips(result)[0]])
    assert np.abs(times - tip).min() < 1e-5
    page.evaluate(f"ezrReplay.setTime({tip})")
    assert "edge" in page.locator("#status").inner_text()
    assert page.evaluate("ezrReplay.overlayState()") == {"polygon": True, "zmp": True}
    page.evaluate(f"ezrReplay.setTime({result.fall_time})")
    assert page.locator("#status").inner_text().startswith("FELL")
    assert view.errors == [] and view.requests == []
    view.context.close()


@pytest.mark.slow
def test_live_view_streams_the_running_walk(browser: Any, tmp_path: Path) -> None:
    import threading

    from ezr.report.live import LiveView

    planned = walk.plan(Config().replace(gait={"steps": 2}))
    live = LiveView(port=0, fps=25.0, realtime=True)
    try:
        live.begin(planned.pattern)
        context = browser.new_context(viewport={"width": 1000, "height": 600})
        errors: list[str] = []
        page = context.new_page()
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(live.url)
        page.wait_for_function("window.ezrReplay && window.ezrReplay.ready", timeout=60_000)
        done: dict[str, Any] = {}

        def run() -> None:
            done["result"], _ = walk.simulate(planned.pattern, watch=live)
            live.end(done["result"])

        worker = threading.Thread(target=run)
        worker.start()
        # Frames arrive while the walk runs, and the view keeps to the newest.
        page.wait_for_function("ezrReplay.frames() > 10", timeout=60_000)
        assert worker.is_alive(), "the walk ended before the page saw its frames"
        first = page.evaluate("ezrReplay.time()")
        page.wait_for_function(f"ezrReplay.time() > {first + 0.5}", timeout=60_000)
        worker.join()
        page.wait_for_selector("#status a", timeout=30_000)
        page.click("#status a")
        page.wait_for_function("window.ezrReplay && window.ezrReplay.samples > 0", timeout=60_000)
        assert page.evaluate("ezrReplay.samples") == len(done["result"].t)
        assert errors == []
        context.close()
    finally:
        live.close()


def test_live_view_refuses_a_port_in_use() -> None:
    from ezr.report.live import LiveView

    first = LiveView(port=0)
    port = int(first.url.rsplit(":", 1)[1].strip("/"))
    try:
        with pytest.raises(EzrError, match=f"--port {port}: cannot serve"):
            LiveView(port=port)
    finally:
        first.close()
