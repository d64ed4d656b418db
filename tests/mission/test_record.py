"""The boat in 3D: GL backend choice, the scene's geometry, and a recording that changes no output."""

import math

import numpy as np
import pytest

from asvsim.core.gl import choose_gl_backend
from asvsim.errors import RenderError
from asvsim.mission.record import LAND_HEIGHT_M, floor_boxes, yaw_of
from asvsim.world.bathymetry import Bathymetry


def test_the_users_backend_wins():
    env = {"MUJOCO_GL": "osmesa"}
    assert choose_gl_backend(env, {"mujoco": object()}, lambda lib: None) == "osmesa"


@pytest.mark.parametrize("libraries, chosen", [({"EGL", "OSMesa"}, "egl"), ({"OSMesa"}, "osmesa")])
def test_egl_first_then_osmesa(libraries, chosen):
    env = {}
    assert choose_gl_backend(env, {}, lambda lib: lib if lib in libraries else None) == chosen
    assert env["MUJOCO_GL"] == chosen


def test_no_backend_names_what_to_install():
    with pytest.raises(RenderError, match="libegl1.*libosmesa6"):
        choose_gl_backend({}, {}, lambda lib: None)


def test_too_late_once_mujoco_is_imported():
    with pytest.raises(RenderError, match="MUJOCO_GL=egl"):
        choose_gl_backend({}, {"mujoco": object()}, lambda lib: lib)


@pytest.mark.parametrize("yaw", [0.0, 0.5, -2.0, math.pi - 1e-9])
def test_yaw_of_a_heading_quaternion(yaw):
    assert yaw_of((math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))) == pytest.approx(yaw)


def test_yaw_ignores_roll():
    roll = 0.3   # q = q_yaw(0.7) * q_roll(0.3)
    cy, sy, cr, sr = math.cos(0.35), math.sin(0.35), math.cos(roll / 2), math.sin(roll / 2)
    assert yaw_of((cy * cr, cy * sr, sy * sr, sy * cr)) == pytest.approx(0.7)


def test_floor_slabs_sit_at_the_depth_and_land_stands_above_water():
    x, y = np.arange(4) * 2.0, np.arange(3) * 2.0
    depth = np.array([[1.0, 2.0, 3.0, np.nan], [4.0, 5.0, 6.0, np.nan], [7.0, 8.0, 9.0, np.nan]])
    boxes = floor_boxes(Bathymetry(x, y, depth), cells=10)
    assert len(boxes) == 12
    for (centre, half, rgba), d in zip(boxes, depth.ravel()):
        assert half[:2].tolist() == [1.0, 1.0]                      # one cell each
        if math.isfinite(d):
            assert centre[2] + half[2] == pytest.approx(-d)         # the slab's top is the floor
        else:
            assert centre[2] + half[2] == pytest.approx(LAND_HEIGHT_M)
    assert len(floor_boxes(Bathymetry(np.arange(30.0), np.arange(20.0), np.ones((20, 30))), cells=10)) == 10 * 7




@pytest.mark.slow
def test_recording_renders_the_boat_and_changes_no_output(tmp_path):
    import imageio_ffmpeg

    from asvsim.mission.config import TrialConfig
    from asvsim.mission.record import RECORD_H, RECORD_W
    from asvsim.mission.run import run_trial

    # tests/conftest.py chose the GL backend before mujoco's first import, as the command does.
    video = tmp_path / "boat.mp4"
    cfg = TrialConfig(duration_s=4.0, seed=3)
    run_trial(cfg, tmp_path / "a", progress=False, figures=False, record=video, record_every_s=0.5)
    run_trial(cfg, tmp_path / "b", progress=False, figures=False)
    for name in ("config.toml", "metrics.csv", "samples.csv", "model.npz"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    reader = imageio_ffmpeg.read_frames(str(video))
    meta = next(reader)
    frames = [np.frombuffer(f, np.uint8).reshape(RECORD_H, RECORD_W, 3) for f in reader]
    assert meta["size"] == (RECORD_W, RECORD_H)
    assert len(frames) == 9                                    # t = 0.1 (the first step), 0.5, 1, ..., 4 s
    centre = frames[-1][RECORD_H // 3: 2 * RECORD_H // 3, RECORD_W // 3: 2 * RECORD_W // 3].astype(float)
    assert centre.max() - centre.min() > 100                   # the white hull on the blue water, not a blank


def test_view_needs_a_display(tmp_path, monkeypatch, capsys):
    from asvsim.cli import main
    from asvsim.mission.view import has_display, live_viewer

    assert has_display({"DISPLAY": ":0"}) and has_display({"WAYLAND_DISPLAY": "wayland-0"})
    assert not has_display({})
    with pytest.raises(RenderError, match="--record boat.mp4"), live_viewer(environ={}):
        pass
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", "--duration", "2", "--out", str(tmp_path / "v"), "--quiet"]) == 2
    assert "needs a display" in capsys.readouterr().err
    assert not (tmp_path / "v").exists()


def test_record_needs_the_boat(tmp_path, capsys):
    from asvsim.cli import main

    out = tmp_path / "k"
    assert main(["trial", "--platform", "kinematic", "--samples", "3", "--record", str(tmp_path / "b.mp4"),
                 "--out", str(out), "--quiet"]) == 2
    assert '--record: needs platform = "mujoco"' in capsys.readouterr().err
    assert not out.exists() and not (tmp_path / "b.mp4").exists()
