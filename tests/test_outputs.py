"""A pattern's output folder: the same files with the figure worker or without, and none
at all when a figure or the planning fails."""

import hashlib

import numpy as np
import pytest

from ezr.pipeline import multibody_check, plan_pattern, with_multibody
from ezr.report import plots, side_by_side
from ezr.report.outputs import PatternFiles, write_pattern_outputs
from ezr.report.render import save_snapshot_strip
from ezr.report.side_by_side import FigureWorker


@pytest.fixture(scope="module")
def checked(default_config):
    pattern = plan_pattern(default_config.replace(gait={"steps": 2}))
    mb, _ = multibody_check(pattern)
    return with_multibody(pattern, mb)


def _digests(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.iterdir()}


def test_the_worker_writes_the_files_written_here(checked, tmp_path, monkeypatch):
    beside = write_pattern_outputs(checked, tmp_path / "beside", {"a": 1})
    monkeypatch.setattr(side_by_side, "_cpus", lambda: 1)  # every figure here, in turn
    here = write_pattern_outputs(checked, tmp_path / "here", {"a": 1})
    assert [p.name for p in beside] == [p.name for p in here]
    assert {p.name for p in beside} == {
        "pattern_time.png", "pattern_xy.png", "joints.png", "multibody_zmp.png",
        "pattern.npz", "pattern.csv", "snapshots.png", "metrics.json",
    }  # fmt: skip
    assert _digests(tmp_path / "beside") == _digests(tmp_path / "here")


def _broken_figure(pattern, path):
    raise RuntimeError("a figure that fails")


def test_a_failing_figure_leaves_no_folder(checked, tmp_path, monkeypatch):
    monkeypatch.setattr(plots, "plot_pattern_xy", _broken_figure)  # before the fork
    with pytest.raises(RuntimeError, match="a figure that fails"):
        write_pattern_outputs(checked, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_a_failure_after_the_plan_leaves_no_folder(checked, tmp_path):
    with pytest.raises(ValueError, match="the check failed"):
        with FigureWorker() as worker, PatternFiles(tmp_path / "out", worker) as files:
            files.planned(checked)  # figures queued in the worker
            raise ValueError("the check failed")
    assert not (tmp_path / "out").exists()


def test_the_snapshot_strip_places_its_frames_pixel_for_pixel(tmp_path):
    import matplotlib.image

    frames = [np.full((20, 16, 3), 40 * k, dtype=np.uint8) for k in range(3)]
    save_snapshot_strip(frames, [0.0, 0.5, 1.0], tmp_path / "s.png", "title")
    image = (matplotlib.image.imread(tmp_path / "s.png")[..., :3] * 255).round()
    gap = 2  # max(16 // 20, 2)
    assert image.shape[1] == 3 * 16 + 2 * gap
    bottom = image[-20:]  # the frames fill the strip's lower edge
    for k in range(3):
        x = k * (16 + gap)
        assert np.all(bottom[:, x : x + 16] == 40 * k)
    assert np.all(bottom[:, 16 : 16 + gap] == 255)


def test_frames_without_shadows_are_rendered_without_a_shadow_map_and_are_the_same():
    import mujoco

    from ezr.report.render import render_poses, side_camera
    from ezr.robots.model import load_model

    model = load_model(robot="mari3")
    shadow_map = model.vis.quality.shadowsize
    [frame] = render_poses(model, model.qpos0[None], width=64, height=80, shadows=False)
    assert model.vis.quality.shadowsize == shadow_map  # the caller's model as it was
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    com = data.subtree_com[1]
    with mujoco.Renderer(model, height=80, width=64) as renderer:  # the shadow map allocated
        renderer.update_scene(data, camera=side_camera([com[0], com[1], 0.9 * com[2]],
                                                       distance=4.0 * com[2]))  # fmt: skip
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        assert np.array_equal(frame, renderer.render())


def test_a_comparison_whose_figure_fails_leaves_no_folder(default_config, tmp_path, monkeypatch):
    """The comparison's figures are drawn in the worker while it goes on; one that fails
    fails the whole job, and nothing of it is left."""
    from ezr.report import sim_plots
    from ezr.workflows import compare

    monkeypatch.setattr(sim_plots, "plot_torso", _broken_figure)  # before the fork
    with pytest.raises(RuntimeError, match="a figure that fails"):
        compare(default_config.replace(gait={"steps": 2}), tmp_path / "out", modes=("zero",),
                replay=False)  # fmt: skip
    assert not (tmp_path / "out").exists()


def test_a_figure_drawn_on_a_prepared_one_is_the_same_file(checked, tmp_path, monkeypatch):
    monkeypatch.setattr(plots, "_PREPARED", {})
    draws = (plots.plot_pattern_timeseries, plots.plot_pattern_xy, plots.plot_joints,
             plots.plot_multibody_zmp)  # fmt: skip
    new = [draw(checked, tmp_path / f"new{k}.png") for k, draw in enumerate(draws)]
    plots.prepare_figures(plots.PLAN_LAYOUTS)
    assert sum(map(len, plots._PREPARED.values())) == len(plots.PLAN_LAYOUTS)
    prepared = [draw(checked, tmp_path / f"prepared{k}.png") for k, draw in enumerate(draws)]
    assert sum(map(len, plots._PREPARED.values())) == 1  # the unused plan view
    for a, b in zip(new, prepared, strict=True):
        assert a.read_bytes() == b.read_bytes()


@pytest.mark.parametrize("tight", [False, True])
@pytest.mark.parametrize("transparent", [False, True])
def test_a_png_has_the_pixels_and_metadata_matplotlib_writes(tmp_path, tight, transparent):
    from PIL import Image

    def figure():
        fig, ax = plots.new_figure(figsize=(3.0, 2.0))
        ax.plot([0.0, 1.0], [0.0, 2.0], label="x [m]")
        ax.legend(loc="upper left")
        if transparent:
            fig.patch.set_alpha(0.0)
        return fig

    bbox = "tight" if tight else None
    figure().savefig(tmp_path / "mpl.png", format="png", dpi=130, bbox_inches=bbox)
    plots.write_png(figure(), tmp_path / "ezr.png", dpi=130, tight=tight)
    mpl, ours = Image.open(tmp_path / "mpl.png"), Image.open(tmp_path / "ezr.png")
    assert ours.mode == ("RGBA" if transparent else "RGB")  # no alpha where all opaque
    assert mpl.info == ours.info  # the software and dpi
    assert np.array_equal(np.asarray(mpl.convert("RGBA")), np.asarray(ours.convert("RGBA")))
