"""Where a default MuJoCo trial spends its time: ``python scripts/bench.py profile [options]``.

Runs the default trial (``--duration`` simulated seconds, no figures) under cProfile and
sums the cumulative time of the loop's entry points into the parts of issue 17: physics
(``mj_step`` and our loads), each sensor, the EKF's predict (the batched IMU propagation)
and updates, the controller, the SOGP update, scoring, planning, re-estimation, and the
start-up (the hydrostatics table: built, or read from the disk cache of
``asvsim.physics.hydrostatics.table_cache_dir``; ``ASVSIM_CACHE_DIR=`` switches that off).
A callee's time is taken out of its caller (for example the propagation an update
triggers is counted as predict), so the parts do not overlap;
``other`` is the rest of the trial. cProfile charges every Python call a fixed overhead,
so many small calls (the 100 Hz path) look dearer than they are: the shares are a guide,
and the unprofiled run (``--no-plain`` skips it) gives the true wall time and factor.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import tempfile
import time
from pathlib import Path

from _bench_reference import bare_mj_step

from asvsim.mission.config import TrialConfig
from asvsim.mission.run import run_trial

#: part -> the (file tail, function) entry points whose cumulative time it sums.
PARTS = {
    "physics_mj_step": [("~", "<built-in method mujoco._functions.mj_step>")],
    # _run: the step loop of step() and of the loop's advance_sampling_imu, less mj_step and
    # the IMU truth it reads on the way
    "physics_loads": [("physics/vessel.py", "_run")],
    "imu_truth": [("physics/vessel.py", "_imu_truth")],               # wherever it is called from
    "imu_noise": [("sensors/imu.py", "sample")],
    "heading_sensor": [("sensors/imu.py", "measure")],
    "gnss_receiver": [("sensors/gnss.py", "measure")],
    "antenna_pose": [("physics/vessel.py", "site_pose")],             # truth for GNSS and heading
    "sounder": [("platforms/loop.py", "_ping")],
    "ekf_imu_buffering": [("navigation/ekf.py", "add_imu")],
    "ekf_predict": [("navigation/ekf.py", "_flush")],
    "ekf_gnss_update": [("navigation/ekf.py", "add_gnss")],
    "ekf_heading_update": [("navigation/ekf.py", "add_heading")],
    "ekf_estimate": [("navigation/ekf.py", "estimate")],
    "controller": [("control/waypoint.py", "command")],
    "sogp_update": [("learning/sogp.py", "update")],                  # called only from absorb
    "innovation_check": [("mission/loop.py", "_record_innovation")],  # the SOGP's prediction at the ping
    "scoring": [("mission/trial.py", "sample")],
    "planning": [("mission/loop.py", "plan")],
    "reestimation": [("mission/loop.py", "reestimate")],
    "hydrostatics_table_build": [("physics/hydrostatics.py", "build_table")],
    "trial": [("mission/run.py", "run_trial")],
}
#: part -> parts nested inside it, whose time is taken out of it.
NESTED = {
    "physics_loads": ["physics_mj_step", "imu_truth"],
    "sounder": ["ekf_estimate", "antenna_pose"],
    "ekf_imu_buffering": ["ekf_predict"], "ekf_gnss_update": ["ekf_predict"],
    "ekf_heading_update": ["ekf_predict"], "ekf_estimate": ["ekf_predict"],
}


def _cumulative(stats: pstats.Stats, entries) -> float:
    return sum(ct for (path, _, name), (_, _, _, ct, _) in stats.stats.items()
               for tail, fn in entries if name == fn and path.endswith(tail))


def _nested_time(stats: pstats.Stats, inner, outer) -> float:
    """Cumulative time of ``inner`` entry points spent in calls made by ``outer`` ones (direct callers)."""
    total = 0.0
    for (path, _, name), (_, _, _, _, callers) in stats.stats.items():
        if any(name == fn and path.endswith(tail) for tail, fn in inner):
            for (cpath, _, cname), (_, _, _, ct) in callers.items():
                if any(cname == fn and cpath.endswith(tail) for tail, fn in outer):
                    total += ct
    return total


def breakdown(stats: pstats.Stats) -> dict:
    """Seconds per part under the profiler, each net of the parts nested in it, and ``other``."""
    gross = {part: _cumulative(stats, entries) for part, entries in PARTS.items()}
    net = dict(gross)
    for outer, inners in NESTED.items():
        for inner in inners:
            net[outer] -= _nested_time(stats, PARTS[inner], PARTS[outer])
    total = net.pop("trial")
    net["other"] = total - sum(net.values())
    return {"total_s": total, "parts_s": net, "parts_share": {k: v / total for k, v in net.items()},
            "calls": {part: sum(nc for (path, _, name), (_, nc, _, _, _) in stats.stats.items()
                                for tail, fn in PARTS[part] if name == fn and path.endswith(tail))
                      for part in ("physics_loads", "imu_noise", "ekf_predict", "ekf_gnss_update",
                                   "ekf_heading_update", "controller", "sogp_update", "scoring", "planning")}}


def run(argv: list[str]) -> dict:
    ap = argparse.ArgumentParser(prog="bench.py profile", description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=300.0, help="simulated seconds (300)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-plain", action="store_true", help="skip the unprofiled run")
    ap.add_argument("--stats", default=None, help="also save the raw profile here (pstats file)")
    args = ap.parse_args(argv)
    cfg = TrialConfig(duration_s=args.duration, seed=args.seed)
    out: dict = {"duration_s": args.duration, "seed": args.seed}
    with tempfile.TemporaryDirectory(prefix="bench-profile-") as tmp:
        if not args.no_plain:   # first: it starts as a lone trial does
            t0 = time.perf_counter()
            summary = run_trial(cfg, Path(tmp) / "plain", progress=False, figures=False)
            out["plain"] = {"run_trial_wall_s": time.perf_counter() - t0, "loop_wall_s": summary["wall_time_s"],
                            "real_time_factor": summary["real_time_factor"]}
        from asvsim.physics.hydrostatics import build_table
        build_table.cache_clear()   # the profiled one too: the table is built or read from the disk cache
        profiler = cProfile.Profile()
        profiler.runcall(run_trial, cfg, Path(tmp) / "profiled", progress=False, figures=False)
    stats = pstats.Stats(profiler)
    if args.stats:
        stats.dump_stats(args.stats)
    out["profiled"] = breakdown(stats)
    out["bare_mj_step_rtf"] = bare_mj_step(_boat_model(cfg))
    out["load_average_1min"] = os.getloadavg()[0]
    return out


def _boat_model(cfg: TrialConfig):
    from asvsim.physics.vessel import VesselSim

    return VesselSim(cfg.mujoco.loop.vessel).model
