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

from asvsim.core.io import read_npz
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
    """(header, float rows) of a CSV file; RunFolderError naming the file and the line of a bad row."""
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except UnicodeDecodeError:
        raise RunFolderError(f"{path}: not a text CSV file") from None
    if not rows:
        raise RunFolderError(f"{path}: empty file (no header)")
    header, data = rows[0], np.empty((len(rows) - 1, len(rows[0])))
    for line, row in enumerate(rows[1:], start=2):  # line numbers as an editor shows them
        if len(row) != len(header):
            raise RunFolderError(f"{path}: line {line}: {len(row)} values for {len(header)} columns "
                                 f"({','.join(header)})")
        try:
            data[line - 2] = [float(v) for v in row]
        except ValueError:
            raise RunFolderError(f"{path}: line {line}: not a row of numbers ({','.join(row)})") from None
    return header, data


def _finite(path: Path, header: list[str], data: np.ndarray) -> np.ndarray:
    """``data`` if every value is finite, else RunFolderError naming the line and the column."""
    bad = ~np.isfinite(data)
    if bad.any():
        row, col = (int(v) for v in np.argwhere(bad)[0])
        raise RunFolderError(f"{path}: line {row + 2}: {header[col]} = {data[row, col]} "
                             "(must be a finite number)")
    return data


def read_columns(path: str | Path, columns: tuple[str, ...], finite: tuple[str, ...] = ()) -> np.ndarray:
    """(rows, len(columns)) of the CSV file ``path``, by column name; the ``finite`` ones must be."""
    path = _need(Path(path), "not a finished trial folder")
    header, data = _table(path)
    missing = [c for c in columns + finite if c not in header]
    if missing:
        raise RunFolderError(f"{path}: no column {missing[0]!r} (need {', '.join(columns)})")
    _finite(path, list(finite), data[:, [header.index(c) for c in finite]])
    return data[:, [header.index(c) for c in columns]]


def _need(path: Path, what: str) -> Path:
    if not path.is_file():
        raise RunFolderError(f"{path}: not found ({what})")
    return path


def read_waypoints(folder: str | Path) -> Waypoints | None:
    """The run's waypoints.csv, or None when the run has none; RunFolderError naming the line
    of a value that is not finite or a plan/sample index that is not a whole number >= 0."""
    path = Path(folder) / "waypoints.csv"
    if not path.is_file():
        return None
    header, data = _table(path)
    if tuple(header) != WAYPOINT_COLUMNS:
        raise RunFolderError(f"{path}: columns {','.join(header)}; expected {','.join(WAYPOINT_COLUMNS)}")
    _finite(path, header, data)
    index = data[:, :2]
    bad = (index < 0) | (index != np.round(index))
    if bad.any():
        row, col = (int(v) for v in np.argwhere(bad)[0])
        raise RunFolderError(f"{path}: line {row + 2}: {header[col]} = {index[row, col]:g} "
                             "(must be a whole number >= 0)")
    return Waypoints(index[:, 0].astype(int), index[:, 1].astype(int), data[:, 2:4])


def read_snapshots(folder: str | Path) -> Snapshots:
    """The run's replay.npz."""
    path = _need(Path(folder) / "replay.npz",
                 "the trial stored no replay snapshots: run it again with figures (no --no-figures)")
    names = tuple(Snapshots.__dataclass_fields__)
    arrays = read_npz(path, names, RunFolderError)
    return Snapshots(**{name: arrays[name] for name in names})


def _depth_range(model_npz: Path) -> tuple[float, float] | None:
    """(min, max) [m] of the true depth in model.npz, or None without one."""
    if not model_npz.is_file():
        return None
    truth = read_npz(model_npz, (), RunFolderError).get("truth", np.empty(0))
    truth = truth[np.isfinite(truth)]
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
        try:
            summary = json.loads(summary_path.read_text(encoding="utf-8"))
        except ValueError as exc:  # not JSON, or not UTF-8 text
            raise RunFolderError(f"{summary_path}: not a JSON summary ({exc})") from None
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
