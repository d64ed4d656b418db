"""``asvsim replay``: frames from a run folder alone, their content, and the decoded gif / mp4."""

import csv
import math
import shutil

import numpy as np
import pytest

from asvsim.cli import main
from asvsim.errors import ConfigError, RunFolderError
from asvsim.mission.config import TrialConfig
from asvsim.mission.replay import (
    FRAME_H,
    FRAME_W,
    REPLAY_EVERY,
    ReplayFigure,
    frame_samples,
    write_frames,
)
from asvsim.mission.run import run_trial
from asvsim.mission.runfolder import WAYPOINT_COLUMNS, Run, read_waypoints

#: Two plans written by hand (issue 15's waypoints.csv): 3 waypoints at sample 0, 2 at sample 25.
PLANS = [(0, 0, -20.0, -10.0), (0, 0, 10.0, 30.0), (0, 0, 40.0, -5.0), (1, 25, 0.0, 0.0), (1, 25, -30.0, 20.0)]


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("replay") / "run"
    cfg = TrialConfig(platform="kinematic", samples=45, capacity=15, eval_max_nodes=500, seed=1)
    run_trial(cfg, out, progress=False, figures=False, replay=True)
    with open(out / "waypoints.csv", "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(WAYPOINT_COLUMNS)
        writer.writerows((p, s, x, y, 34.0, -117.8) for p, s, x, y in PLANS)
    return out


@pytest.fixture(scope="module")
def figure(run_folder):
    return ReplayFigure(Run.load(run_folder))


def test_frames_fall_every_k_samples_and_on_the_last():
    assert frame_samples(45, 20) == [20, 40, 45]
    assert frame_samples(30, 10) == [10, 20, 30]
    assert frame_samples(5, 20) == [5]
    assert frame_samples(0, 10) == []
    with pytest.raises(ConfigError, match="--every"):
        frame_samples(10, 0)


def test_the_current_plan_is_the_last_made_by_then(run_folder):
    wp = read_waypoints(run_folder)
    np.testing.assert_array_equal(wp.current(24), [[-20, -10], [10, 30], [40, -5]])
    np.testing.assert_array_equal(wp.current(25), [[0, 0], [-30, 20]])


def test_a_frame_shows_the_run_up_to_its_sample(run_folder, figure):
    run = figure.run
    with open(run_folder / "samples.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    for sample in (20, 30, 45):
        frame = figure.show(sample)
        assert frame.shape == (FRAME_H, FRAME_W, 3) and frame.dtype == np.uint8
        upto = next(i for i, r in enumerate(rows) if int(r["sample"]) == sample)
        track = np.array([(float(r["x_true"]), float(r["y_true"])) for r in rows[:upto + 1]])
        np.testing.assert_array_equal(np.column_stack(figure.track.get_data()), track)
        snap = run.snapshots
        i = max(j for j, s in enumerate(snap.samples) if s <= sample)          # the latest map by then
        np.testing.assert_array_equal(figure.mean_mesh.get_array().reshape(snap.mean[i].shape), snap.mean[i])
        np.testing.assert_array_equal(np.column_stack(figure.bv.get_data()), snap.bv_inputs[i, :snap.n_bv[i]])
        plan = [[-20, -10], [10, 30], [40, -5]] if sample < 25 else [[0, 0], [-30, 20]]
        np.testing.assert_array_equal(np.column_stack(figure.waypoints.get_data()), plan)
        assert figure.cursor.get_xdata()[0] == sample
    assert figure.replan_samples().tolist() == [0, 25]                         # from waypoints.csv


def test_gif_decodes_to_the_expected_frames(run_folder, tmp_path):
    """End to end, through the command."""
    from PIL import Image

    assert main(["replay", str(run_folder), "--out", str(tmp_path / "r.gif"), "--fps", "5", "--every", "20"]) == 0
    with Image.open(tmp_path / "r.gif") as gif:
        assert gif.n_frames == len(frame_samples(45, 20)) == 3
        assert gif.size == (FRAME_W, FRAME_H)
        assert gif.info["duration"] == 200                                   # ms per frame at 5 fps
    # The default cadence gives at least one frame per 20 samples (the floor).
    assert len(frame_samples(1128, REPLAY_EVERY)) >= math.ceil(1128 / 20)


def test_mp4_decodes_to_the_expected_frames(run_folder, figure, tmp_path):
    import imageio_ffmpeg

    assert write_frames(figure, frame_samples(45, 15), tmp_path / "r.mp4", fps=10) == 3
    reader = imageio_ffmpeg.read_frames(str(tmp_path / "r.mp4"))
    meta = next(reader)
    frames = [np.frombuffer(f, np.uint8).reshape(FRAME_H, FRAME_W, 3) for f in reader]
    assert meta["size"] == (FRAME_W, FRAME_H) and meta["fps"] == 10
    assert len(frames) == len(frame_samples(45, 15)) == 3
    last = figure.show(45)
    assert np.mean(np.abs(frames[-1].astype(float) - last)) < 6.0              # lossy, but the same picture
    assert not (tmp_path / "r.mp4.tmp").exists() and len(list(tmp_path.iterdir())) == 1


def test_replay_errors_are_one_line_and_name_the_file(run_folder, tmp_path, capsys):
    assert main(["replay", str(run_folder), "--out", str(tmp_path / "r.avi")]) == 2
    assert "--out" in capsys.readouterr().err
    bare = tmp_path / "bare"
    run_trial(TrialConfig(platform="kinematic", samples=3, eval_max_nodes=100), bare, progress=False,
              figures=False)
    assert main(["replay", str(bare), "--out", str(tmp_path / "r.gif")]) == 2
    err = capsys.readouterr().err
    assert "replay.npz" in err and len(err.strip().splitlines()) == 1
    broken = tmp_path / "broken"
    shutil.copytree(run_folder, broken)
    (broken / "waypoints.csv").write_text("plan,x,y\n0,1,2\n")
    with pytest.raises(RunFolderError, match="waypoints.csv: columns plan,x,y"):
        Run.load(broken)
    assert not (tmp_path / "r.gif").exists()


def test_a_junk_replay_npz_or_a_bad_out_is_exit_2_naming_it_and_writes_nothing(run_folder, tmp_path, capsys):
    junk = tmp_path / "junk"
    shutil.copytree(run_folder, junk)
    (junk / "replay.npz").write_text("junk\n")
    junk_model = tmp_path / "junk_model"
    shutil.copytree(run_folder, junk_model)
    (junk_model / "model.npz").write_bytes(b"\x93NUMPY junk")
    out = tmp_path / "r.gif"
    as_dir = tmp_path / "k.gif"
    as_dir.mkdir()
    a_file = tmp_path / "afile"
    a_file.write_text("x\n")
    for run, target, message in (
            (junk, out, f"{junk / 'replay.npz'}: not a readable .npz file (not a zip archive"),
            (junk_model, out, f"{junk_model / 'model.npz'}: not a readable .npz file (not a zip archive"),
            (run_folder, as_dir, f"{as_dir}: is a directory, not a file (choose another --out)"),
            (run_folder, a_file / "r.gif", f"{a_file / 'r.gif'}: cannot create the output file ({a_file} is a file)")):
        assert main(["replay", str(run), "--out", str(target)]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith(f"asvsim replay: error: {message}") and len(err.splitlines()) == 1, err
        assert ".tmp" not in err and "pickled" not in err
    assert not out.exists() and not list(as_dir.iterdir()) and a_file.read_text() == "x\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "junk", "junk_model", "k.gif"]
