"""The paper's comparisons, computed from sweep directories (issue 8's README table).

Every figure is per seed first and then summarised over seeds (mean, sample s.d., n),
so a pairing such as "informative against lawnmower-high" compares trials of the same
seed on the same world. Nothing is tuned here: each figure is a direct reading of the
stored curves, and a claim that does not hold shows up as such.
"""

from __future__ import annotations

import math
from pathlib import Path

from asvsim.sweep_analysis import (group_rows, load_curve, load_results, mean_sd,
                                   samples_to_reach, value_at)


def _curves(sweepdir: Path, rows: list[dict]) -> dict[int, dict]:
    """Seed -> metrics curve of the given trials (one per seed)."""
    return {r["seed"]: load_curve(sweepdir / r["trial_id"]) for r in rows}


def _by_planner(rows: list[dict], world: str, platform: str, rho0: float | None) -> dict:
    keep = [r for r in rows if r["world"] == world and r["platform"] == platform
            and (rho0 is None or r["rho0"] == rho0)]
    return {k[0]: v for k, v in group_rows(keep, ("planner",)).items()}


def samples_ratio_vs_lawnmower_high(sweepdir: str | Path, world: str = "lake",
                                    platform: str = "kinematic", rho0: float = 0.6) -> dict:
    """Comparison 1: samples informative needs to reach lawnmower-high's final NMSE, per seed,
    and that count divided by lawnmower-high's sample count. NaN where it never gets there."""
    sweepdir = Path(sweepdir)
    planners = _by_planner(load_results(sweepdir), world, platform, rho0)
    lh = _curves(sweepdir, planners["lawnmower-high"])
    inf = _curves(sweepdir, planners["informative"])
    per_seed = {}
    for seed in sorted(set(lh) & set(inf)):
        target = float(lh[seed]["nmse"][-1])
        n_lh = float(lh[seed]["sample"][-1])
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
                              platform: str = "kinematic", rho0: float = 0.6) -> dict:
    """Comparison 2: each planner's NMSE at the sample count where lawnmower-low (same seed)
    finishes its path. Returns {"samples": mean_sd, planner: mean_sd of NMSE}."""
    sweepdir = Path(sweepdir)
    planners = _by_planner(load_results(sweepdir), world, platform, rho0)
    ll = _curves(sweepdir, planners["lawnmower-low"])
    ends = {seed: float(c["sample"][-1]) for seed, c in ll.items()}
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
