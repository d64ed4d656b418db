"""``asvsim replay RUN --out FILE.mp4|FILE.gif``: the survey unfolding, from a finished run folder alone.

Each frame shows, after sample n: the predicted mean map (the latest snapshot of
replay.npz at or before n) with the true track so far, the current plan's waypoints
(waypoints.csv, when the run has it) and the BV points; the predictive standard deviation
map; and the NMSE curve (log axis) with a cursor at n, grey lines at the accepted
re-estimations and triangles at the re-plans. Nothing is simulated again.

Frames are taken every ``every`` samples (and at the last one); the figure is drawn once and
its artists updated, so a frame costs one canvas draw.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from asvsim.core.io import check_out_file
from asvsim.errors import ConfigError, RunFolderError
from asvsim.mission.figures import (
    BV_STYLE,
    DEPTH_CMAP,
    DEPTH_LABEL,
    SD_CMAP,
    SD_LABEL,
    START_STYLE,
    TRACK_STYLE,
    WAYPOINT_STYLE,
    draw_map,
    mark_events,
    sd_map,
)
from asvsim.mission.runfolder import Run
from asvsim.mission.video import VideoWriter, video_kind

#: Frame size [px]: multiples of 16, so mp4 encodes it unscaled.
FRAME_W, FRAME_H, FRAME_DPI = 1024, 576, 80
#: Samples between frames by default (the issue asks for at least one per 20 samples).
REPLAY_EVERY = 10


def frame_samples(n_samples: int, every: int) -> list[int]:
    """The sample counts shown: every ``every``-th sample and the last one."""
    if every < 1:
        raise ConfigError(f"--every: must be >= 1, got {every}")
    shown = list(range(every, n_samples + 1, every))
    if n_samples and (not shown or shown[-1] != n_samples):
        shown.append(n_samples)
    return shown


class ReplayFigure:
    """The replay's figure for ``run``, updated in place by :meth:`show`."""

    def __init__(self, run: Run):
        self.run = run
        snaps = run.snapshots
        self.fig = Figure(figsize=(FRAME_W / FRAME_DPI, FRAME_H / FRAME_DPI), dpi=FRAME_DPI)
        FigureCanvasAgg(self.fig)
        grid = self.fig.add_gridspec(2, 2, height_ratios=(2.2, 1.0))
        self.ax_mean, self.ax_sd = self.fig.add_subplot(grid[0, 0]), self.fig.add_subplot(grid[0, 1])
        self.ax_curve = self.fig.add_subplot(grid[1, :])
        # The truth's depth range, as in the trial figures (the early maps may overshoot it).
        finite = snaps.mean[np.isfinite(snaps.mean)]
        lo, hi = run.depth_range or ((float(finite.min()), float(finite.max())) if finite.size else (None, None))
        sd_hi = float(np.nanmax(sd_map(snaps.var))) if np.isfinite(snaps.var).any() else None
        self.mean_mesh = draw_map(self.fig, self.ax_mean, snaps.x, snaps.y, snaps.mean[0],
                                  f"predicted {DEPTH_LABEL}", DEPTH_CMAP, lo, hi)
        self.sd_mesh = draw_map(self.fig, self.ax_sd, snaps.x, snaps.y, sd_map(snaps.var[0]), SD_LABEL,
                                SD_CMAP, 0.0, sd_hi)
        self.track = self.ax_mean.plot([], [], label="path (true)", **TRACK_STYLE)[0]
        self.track_sd = self.ax_sd.plot([], [], **{**TRACK_STYLE, "color": "white"})[0]
        start = run.samples[:1, 3:5]
        self.start = self.ax_mean.plot(start[:, 0], start[:, 1], label="start", **START_STYLE)[0]
        self.bv = self.ax_mean.plot([], [], label="BV points", **BV_STYLE)[0]
        self.waypoints = self.ax_mean.plot([], [], label="current plan", **WAYPOINT_STYLE)[0]
        self.ax_mean.legend(loc="upper right", bbox_to_anchor=(-0.22, 1.0), fontsize=7)
        self.ax_mean.set_title("predicted mean, track, current plan, BV points", fontsize=9)
        self.ax_sd.set_title("predictive standard deviation, track", fontsize=9)
        self._curve_axes()
        s = run.summary
        # The static part of the title goes into the background; only the counts change per frame.
        self.fig.text(0.5, 0.985, f"{s.get('world')} / {s.get('planner')} / {s.get('platform')} / seed {s.get('seed')}",
                      ha="center", va="top", fontsize=10)
        self.title = self.fig.text(0.5, 0.95, "", ha="center", va="top", fontsize=9)
        self.fig.subplots_adjust(left=0.2, right=0.97, top=0.88, bottom=0.1, hspace=0.35, wspace=0.3)
        self._shown = -1
        # Blitting: the axes, ticks, colour bars, legends and curve are drawn once; each frame
        # restores that background and draws only what changes, in this (z) order.
        self._animated = (self.mean_mesh, self.track, self.start, self.bv, self.waypoints, self.sd_mesh,
                          self.track_sd, self.cursor, self.title)
        for artist in self._animated:
            artist.set_animated(True)
        self.fig.canvas.draw()
        self._background = self.fig.canvas.copy_from_bbox(self.fig.bbox)

    def _curve_axes(self) -> None:
        ax, m = self.ax_curve, self.run.metrics
        nmse = m[:, 4]
        ax.plot(m[:, 0], nmse, color="tab:blue", lw=1.0, label="NMSE")
        flat = self.run.summary.get("flat_prior_nmse")
        if isinstance(flat, float) and np.isfinite(flat) and flat > 0:
            ax.axhline(flat, color="black", ls=":", lw=1.0, label="flat prior map")
        positive = nmse[np.isfinite(nmse) & (nmse > 0)]
        if positive.size:
            ax.set_yscale("log")
        mark_events(ax, m)
        replans = self.replan_samples()
        floor = positive.min() if positive.size else 0.0
        ax.plot(replans, np.full(len(replans), floor), "^", color="tab:orange", ms=5, ls="none",
                label=f"re-plans ({len(replans)})")
        self.cursor = ax.axvline(0, color="red", lw=1.2)
        ax.set_xlim(0, max(len(m), 1))
        ax.set_xlabel("samples (grey: hyperparameter re-estimations)")
        ax.set_ylabel("NMSE")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")

    def replan_samples(self) -> np.ndarray:
        """Samples absorbed at each re-plan: waypoints.csv's plans when present, else replay.npz's."""
        wp = self.run.waypoints
        if wp is not None:
            return np.unique(wp.sample_index)
        return self.run.snapshots.replan_samples

    def show(self, sample: int) -> np.ndarray:
        """The frame after ``sample`` samples, as an (h, w, 3) uint8 array."""
        snaps = self.run.snapshots
        i = snaps.index_at(sample)
        if i != self._shown:
            self.mean_mesh.set_array(snaps.mean[i].ravel())
            self.sd_mesh.set_array(sd_map(snaps.var[i]).ravel())
            bv = snaps.bv_at(i)
            self.bv.set_data(bv[:, 0], bv[:, 1])
            self._shown = i
        track = self.run.track(sample)
        for line in (self.track, self.track_sd):
            line.set_data(track[:, 0], track[:, 1])
        if self.run.waypoints is not None:
            wp = self.run.waypoints.current(sample)
            self.waypoints.set_data(wp[:, 0], wp[:, 1])
        self.cursor.set_xdata([sample, sample])
        self.title.set_text(f"sample {sample}: map of {int(snaps.samples[i])}, {len(snaps.bv_at(i))} BV")
        canvas = self.fig.canvas
        canvas.restore_region(self._background)
        for artist in self._animated:
            (artist.axes or self.fig).draw_artist(artist)
        return np.array(canvas.buffer_rgba())[:, :, :3]


def render_replay(run_folder: str | Path, out: str | Path, fps: float = 10.0, every: int = REPLAY_EVERY) -> int:
    """Write the replay of ``run_folder`` to ``out`` (.mp4 or .gif); returns the number of frames."""
    video_kind(out)  # a wrong --out fails before any work
    check_out_file(out)
    run = Run.load(run_folder)
    if not len(run.snapshots.samples):
        raise RunFolderError(f"{run.folder}: the trial took no samples, nothing to replay")
    return write_frames(ReplayFigure(run), frame_samples(run.metrics.shape[0], every), out, fps)


def write_frames(figure: ReplayFigure, samples, out: str | Path, fps: float) -> int:
    """Write ``figure``'s frames after each of ``samples`` to ``out`` (.mp4 / .gif); returns their number."""
    with VideoWriter(out, fps) as video:
        for sample in samples:
            video.add(figure.show(sample))
    return video.frames
