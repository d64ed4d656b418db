"""Reading a finished run folder back (for replay and report): the files of asvsim.mission.trial.

waypoints.csv (written by the mission when it records its plans) has the columns
WAYPOINT_COLUMNS, one row per planned waypoint; sample_index is the number of samples
absorbed when that plan was made. It is optional here: a run without it replays without plans.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from asvsim.errors import RunFolderError

WAYPOINT_COLUMNS = ("plan_index", "sample_index", "x_m", "y_m", "lat_deg", "lon_deg")


@dataclass(frozen=True)
class Waypoints:
    """The plans of a run: plan_index (w,), sample_index (w,) and xy (w, 2) [m, ENU] per waypoint."""

    plan_index: np.ndarray
    sample_index: np.ndarray
    xy: np.ndarray

    def current(self, sample: int) -> np.ndarray:
        """(k, 2) [m]: the waypoints of the last plan made with at most ``sample`` samples absorbed."""
        made = self.sample_index <= sample
        if not made.any():
            return np.empty((0, 2))
        plan = self.plan_index[made].max()
        return self.xy[self.plan_index == plan]


@dataclass(frozen=True)
class Snapshots:
    """replay.npz (asvsim.mission.snapshots): maps and BV sets at ``samples``."""

    x: np.ndarray
    y: np.ndarray
    samples: np.ndarray
    mean: np.ndarray
    var: np.ndarray
    n_bv: np.ndarray
    bv_inputs: np.ndarray
    replan_samples: np.ndarray

    def index_at(self, sample: int) -> int:
        """The latest snapshot taken at or before ``sample`` (the first one before any)."""
        return max(int(np.searchsorted(self.samples, sample, side="right")) - 1, 0)

    def bv_at(self, i: int) -> np.ndarray:
        """(n_bv, 2) [m]: the BV inputs of snapshot ``i``."""
        return self.bv_inputs[i, :int(self.n_bv[i])]


def _table(path: Path) -> tuple[list[str], np.ndarray]:
    """(header, float rows) of a CSV file."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise RunFolderError(f"{path}: empty file (no header)")
    try:
        data = np.array(rows[1:], dtype=float).reshape(-1, len(rows[0]))
    except ValueError as exc:
        raise RunFolderError(f"{path}: not a table of numbers ({exc})") from None
    return rows[0], data


def _need(path: Path, what: str) -> Path:
    if not path.is_file():
        raise RunFolderError(f"{path}: not found ({what})")
    return path


def read_waypoints(folder: str | Path) -> Waypoints | None:
    """The run's waypoints.csv, or None when the run has none."""
    path = Path(folder) / "waypoints.csv"
    if not path.is_file():
        return None
    header, data = _table(path)
    if tuple(header) != WAYPOINT_COLUMNS:
        raise RunFolderError(f"{path}: columns {','.join(header)}; expected {','.join(WAYPOINT_COLUMNS)}")
    return Waypoints(data[:, 0].astype(int), data[:, 1].astype(int), data[:, 2:4])


def read_snapshots(folder: str | Path) -> Snapshots:
    """The run's replay.npz."""
    path = _need(Path(folder) / "replay.npz",
                 "the trial stored no replay snapshots: run it again with figures (no --no-figures)")
    with np.load(path) as z:
        try:
            return Snapshots(**{name: z[name] for name in Snapshots.__dataclass_fields__})
        except KeyError as exc:
            raise RunFolderError(f"{path}: missing array {exc}") from None


def _depth_range(model_npz: Path) -> tuple[float, float] | None:
    """(min, max) [m] of the true depth in model.npz, or None without one."""
    if not model_npz.is_file():
        return None
    with np.load(model_npz) as z:
        truth = z["truth"][np.isfinite(z["truth"])] if "truth" in z.files else np.empty(0)
    return (float(truth.min()), float(truth.max())) if truth.size else None


@dataclass(frozen=True)
class Run:
    """A finished run folder: summary.json, metrics.csv and samples.csv as arrays, its snapshots,
    (optionally) its waypoints, and the true depth range [m] of model.npz (None without it)."""

    folder: Path
    summary: dict
    metrics: np.ndarray
    samples: np.ndarray
    snapshots: Snapshots
    waypoints: Waypoints | None
    depth_range: tuple[float, float] | None = None

    @classmethod
    def load(cls, folder: str | Path) -> Run:
        folder = Path(folder)
        if not folder.is_dir():
            raise RunFolderError(f"{folder}: not a run folder (no such directory)")
        summary_path = _need(folder / "summary.json", "not a finished trial folder")
        summary = json.loads(summary_path.read_text())
        _, metrics = _table(_need(folder / "metrics.csv", "not a finished trial folder"))
        _, samples = _table(_need(folder / "samples.csv", "not a finished trial folder"))
        return cls(folder, summary, metrics, samples, read_snapshots(folder), read_waypoints(folder),
                   _depth_range(folder / "model.npz"))

    def track(self, sample: int) -> np.ndarray:
        """(k, 2) [m]: the true positions of the pings up to the one that became ``sample``."""
        s = self.samples
        upto = np.flatnonzero(s[:, 1] == sample)
        end = int(upto[0]) + 1 if len(upto) else (len(s) if sample >= self.metrics.shape[0] else 0)
        return s[:end, 3:5]
