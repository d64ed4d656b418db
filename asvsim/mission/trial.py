"""A trial's records and its output folder.

Folder layout (``asvsim trial --out DIR``)::

    config.toml    the resolved TrialConfig (loads back to an equal config)
    metrics.csv    one row per sample (SOGP update): METRICS_COLUMNS
    samples.csv    one row per ping, dropouts included: SAMPLES_COLUMNS (lat_deg, lon_deg: the
                   estimated position in WGS84, through the world's datum)
    waypoints.csv  one row per planned waypoint of every plan: WAYPOINTS_COLUMNS (plan_index from
                   0; sample_index: samples absorbed when the plan was made; x_m, y_m ENU [m];
                   lat_deg, lon_deg WGS84) -- the waypoints the planner chose, before any detour
    model.npz      final mean/variance maps on the evaluation grid, truth, BV set, hyperparameters, path
    replay.npz     map and BV snapshots for ``asvsim replay`` (asvsim.mission.snapshots; with figures)
    figures/       truth.png, prediction.png, variance.png, path.png, mse.png (asvsim.mission.figures)
    report.html    one offline page: the summary's figures and every figure embedded (with figures)
    summary.json   written last: the figures of the run (SUMMARY_VARYING keys depend on the machine),
                   with the world's datum (lat0, lon0, h0) and the start (x_m, y_m, lat_deg, lon_deg)

config.toml also states the datum and the start in its header comment (they are the world's,
not configuration, so a config loads back equal and a sweep compares like with like).

Metrics after each sample, over the evaluation grid's water nodes (truth = the
frame the sample was taken in): mse = mean (mean - truth)^2 [m^2]; nmse = mse /
var(truth); mean_var = mean predictive (latent) variance [m^2].

The folder is built as a hidden temporary sibling and renamed into place only
after summary.json is written (:class:`RunFolder`); on any error the temporary
folder is removed, so nothing that looks like a finished trial is left behind.
"""

from __future__ import annotations

import math
import os
import shutil
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Self

import numpy as np

from asvsim._version import __version__
from asvsim.core.config import dumps_toml, to_mapping
from asvsim.core.fingerprint import code_fingerprint
from asvsim.core.geo import LocalFrame
from asvsim.core.io import (
    atomic_write_csv,
    atomic_write_json,
    atomic_write_npz,
    atomic_write_text,
    check_out_dir,
)
from asvsim.core.lock import make_partial, remove_abandoned
from asvsim.errors import OutputError
from asvsim.mission.config import UNCERTAINTY_EVERY
from asvsim.mission.scoring import MapScorer
from asvsim.mission.snapshots import MapSnapshots
from asvsim.mission.start import trial_start
from asvsim.sensors.sounder import Ping
from asvsim.world.catalogue import World


@dataclass(frozen=True, slots=True)
class PingRecord:
    """One row of samples.csv: a ping and what the mission made of it.

    number: the ping's count in the trial (1-based); sample: the sample (SOGP update) it became
    (1-based), 0 when it was no sample (no return); ping: the ping as the platform gave it.
    """

    number: int
    sample: int
    ping: Ping

    def row(self) -> tuple:
        """The samples.csv row up to depth_true, in SAMPLES_COLUMNS order (the Recorder adds lat/lon)."""
        p = self.ping
        return (self.number, self.sample, p.time, p.x_true, p.y_true, p.x_est, p.y_est,
                p.depth_measured, p.depth_true)


@dataclass(frozen=True, slots=True)
class SampleMetrics:
    """One row of metrics.csv: the map after a sample (see the module docstring for the metrics).

    sample: 1-based sample count; sim_time_s [s], distance_m [m]: the platform's clock and true
    path length then; mse [m^2], nmse, mean_var [m^2]: the map's scores; n_bv: basis vectors;
    reestimated: whether a re-estimation of the hyperparameters was accepted after this sample;
    replacements: BV replacements since rho's last reset (Algorithm 2), rejected_newcomers
    and removed_redundant: cumulative counts of pings deleted at once and of near-duplicate
    BVs removed (learning.SparseOnlineGP); nlpd, coverage95: the predictive density's mean
    negative log density of the truth and its 95 % interval coverage (mission.scoring), scored
    every ``uncertainty_every`` samples and NaN in between; nlpd_nugget, coverage95_nugget: the
    same with the model's nugget added to the variance (mission.scoring), on the same rows.
    """

    sample: int
    sim_time_s: float
    distance_m: float
    mse: float
    nmse: float
    mean_var: float
    n_bv: int
    reestimated: bool
    replacements: int
    rejected_newcomers: int
    removed_redundant: int
    nlpd: float
    coverage95: float
    nlpd_nugget: float
    coverage95_nugget: float

    def row(self) -> tuple:
        """The metrics.csv row, in METRICS_COLUMNS order (``reestimated`` as 0 / 1)."""
        return (self.sample, self.sim_time_s, self.distance_m, self.mse, self.nmse, self.mean_var,
                self.n_bv, int(self.reestimated), self.replacements, self.rejected_newcomers,
                self.removed_redundant, self.nlpd, self.coverage95, self.nlpd_nugget, self.coverage95_nugget)


#: The metrics of a trial before its first sample (what its summary reports if it took none).
NO_SAMPLE = SampleMetrics(sample=0, sim_time_s=0.0, distance_m=0.0, mse=math.nan, nmse=math.nan,
                          mean_var=math.nan, n_bv=0, reestimated=False, replacements=0,
                          rejected_newcomers=0, removed_redundant=0, nlpd=math.nan, coverage95=math.nan,
                          nlpd_nugget=math.nan, coverage95_nugget=math.nan)
METRICS_COLUMNS = tuple(f.name for f in fields(SampleMetrics))
#: The SampleMetrics scored at the uncertainty cadence, in MapScorer.uncertainty's order.
UNCERTAINTY_FIELDS = ("nlpd", "coverage95", "nlpd_nugget", "coverage95_nugget")
SAMPLES_COLUMNS = ("ping", "sample", "time_s", "x_true", "y_true", "x_est", "y_est",
                   "depth_measured", "depth_true", "lat_deg", "lon_deg")
#: waypoints.csv's columns (read by the replay: keep them as they are).
WAYPOINTS_COLUMNS = ("plan_index", "sample_index", "x_m", "y_m", "lat_deg", "lon_deg")
#: summary.json keys whose values depend on the machine's speed (wall clock); with
#: ``planning.replan_charge = "wall"`` on the MuJoCo platform the whole run does.
SUMMARY_VARYING = ("wall_time_s", "real_time_factor", "replan_wall_s")
#: Every file of a finished trial folder (figures only when asked for).
TRIAL_FILES = ("config.toml", "summary.json", "metrics.csv", "samples.csv", "waypoints.csv", "model.npz")
FIGURE_FILES = ("figures/truth.png", "figures/prediction.png", "figures/variance.png",
                "figures/path.png", "figures/mse.png", "report.html", "replay.npz")


class RunFolder:
    """Context manager: ``path`` is a temporary sibling of ``out_dir``, renamed to it on success.

    ``out_dir`` must not exist, or be an empty directory (:func:`~asvsim.core.io.check_out_dir`,
    on construction, before any work). The sibling's name records its owner (host, pid, start
    time: :func:`asvsim.core.lock.make_partial`), so the one a killed run leaves is removed by
    the next run into the same parent folder, and only once its owner is gone.
    """

    def __init__(self, out_dir: str | Path):
        self.final = check_out_dir(out_dir)
        self.path: Path | None = None

    def __enter__(self) -> Self:
        parent = self.final.absolute().parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
            remove_abandoned(parent)  # what killed runs into this folder left (owner gone)
            self.path = make_partial(parent / self.final.name)
        except OSError as exc:
            raise OutputError(f"{self.final}: cannot create the output directory "
                              f"({exc.strerror or exc})") from None
        return self

    def final_paths(self, paths) -> list[Path]:
        """Where ``paths`` (files under ``path``) are once the folder is renamed into place."""
        return [self.final / Path(p).relative_to(self.path) for p in paths]

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is not None:
            shutil.rmtree(self.path, ignore_errors=True)
            return False
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self.path, 0o777 & ~umask)  # mkdtemp makes it private; a run folder is not
        if self.final.exists():
            self.final.rmdir()  # empty (checked on entry); a non-empty one makes this fail loudly
        os.replace(self.path, self.final)
        return False


class Recorder:
    """Collects pings, per-sample metrics and planning events of one trial on ``world``.

    pings: a PingRecord per ping, dropouts included; metrics: a SampleMetrics per sample;
    snapshots: the replay's map snapshots (None: no replay.npz).
    """

    def __init__(self, world: World, uncertainty_every: int = UNCERTAINTY_EVERY,
                 snapshots: MapSnapshots | None = None, sounder_noise_var: float = 0.0):
        self.world = world
        self.snapshots = snapshots
        self.uncertainty_every = uncertainty_every
        self.sounder_noise_var = sounder_noise_var
        self.sweep_end_sample: int | None = None
        self.flat_prior_nmse = math.nan
        self.pings: list[PingRecord] = []
        self.metrics: list[SampleMetrics] = []
        self.reestimation_samples: list[int] = []
        self.refit_infos: list[dict] = []
        self.replans = 0
        self.replan_samples: list[int] = []
        self.replan_wall_s = 0.0
        self.replan_charged_s = 0.0
        self.plans: list[tuple[int, np.ndarray]] = []
        self._scorer = MapScorer(world.eval_grid.points)
        self._frame = None

    def truth(self, sample_index: int) -> np.ndarray:
        """Truth at the evaluation nodes in the frame of sample ``sample_index`` (0-based)."""
        return self.world.eval_grid.values(self.world.truth(sample_index))

    def ping(self, ping: Ping, sample_index: int | None) -> None:
        """Record a ping; ``sample_index`` (0-based) if it became a sample, None for a dropout."""
        self.pings.append(PingRecord(number=len(self.pings) + 1,
                                     sample=0 if sample_index is None else sample_index + 1, ping=ping))

    def sample(self, model, platform, reestimated: bool) -> None:
        """Score ``model`` after a sample on the evaluation grid."""
        n = len(self.metrics) + 1
        frame = self.world.field.frame_index(n - 1)
        if frame != self._frame:
            self._scorer.set_truth(self.truth(n - 1))
            self._frame = frame
        mse, nmse, mean_var = self._scorer.score(model)
        if n == 1:  # the flat map at the level the model starts from
            self.flat_prior_nmse = self._scorer.flat_nmse(model.prior_mean)
        scores = (self._uncertainty(model) if n % self.uncertainty_every == 0 else (math.nan,) * 4)
        self.metrics.append(SampleMetrics(sample=n, sim_time_s=platform.time, distance_m=platform.distance_m,
                                          mse=mse, nmse=nmse, mean_var=mean_var, n_bv=model.n_bv,
                                          reestimated=bool(reestimated), replacements=model.replacements,
                                          rejected_newcomers=model.rejected_newcomers,
                                          removed_redundant=model.removed_redundant,
                                          **dict(zip(UNCERTAINTY_FIELDS, scores))))
        if reestimated:
            self.reestimation_samples.append(n)
        if self.snapshots is not None:
            self.snapshots.after_sample(n, model)

    def refit(self, info: dict) -> None:
        """A re-estimation attempt (learning.RefitReport.to_dict(): accepted, reason, ...), made
        while absorbing the next sample; kept with that sample's number as ``sample``."""
        self.refit_infos.append({"sample": len(self.metrics) + 1, **info})

    def sweep_end(self, samples: int) -> None:
        """A sweeping planner's first pass ended after ``samples`` samples (later passes ignored)."""
        if self.sweep_end_sample is None:
            self.sweep_end_sample = samples

    def _uncertainty(self, model) -> tuple[float, float, float, float]:
        """UNCERTAINTY_FIELDS of ``model``; its nugget is the fitted noise the sounder's own
        noise variance does not explain."""
        return self._scorer.uncertainty(model, nugget=max(model.noise_var - self.sounder_noise_var, 0.0))

    def final_uncertainty(self, model) -> tuple[float, float, float, float]:
        """UNCERTAINTY_FIELDS of the final model: the last row's if scored there, else scored now."""
        if not self.metrics:
            return (math.nan,) * 4
        last = self.metrics[-1]
        if math.isfinite(last.nlpd):
            return tuple(getattr(last, name) for name in UNCERTAINTY_FIELDS)
        return self._uncertainty(model)

    def plan(self, samples: int, waypoints) -> None:
        """A plan made after ``samples`` samples: its waypoints (k, 2) [m, ENU] as the planner chose them."""
        self.plans.append((samples, np.array(waypoints, dtype=float).reshape(-1, 2)))

    def waypoint_rows(self) -> list[tuple]:
        """waypoints.csv's rows (WAYPOINTS_COLUMNS), every plan in order."""
        rows = [(k, samples, float(x), float(y)) for k, (samples, wps) in enumerate(self.plans) for x, y in wps]
        lat, lon = self._geodetic(np.array([r[2:] for r in rows], dtype=float).reshape(-1, 2))
        return [r + (float(a), float(b)) for r, a, b in zip(rows, lat, lon)]

    def sample_rows(self) -> list[tuple]:
        """samples.csv's rows (SAMPLES_COLUMNS): each ping's, with its estimated position's lat/lon."""
        lat, lon = self._geodetic(self.path("est"))
        return [r.row() + (float(a), float(b)) for r, a, b in zip(self.pings, lat, lon)]

    def _geodetic(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lat, lon) [deg] of ENU points (k, 2) [m] through the world's datum."""
        if len(xy) == 0:
            return np.empty(0), np.empty(0)
        lat, lon, _ = LocalFrame(self.world.datum).to_geodetic(xy[:, 0], xy[:, 1], np.zeros(len(xy)))
        return np.atleast_1d(lat), np.atleast_1d(lon)

    def site(self, cfg) -> dict:
        """summary.json's ``datum`` and ``start`` entries: where the run is on Earth (the start
        as the trial used it, with any kinematic jitter), and ``start_moved_from``: the grid
        centre [m] (x, y) when the world's default start was moved off land from there to the
        nearest water node, else None (config.toml keeps ``start_xy`` unset, so a rerun or a
        resumed sweep resolves the start the same way)."""
        d = self.world.datum
        moved = None if cfg.start_xy is not None else self.world.start_moved_from
        start = trial_start(cfg, self.world)
        lat, lon = self._geodetic(start.reshape(1, 2))
        return {"datum": {"lat0": d.lat0, "lon0": d.lon0, "h0": d.h0},
                "start": {"x_m": float(start[0]), "y_m": float(start[1]),
                          "lat_deg": float(lat[0]), "lon_deg": float(lon[0])},
                "start_moved_from": None if moved is None else moved.tolist()}

    def replan(self, samples: int, wall_s: float, charged_s: float) -> None:
        """A plan made after ``samples`` samples, taking ``wall_s`` of compute, charged ``charged_s``."""
        self.replan_samples.append(samples)
        self.replans += 1
        self.replan_wall_s += wall_s
        self.replan_charged_s += charged_s

    def path(self, which: str) -> np.ndarray:
        """(pings, 2) ping positions [m, ENU]: ``which`` = "true" or "est" (the navigation's)."""
        if which not in ("true", "est"):
            raise ValueError(f"path: which must be 'true' or 'est', got {which!r}")
        xs, ys = f"x_{which}", f"y_{which}"
        return np.array([(getattr(r.ping, xs), getattr(r.ping, ys)) for r in self.pings],
                        dtype=float).reshape(-1, 2)

    def frame_changes(self) -> tuple[int, ...]:
        """Samples after which a dynamic world's new frame began (empty for a static world)."""
        index = [self.world.field.frame_index(i) for i in range(len(self.metrics))]
        return tuple(i for i in range(1, len(index)) if index[i] != index[i - 1])

    def curves(self):
        """The curve figure's data (asvsim.mission.figures.Curves): metrics, flat-prior level, frames."""
        from asvsim.mission.figures import Curves  # matplotlib only when figures are drawn

        return Curves(self.metrics_table(), self.flat_prior_nmse, float(np.var(self.truth(0))),
                      self.frame_changes())

    def metrics_table(self) -> np.ndarray:
        """(samples, len(METRICS_COLUMNS)) array of the metrics rows."""
        return np.array([m.row() for m in self.metrics], dtype=float).reshape(-1, len(METRICS_COLUMNS))

    def summary(self, cfg, model, wall_time_s: float) -> dict:
        """summary.json's content (see the module docstring)."""
        last = self.metrics[-1] if self.metrics else NO_SAMPLE
        sim_time = self.pings[-1].ping.time if self.pings else 0.0
        sim_time = max(sim_time, last.sim_time_s)
        kernel = model.kernel
        final_nlpd, final_coverage, final_nlpd_nugget, final_coverage_nugget = self.final_uncertainty(model)
        return {
            "world": cfg.world, "planner": cfg.planner, "platform": cfg.platform, "seed": cfg.seed,
            "rho0": cfg.rho0, "capacity": cfg.capacity,
            "samples": len(self.metrics), "pings": len(self.pings),
            "dropouts": sum(1 for r in self.pings if r.sample == 0),
            "final_mse": last.mse, "final_nmse": last.nmse, "final_mean_var": last.mean_var,
            "final_nlpd": final_nlpd, "final_coverage95": final_coverage,
            "final_nlpd_nugget": final_nlpd_nugget, "final_coverage95_nugget": final_coverage_nugget,
            "flat_prior_nmse": self.flat_prior_nmse, "sweep_end_sample": self.sweep_end_sample,
            "distance_m": last.distance_m, "sim_time_s": sim_time,
            "wall_time_s": wall_time_s,
            "real_time_factor": sim_time / wall_time_s if wall_time_s > 0 else math.nan,
            "hyperparameters": {"signal_var": kernel.signal_var,
                                "lengthscales_m": kernel.lengthscales.tolist(),
                                "noise_var": model.noise_var,
                                "prior_mean_m": model.prior_mean,
                                "mean_var": kernel.mean_var,
                                "log_params": kernel.log_params.tolist() + [math.log(model.noise_var)]},
            "reestimations": len(self.reestimation_samples),
            "reestimations_attempted": len(self.refit_infos),
            "reestimations_accepted": sum(1 for info in self.refit_infos if info["accepted"]),
            "reestimation_samples": list(self.reestimation_samples),
            "refits": list(self.refit_infos),
            "replans": self.replans, "replan_wall_s": self.replan_wall_s,
            "replan_charged_s": self.replan_charged_s, "n_bv": model.n_bv,
            "eval_nodes": int(self.world.eval_grid.points.shape[0]),
            "asvsim_version": __version__, "code_fingerprint": code_fingerprint(),
            "status": "complete",
            **self.site(cfg),
        }


def _site_comment(summary: dict) -> str:
    """config.toml's header: the datum and the start, as TOML comments."""
    d, s = summary["datum"], summary["start"]
    return (f"# datum: lat0 = {d['lat0']!r}, lon0 = {d['lon0']!r}, h0 = {d['h0']!r} (WGS84 deg, m)\n"
            f"# start: x = {s['x_m']!r} m, y = {s['y_m']!r} m (ENU); lat = {s['lat_deg']!r}, "
            f"lon = {s['lon_deg']!r} deg\n")


def write_outputs(folder: Path, cfg, world: World, recorder: Recorder, model, summary: dict,
                  figures: bool = True) -> None:
    """Write every file of the trial into ``folder``; summary.json last."""
    atomic_write_text(folder / "config.toml", _site_comment(summary) + dumps_toml(to_mapping(cfg)))
    atomic_write_csv(folder / "metrics.csv", METRICS_COLUMNS, (m.row() for m in recorder.metrics))
    atomic_write_csv(folder / "samples.csv", SAMPLES_COLUMNS, recorder.sample_rows())
    atomic_write_csv(folder / "waypoints.csv", WAYPOINTS_COLUMNS, recorder.waypoint_rows())
    grid = world.eval_grid
    mean, var = model.predict(grid.points)
    truth = recorder.truth(max(len(recorder.metrics) - 1, 0))
    path_true = recorder.path("true")
    maps = {"mean": grid.to_map(mean), "var": grid.to_map(var), "truth": grid.to_map(truth)}
    atomic_write_npz(folder / "model.npz", x=grid.x, y=grid.y, **maps,
                     bv_inputs=model.bv_inputs, bv_targets=model.bv_targets,
                     signal_var=model.kernel.signal_var, lengthscales=model.kernel.lengthscales,
                     noise_var=model.noise_var, prior_mean=model.prior_mean,
                     path_true=path_true, path_est=recorder.path("est"))
    if recorder.snapshots is not None:
        if recorder.metrics:
            recorder.snapshots.take(len(recorder.metrics), model)  # the final map, off the cadence too
        atomic_write_npz(folder / "replay.npz", **recorder.snapshots.arrays(recorder.replan_samples))
    if figures:
        from asvsim.mission.figures import draw_trial_figures  # matplotlib only when figures are asked for
        from asvsim.mission.report import write_report
        from asvsim.mission.runfolder import read_waypoints

        waypoints = read_waypoints(folder)
        frame = world.truth(max(len(recorder.metrics) - 1, 0))
        draw_trial_figures(folder / "figures", grid.x, grid.y, maps, model.bv_inputs, path_true,
                           recorder.curves(), title=f"{cfg.world} / {cfg.planner} / {cfg.platform} / seed {cfg.seed}",
                           truth_grid=(frame.x, frame.y, frame.depth),
                           waypoints=None if waypoints is None else waypoints.xy)
        write_report(folder, summary)
    atomic_write_json(folder / "summary.json", summary)
