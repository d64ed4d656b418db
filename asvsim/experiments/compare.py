"""The paper's comparisons, computed from sweep directories (issue 8's README table).

``pass_end`` (folder -> sample) says where a lawnmower trial's sweep ends; the default,
:func:`first_pass_samples`, reads it off the trial's record.

Every figure is per trial first and then summarised over the sweep's trials (mean,
sample s.d., n), and a pairing such as "informative against lawnmower-high" compares
trials of the same world and seed. Nothing is tuned here: each figure is a direct reading of the
stored curves, and a claim that does not hold shows up as such.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

import numpy as np

from planning import polyline_length

from asvsim.experiments.analysis import (group_rows, load_curve, load_results, mean_sd,
                                   samples_to_reach, value_at)


def first_pass_samples(folder: str | Path) -> int:
    """The sample at which a lawnmower trial's first full sweep ends (kinematic platform).

    The mission restarts an exhausted sweep while its budget lasts, so a trial's last
    sample is not its sweep's end. The end is found from the trial's own record: the
    route of its first plan (the planner rebuilt from the trial's config.toml, routed
    around land from the start as the mission does) has length L, and the sweep ends
    at the last ping before the distance travelled exceeds L, i.e. the first sample
    with distance > L - step. Raises ValueError if the trial never got that far.
    """
    from asvsim.core.config import load_toml
    from asvsim.world.geofence import Geofence
    from asvsim.mission.config import TrialConfig
    from asvsim.mission.run import load_trial_world
    from asvsim.mission.loop import build_planner

    folder = Path(folder)
    cfg = load_toml(TrialConfig, folder / "config.toml")
    if not cfg.planner.startswith("lawnmower") or cfg.platform != "kinematic":
        raise ValueError(f"{folder}: first_pass_samples needs a kinematic lawnmower trial")
    world = load_trial_world(cfg)
    start = world.check_start(cfg.start_xy if cfg.start_xy is not None else world.default_start)
    fence = Geofence(world.bathymetry, start)
    waypoints = build_planner(cfg, world, fence).plan(None, start)
    route = np.vstack([start, fence.route(start, waypoints)])
    length = polyline_length(route)
    step = cfg.kinematic.step_m or min(world.bathymetry.dx, world.bathymetry.dy)
    curve = load_curve(folder)
    beyond = np.flatnonzero(curve["distance_m"] > length - step)
    if beyond.size == 0:
        raise ValueError(f"{folder}: trial ended at {curve['distance_m'][-1]:.1f} m, before its "
                         f"sweep ({length:.1f} m): raise its sample budget")
    return int(curve["sample"][beyond[0]])


def _curves(sweepdir: Path, rows: list[dict]) -> dict[tuple, dict]:
    """(world, seed) -> metrics curve of the given trials."""
    return {(r["world"], r["seed"]): load_curve(sweepdir / r["trial_id"]) for r in rows}


def _pass_ends(sweepdir: Path, rows: list[dict], pass_end: Callable) -> dict[tuple, int]:
    """(world, seed) -> the sample at which the lawnmower trial's first sweep ends."""
    return {(r["world"], r["seed"]): pass_end(sweepdir / r["trial_id"]) for r in rows}


def _by_planner(sweepdir: Path, platform: str, rho0: float | None) -> dict[str, list[dict]]:
    """Finished trials of ``platform`` (and ``rho0``) grouped by planner."""
    keep = [r for r in load_results(sweepdir) if r["platform"] == platform
            and (rho0 is None or r["rho0"] == rho0)]
    return {k[0]: v for k, v in group_rows(keep, ("planner",)).items()}


def samples_ratio_vs_lawnmower_high(sweepdir: str | Path, platform: str = "kinematic",
                                    rho0: float = 0.6, informative_dir: str | Path | None = None,
                                    informative_rho0: float | None = None,
                                    pass_end: Callable = first_pass_samples) -> dict:
    """Comparison 1: samples informative needs to reach the NMSE lawnmower-high has when its
    sweep ends, and that count divided by the sweep's sample count, per (world, seed).

    ``informative_dir``: a sweep with longer informative trials (same worlds and seeds) to
    look in, for when informative does not get there within ``sweepdir``'s budget, or with
    other settings; ``informative_rho0`` picks its trials of another rho0. NaN where it
    never gets there; ``reached`` counts where it did.
    """
    sweepdir = Path(sweepdir)
    planners = _by_planner(sweepdir, platform, rho0)
    lh = _curves(sweepdir, planners["lawnmower-high"])
    lh_end = _pass_ends(sweepdir, planners["lawnmower-high"], pass_end)
    inf_dir = Path(informative_dir) if informative_dir is not None else sweepdir
    inf_rho0 = rho0 if informative_rho0 is None else informative_rho0
    inf = _curves(inf_dir, _by_planner(inf_dir, platform, inf_rho0)["informative"])
    per_trial = {}
    for key in sorted(set(lh) & set(inf)):
        n_lh = float(lh_end[key])
        target = value_at(lh[key]["sample"], lh[key]["nmse"], n_lh)
        n_inf = samples_to_reach(inf[key]["sample"], inf[key]["nmse"], target)
        per_trial[key] = {"lh_samples": n_lh, "lh_final_nmse": target,
                          "informative_samples": n_inf, "ratio": n_inf / n_lh,
                          "informative_budget": float(inf[key]["sample"][-1])}
    values = per_trial.values()
    return {"per_trial": per_trial,
            "lh_samples": mean_sd(v["lh_samples"] for v in values),
            "lh_final_nmse": mean_sd(v["lh_final_nmse"] for v in values),
            "informative_samples": mean_sd(v["informative_samples"] for v in values),
            "informative_budget": mean_sd(v["informative_budget"] for v in values),
            "ratio": mean_sd(v["ratio"] for v in values),
            "reached": sum(math.isfinite(v["ratio"]) for v in values),
            "trials": len(per_trial)}


def nmse_at_lawnmower_low_end(sweepdir: str | Path, platform: str = "kinematic",
                              rho0: float = 0.6, pass_end: Callable = first_pass_samples) -> dict:
    """Comparison 2: each planner's NMSE at the sample count where lawnmower-low (same world
    and seed) finishes its sweep. Returns {"samples": mean_sd, planner: mean_sd of NMSE}."""
    sweepdir = Path(sweepdir)
    planners = _by_planner(sweepdir, platform, rho0)
    ends = _pass_ends(sweepdir, planners["lawnmower-low"], pass_end)
    out = {"samples": mean_sd(float(n) for n in ends.values())}
    for planner, rows in planners.items():
        out[planner] = mean_sd(value_at(c["sample"], c["nmse"], ends[key])
                               for key, c in _curves(sweepdir, rows).items() if key in ends)
    return out


def samples_to_reach_by_planner(sweepdir: str | Path, targets: tuple[float, ...],
                                platform: str = "kinematic", rho0: float = 0.6) -> dict:
    """Per planner and NMSE target: mean_sd of the samples each trial needs to get there,
    over the trials that do, and how many of all do ({planner: {target: (stat, reached, n)}})."""
    sweepdir = Path(sweepdir)
    out = {}
    for planner, rows in _by_planner(sweepdir, platform, rho0).items():
        curves = _curves(sweepdir, rows).values()
        out[planner] = {}
        for target in targets:
            hits = [samples_to_reach(c["sample"], c["nmse"], target) for c in curves]
            out[planner][target] = (mean_sd(hits), sum(math.isfinite(h) for h in hits), len(hits))
    return out


def platform_cost(physical_dir: str | Path, kinematic_dir: str | Path,
                  physical: str = "mujoco") -> dict:
    """What the physical platform costs against the ideal one, per planner: the physical
    trials' final MSE, the kinematic trial's MSE (same world, seed, planner) at the same
    sample count, and their ratio ({planner: {"physical", "kinematic", "ratio"}: mean_sd})."""
    physical_dir, kinematic_dir = Path(physical_dir), Path(kinematic_dir)
    phys = _by_planner(physical_dir, physical, None)
    kin = _by_planner(kinematic_dir, "kinematic", None)
    out = {}
    for planner in sorted(set(phys) & set(kin)):
        kin_curves = _curves(kinematic_dir, kin[planner])
        pairs = []
        for key, c in _curves(physical_dir, phys[planner]).items():
            if key in kin_curves:
                k = kin_curves[key]
                at_same_count = value_at(k["sample"], k["mse"], c["sample"][-1])
                pairs.append((float(c["mse"][-1]), at_same_count))
        out[planner] = {"physical": mean_sd(a for a, _ in pairs),
                        "kinematic": mean_sd(b for _, b in pairs),
                        "ratio": mean_sd(a / b for a, b in pairs)}
    return out


def ping_errors(sweepdir: str | Path, platform: str = "mujoco") -> dict:
    """Per planner, mean_sd over trials of the RMS position error of the pings [m] (the EKF's
    transducer position against the true one) and of the RMS depth error of the valid
    soundings [m] (measured against the truth under the transducer), from samples.csv."""
    sweepdir = Path(sweepdir)
    out = {}
    for planner, rows in _by_planner(sweepdir, platform, None).items():
        pos, depth = [], []
        for r in rows:
            with (sweepdir / r["trial_id"] / "samples.csv").open(newline="") as fh:
                table = np.genfromtxt(fh, delimiter=",", names=True)
            err = np.hypot(table["x_est"] - table["x_true"], table["y_est"] - table["y_true"])
            valid = np.isfinite(table["depth_measured"])
            pos.append(float(np.sqrt(np.mean(err ** 2))))
            depth.append(float(np.sqrt(np.mean(
                (table["depth_measured"][valid] - table["depth_true"][valid]) ** 2))))
        out[planner] = {"position_rms_m": mean_sd(pos), "depth_rms_m": mean_sd(depth)}
    return out


def final_by(sweepdir: str | Path, key: str, metric: str = "final_nmse",
             world: str | None = None, platform: str | None = None,
             planner: str | None = None) -> dict:
    """mean_sd of ``metric`` per value of ``key`` (e.g. "rho0", "planner") over the matching
    finished trials; also the mean number of re-estimations per group."""
    rows = [r for r in load_results(sweepdir)
            if (world is None or r["world"] == world)
            and (platform is None or r["platform"] == platform)
            and (planner is None or r["planner"] == planner)]
    out = {}
    for (value,), group in sorted(group_rows(rows, (key,)).items()):
        out[value] = {metric: mean_sd(r[metric] for r in group),
                      "reestimations": mean_sd(r["reestimations"] for r in group),
                      "samples": mean_sd(float(r["samples"]) for r in group)}
    return out


def fmt(stat: tuple[float, float, int], digits: int = 3) -> str:
    """"mean +/- sd (n=...)" for a mean_sd tuple; "n/a" when there are no values."""
    mean, sd, n = stat
    if n == 0:
        return "n/a"
    if math.isfinite(sd) and sd <= 1e-9 * abs(mean):
        sd = 0.0  # identical trials: float round-off of their mean, not a spread
    sd_text = f" ± {sd:.{digits}g}" if math.isfinite(sd) else ""
    return f"{mean:.{digits}g}{sd_text} (n={n})"
