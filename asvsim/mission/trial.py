"""A trial's records and its output folder.

Folder layout (``asvsim trial --out DIR``)::

    config.toml    the resolved TrialConfig (loads back to an equal config)
    metrics.csv    one row per sample (SOGP update): METRICS_COLUMNS
    samples.csv    one row per ping, dropouts included: SAMPLES_COLUMNS
    model.npz      final mean/variance maps on the evaluation grid, truth, BV set, hyperparameters, path
    figures/       truth.png, prediction.png, variance.png, path.png, mse.png
    summary.json   written last: the figures of the run (SUMMARY_VARYING keys depend on the machine)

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
from pathlib import Path

import numpy as np

from asvsim._version import __version__
from asvsim.core.config import dumps_toml, to_mapping
from asvsim.core.fingerprint import code_fingerprint
from asvsim.core.io import atomic_write_csv, atomic_write_json, atomic_write_npz, atomic_write_text
from asvsim.core.lock import make_partial, remove_abandoned
from asvsim.mission.scoring import MapScorer
from asvsim.world.catalogue import World

METRICS_COLUMNS = ("sample", "sim_time_s", "distance_m", "mse", "nmse", "mean_var", "n_bv", "reestimated")
SAMPLES_COLUMNS = ("ping", "sample", "time_s", "x_true", "y_true", "x_est", "y_est",
                   "depth_measured", "depth_true")
#: summary.json keys whose values depend on the machine's speed (wall clock); with
#: ``planning.replan_charge = "wall"`` on the MuJoCo platform the whole run does.
SUMMARY_VARYING = ("wall_time_s", "real_time_factor", "replan_wall_s")
#: Every file of a finished trial folder (figures only when asked for).
TRIAL_FILES = ("config.toml", "summary.json", "metrics.csv", "samples.csv", "model.npz")
FIGURE_FILES = ("figures/truth.png", "figures/prediction.png", "figures/variance.png",
                "figures/path.png", "figures/mse.png")


class RunFolder:
    """Context manager: ``path`` is a temporary sibling of ``out_dir``, renamed to it on success.

    ``out_dir`` must not exist, or be an empty directory. The sibling's name records its owner
    (host, pid, start time: :func:`asvsim.core.lock.make_partial`), so the one a killed run
    leaves is removed by the next run into the same parent folder, and only once its owner is
    gone.
    """

    def __init__(self, out_dir: str | Path):
        self.final = Path(out_dir)
        if self.final.exists() and (not self.final.is_dir() or any(self.final.iterdir())):
            raise FileExistsError(f"{self.final}: output directory exists and is not empty "
                                  "(choose another --out or remove it)")
        self.path: Path | None = None

    def __enter__(self) -> "RunFolder":
        parent = self.final.absolute().parent
        parent.mkdir(parents=True, exist_ok=True)
        remove_abandoned(parent)  # what killed runs into this folder left (owner gone)
        self.path = make_partial(parent / self.final.name)
        return self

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
    """Collects pings, per-sample metrics and planning events of one trial on ``world``."""

    def __init__(self, world: World):
        self.world = world
        self.pings: list[tuple] = []
        self.metrics: list[tuple] = []
        self.reestimation_samples: list[int] = []
        self.refit_infos: list[dict] = []
        self.replans = 0
        self.replan_samples: list[int] = []
        self.replan_wall_s = 0.0
        self.replan_charged_s = 0.0
        self._scorer = MapScorer(world.eval_grid.points)
        self._frame = None

    def truth(self, sample_index: int) -> np.ndarray:
        """Truth at the evaluation nodes in the frame of sample ``sample_index`` (0-based)."""
        return self.world.eval_grid.values(self.world.truth(sample_index))

    def ping(self, ping, sample_index: int | None) -> None:
        """Record a ping; ``sample_index`` (0-based) if it became a sample, None for a dropout."""
        self.pings.append((len(self.pings) + 1, 0 if sample_index is None else sample_index + 1,
                           ping.time, ping.true_x, ping.true_y, ping.est_x, ping.est_y,
                           ping.measured, ping.true_depth))

    def sample(self, model, platform, reestimated: bool) -> None:
        """Score ``model`` after a sample on the evaluation grid."""
        n = len(self.metrics) + 1
        frame = self.world.field.frame_index(n - 1)
        if frame != self._frame:
            self._scorer.set_truth(self.truth(n - 1))
            self._frame = frame
        mse, nmse, mean_var = self._scorer.score(model)
        self.metrics.append((n, platform.time, platform.distance_m, mse, nmse, mean_var,
                             model.n_bv, int(reestimated)))
        if reestimated:
            self.reestimation_samples.append(n)

    def refit(self, info: dict) -> None:
        self.refit_infos.append(info)

    def replan(self, samples: int, wall_s: float, charged_s: float) -> None:
        """A plan made after ``samples`` samples, taking ``wall_s`` of compute, charged ``charged_s``."""
        self.replan_samples.append(samples)
        self.replans += 1
        self.replan_wall_s += wall_s
        self.replan_charged_s += charged_s

    def summary(self, cfg, model, wall_time_s: float) -> dict:
        """summary.json's content (see the module docstring)."""
        last = self.metrics[-1] if self.metrics else (0, 0.0, 0.0, math.nan, math.nan, math.nan, 0, 0)
        sim_time = self.pings[-1][2] if self.pings else 0.0
        sim_time = max(sim_time, last[1])
        kernel = model.kernel
        return {
            "world": cfg.world, "planner": cfg.planner, "platform": cfg.platform, "seed": cfg.seed,
            "rho0": cfg.rho0, "capacity": cfg.capacity,
            "samples": len(self.metrics), "pings": len(self.pings),
            "dropouts": sum(1 for p in self.pings if p[1] == 0),
            "final_mse": last[3], "final_nmse": last[4], "final_mean_var": last[5],
            "distance_m": last[2], "sim_time_s": sim_time,
            "wall_time_s": wall_time_s,
            "real_time_factor": sim_time / wall_time_s if wall_time_s > 0 else math.nan,
            "hyperparameters": {"signal_var": kernel.signal_var,
                                "lengthscales_m": kernel.lengthscales.tolist(),
                                "noise_var": model.noise_var,
                                "prior_mean_m": model.prior_mean,
                                "log_params": kernel.log_params.tolist() + [math.log(model.noise_var)]},
            "reestimations": len(self.reestimation_samples),
            "reestimation_samples": list(self.reestimation_samples),
            "replans": self.replans, "replan_wall_s": self.replan_wall_s,
            "replan_charged_s": self.replan_charged_s, "n_bv": model.n_bv,
            "eval_nodes": int(self.world.eval_grid.points.shape[0]),
            "asvsim_version": __version__, "code_fingerprint": code_fingerprint(),
            "status": "complete",
        }


def write_outputs(folder: Path, cfg, world: World, recorder: Recorder, model, summary: dict,
                  figures: bool = True) -> None:
    """Write every file of the trial into ``folder``; summary.json last."""
    atomic_write_text(folder / "config.toml", dumps_toml(to_mapping(cfg)))
    atomic_write_csv(folder / "metrics.csv", METRICS_COLUMNS, recorder.metrics)
    atomic_write_csv(folder / "samples.csv", SAMPLES_COLUMNS, recorder.pings)
    grid = world.eval_grid
    mean, var = model.predict(grid.points)
    truth = recorder.truth(max(len(recorder.metrics) - 1, 0))
    pings = np.array([p[2:7] for p in recorder.pings], dtype=float).reshape(-1, 5)
    maps = {"mean": grid.to_map(mean), "var": grid.to_map(var), "truth": grid.to_map(truth)}
    atomic_write_npz(folder / "model.npz", x=grid.x, y=grid.y, **maps,
                     bv_inputs=model.bv_inputs, bv_targets=model.bv_targets,
                     signal_var=model.kernel.signal_var, lengthscales=model.kernel.lengthscales,
                     noise_var=model.noise_var, prior_mean=model.prior_mean,
                     path_true=pings[:, 1:3], path_est=pings[:, 3:5])
    if figures:
        from asvsim.mission.figures import draw_trial_figures  # matplotlib only when figures are asked for

        draw_trial_figures(folder / "figures", grid.x, grid.y, maps, model.bv_inputs, pings[:, 1:3],
                           np.array(recorder.metrics, dtype=float).reshape(-1, len(METRICS_COLUMNS)),
                           title=f"{cfg.world} / {cfg.planner} / {cfg.platform} / seed {cfg.seed}")
    atomic_write_json(folder / "summary.json", summary)
