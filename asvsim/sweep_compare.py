"""The paper's comparisons, computed from sweep directories (issue 8's README table).

``pass_end`` (folder -> sample) says where a lawnmower trial's sweep ends; the default,
:func:`first_pass_samples`, reads it off the trial's record.

Every figure is per seed first and then summarised over seeds (mean, sample s.d., n),
so a pairing such as "informative against lawnmower-high" compares trials of the same
seed on the same world. Nothing is tuned here: each figure is a direct reading of the
stored curves, and a claim that does not hold shows up as such.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

import numpy as np

from asvsim.sweep_analysis import (group_rows, load_curve, load_results, mean_sd,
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
    from asvsim.config import load_toml
    from asvsim.geofence import Geofence
    from asvsim.mission import TrialConfig, build_planner, load_trial_world

    folder = Path(folder)
    cfg = load_toml(TrialConfig, folder / "config.toml")
    if not cfg.planner.startswith("lawnmower") or cfg.platform != "kinematic":
        raise ValueError(f"{folder}: first_pass_samples needs a kinematic lawnmower trial")
    world = load_trial_world(cfg)
    start = world.check_start(cfg.start_xy if cfg.start_xy is not None else world.default_start)
    fence = Geofence(world.bathymetry, start)
    route = np.vstack([start, fence.route(start, build_planner(cfg, world, fence).plan(None, start))])
    length = float(np.sum(np.linalg.norm(np.diff(route, axis=0), axis=1)))
    step = cfg.kinematic.step_m or min(world.bathymetry.dx, world.bathymetry.dy)
    curve = load_curve(folder)
    beyond = np.flatnonzero(curve["distance_m"] > length - step)
    if beyond.size == 0:
        raise ValueError(f"{folder}: trial ended at {curve['distance_m'][-1]:.1f} m, before its "
                         f"sweep ({length:.1f} m): raise its sample budget")
    return int(curve["sample"][beyond[0]])


def _curves(sweepdir: Path, rows: list[dict]) -> dict[int, dict]:
    """Seed -> metrics curve of the given trials (one per seed)."""
    return {r["seed"]: load_curve(sweepdir / r["trial_id"]) for r in rows}


def _pass_ends(sweepdir: Path, rows: list[dict], pass_end: Callable) -> dict[int, int]:
    """Seed -> the sample at which the lawnmower trial's first sweep ends."""
    return {r["seed"]: pass_end(sweepdir / r["trial_id"]) for r in rows}


def _by_planner(rows: list[dict], world: str, platform: str, rho0: float | None) -> dict:
    keep = [r for r in rows if r["world"] == world and r["platform"] == platform
            and (rho0 is None or r["rho0"] == rho0)]
    return {k[0]: v for k, v in group_rows(keep, ("planner",)).items()}


def samples_ratio_vs_lawnmower_high(sweepdir: str | Path, world: str = "lake",
                                    platform: str = "kinematic", rho0: float = 0.6,
                                    pass_end: Callable = first_pass_samples) -> dict:
    """Comparison 1: samples informative needs to reach the NMSE lawnmower-high has when its
    sweep ends, per seed, and that count divided by the sweep's sample count. NaN where the
    informative trial never gets there."""
    sweepdir = Path(sweepdir)
    planners = _by_planner(load_results(sweepdir), world, platform, rho0)
    lh = _curves(sweepdir, planners["lawnmower-high"])
    lh_end = _pass_ends(sweepdir, planners["lawnmower-high"], pass_end)
    inf = _curves(sweepdir, planners["informative"])
    per_seed = {}
    for seed in sorted(set(lh) & set(inf)):
        n_lh = float(lh_end[seed])
        target = value_at(lh[seed]["sample"], lh[seed]["nmse"], n_lh)
        n_inf = samples_to_reach(inf[seed]["sample"], inf[seed]["nmse"], target)
        per_seed[seed] = {"lh_samples": n_lh, "lh_final_nmse": target,
                          "informative_samples": n_inf, "ratio": n_inf / n_lh}
    return {"per_seed": per_seed,
            "lh_samples": mean_sd(v["lh_samples"] for v in per_seed.values()),
            "lh_final_nmse": mean_sd(v["lh_final_nmse"] for v in per_seed.values()),
            "informative_samples": mean_sd(v["informative_samples"] for v in per_seed.values()),
            "ratio": mean_sd(v["ratio"] for v in per_seed.values()),
            "reached": sum(math.isfinite(v["ratio"]) for v in per_seed.values()),
            "seeds": len(per_seed)}


def nmse_at_lawnmower_low_end(sweepdir: str | Path, world: str = "lake",
                              platform: str = "kinematic", rho0: float = 0.6,
                              pass_end: Callable = first_pass_samples) -> dict:
    """Comparison 2: each planner's NMSE at the sample count where lawnmower-low (same seed)
    finishes its path. Returns {"samples": mean_sd, planner: mean_sd of NMSE}."""
    sweepdir = Path(sweepdir)
    planners = _by_planner(load_results(sweepdir), world, platform, rho0)
    ends = {seed: float(n) for seed, n in _pass_ends(sweepdir, planners["lawnmower-low"], pass_end).items()}
    out = {"samples": mean_sd(ends.values())}
    for planner, rows in planners.items():
        curves = _curves(sweepdir, rows)
        out[planner] = mean_sd(value_at(c["sample"], c["nmse"], ends[s])
                               for s, c in curves.items() if s in ends)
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
    sd_text = f" ± {sd:.{digits}g}" if math.isfinite(sd) else ""
    return f"{mean:.{digits}g}{sd_text} (n={n})"
