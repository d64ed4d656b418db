"""What issue 17's speed goals leave for the code around the physics: ``python scripts/bench.py floors``.

The goals are real-time factors on the development machine (bare ``mj_step`` at
DEV_BARE_MJ_STEP_RTF there) or fractions of the physics-alone factor. Measured in one run:

* the yardsticks: bare ``mj_step`` and physics alone (``VesselSim.advance``, Python loads);
* the closed loop of ``bench.py estimation``'s kind, cut short: physics + sensors + EKF under
  constant commands for ``--duration`` s (``PhysicalLoop.run_for``), and, in it, the 100 Hz
  path alone: the physics from event to event with the IMU truth read on the way, then each
  sample's noise and the EKF's buffering (``advance_sampling_imu``, ``Imu.sample``,
  ``NavEkf.add_imu``) less the same steps of physics alone, the EKF's batch propagated outside
  the timing; and a fix's two geodetic conversions (``LocalFrame``, PROJ) per step at 10 Hz;
* the kinematic trial's re-estimations: the pings it replayed (the refits' ``n_replayed``) and
  what one replayed ping costs (``with_hyperparameters`` on a model that absorbed the trial's
  samples, at its final hyperparameters); and one sample's exact score with that model on the
  default trial's evaluation grid (``MapScorer.score``, BV set unchanged), charged per step at
  the sounder's 1 Hz; and the default MuJoCo trial's replayed pings, at that cost, per step.

From these, per physics step (10 ms of simulated time) and as a multiple of the physics-alone
step: the time each goal leaves for everything but the physics, beside what the loop and its
parts cost now (the EKF's strapdown integration per sample measured alone: a batch of 20 less
one of 10); the most that the pair of goals of the trial, and of the estimation, leave for
everything but the physics whatever the physics costs (T <= T_max and R <= c P hold together
for some P iff R <= T_max c / (1 + c)); and the kinematic goal's whole budget beside its
replays alone, priced at the measured replay and at the issue's own SOGP goal (50 us on the
development machine).
Every machine figure is also given in bare ``mj_step`` steps of this run.
"""

from __future__ import annotations

import argparse
import csv
import os
import tempfile
import time
from pathlib import Path

import numpy as np
from _bench_reference import yardsticks  # imports asvsim, which pins BLAS to one thread

from asvsim.mission.config import TrialConfig
from asvsim.mission.run import load_trial_world, run_trial
from asvsim.mission.scoring import MapScorer
from asvsim.physics.vessel import VesselSim
from asvsim.platforms.loop import PhysicalLoop
from learning import SparseOnlineGP, SquaredExponentialARD

#: Bare ``mj_step`` real-time factor of the default boat on the development machine (README, bench.py sim).
DEV_BARE_MJ_STEP_RTF = 5109.0
#: Issue 17's goals: real-time factors on the development machine, and fractions of physics alone.
GOALS = {"trial_rtf": 400.0, "trial_over_physics": 0.4, "estimation_rtf": 500.0,
         "estimation_over_physics": 0.5, "kinematic_rtf": 3000.0, "sogp_update_us": 50.0}
#: Development-machine time of one bare ``mj_step`` [us]: 10 ms / 5109.
DEV_BARE_STEP_US = 1e4 / DEV_BARE_MJ_STEP_RTF


class _Constant:
    def command(self, estimate, t):
        return 0.8, 0.6


def _loop_per_step(duration_s: float) -> dict:
    """CPU [us] per physics step of the whole loop, and of its 100 Hz path alone."""
    loop = PhysicalLoop(seed=0)
    loop.run_for(1.0, _Constant())                     # past the start (first flush, first fix)
    steps = round(duration_s / loop.sim.dt)
    c0 = time.process_time()
    loop.run_for(duration_s, _Constant())
    whole = time.process_time() - c0
    # The 100 Hz path of the same loop: ten steps between events, nine IMU readings on the way and
    # the one at the event, each noised and buffered (the batch propagation not timed); less the
    # same steps of physics alone on a second boat under the same commands, timed in turn.
    sim, imu, ekf = loop.sim, loop.imu, loop.ekf
    alone = VesselSim(loop.cfg.vessel, seed=0)
    alone.advance(0.8, 0.6, 60.0)                      # up to speed, as the loop's boat is
    every = round(1.0 / (loop.cfg.sensors.imu.rate_hz * sim.dt))
    readings: list = []
    with_imu = physics = 0.0
    k = round(loop.time / sim.dt)
    for _ in range(steps // 10):
        c0 = time.process_time()
        omega, force = sim.imu_truth_floats()
        ekf.add_imu(imu.sample(k * sim.dt, omega, force))
        sim.advance_sampling_imu(10, 0.8, 0.6, range(every, 10, every), readings)
        for i, (omega, force) in enumerate(readings):
            ekf.add_imu(imu.sample((k + every * (i + 1)) * sim.dt, omega, force))
        with_imu += time.process_time() - c0
        readings.clear()
        ekf.estimate()                                 # propagates the batch (not timed)
        c0 = time.process_time()
        alone.advance(0.8, 0.6, 10 * sim.dt)
        physics += time.process_time() - c0
        k += 10
    timed = steps // 10 * 10
    # A fix's two geodetic conversions (receiver: ENU -> lat/lon; EKF: back), once per 10 Hz epoch.
    frame, n = loop.frame, 2000
    c0 = time.process_time()
    for i in range(n):
        lat, lon, h = frame.to_geodetic(10.0 + 1e-3 * i, -5.0, 0.3)
        frame.to_enu(lat, lon, h)
    conversions = (time.process_time() - c0) / n
    return {"loop_us_per_step": 1e6 * whole / steps, "imu_path_us_per_step": 1e6 * (with_imu - physics) / timed,
            "gnss_conversions_us_per_step": 1e6 * conversions * loop.cfg.sensors.gnss.rate_hz * sim.dt,
            # one IMU sample per 1 / rate_hz: the strapdown integration charged per physics step
            "mechanisation_us_per_step": _mechanisation_us(loop) * loop.cfg.sensors.imu.rate_hz * sim.dt}


def _mechanisation_us(loop: PhysicalLoop) -> float:
    """The EKF's strapdown integration of one more IMU sample in a batch [us]: a batch of 20
    less a batch of 10 (the transition matrix, built once per batch, cancels)."""
    kf, imu = loop.ekf.kf, loop.imu
    x = kf.x.copy()
    omega, force = loop.sim.imu_truth_floats()
    batch = [(0.01, *s.gyro, *s.accel) for s in (imu.sample(0.0, omega, force) for _ in range(20))]
    cost = {}
    for n in (10, 20):
        c0 = time.process_time()
        for _ in range(200):
            kf.predict_x(batch[:n])
            kf.x = x.copy()
        cost[n] = (time.process_time() - c0) / 200
    return 1e6 * (cost[20] - cost[10]) / 10


def _replay_cost(summary: dict, samples_csv: Path) -> tuple[dict, SparseOnlineGP]:
    """The kinematic trial's replayed pings and the CPU cost of one replayed ping [us], and the
    model rebuilt from the trial's samples at its final hyperparameters."""
    with samples_csv.open() as f:
        rows = [(float(r["x_est"]), float(r["y_est"]), float(r["depth_measured"])) for r in csv.DictReader(f)]
    h = summary["hyperparameters"]
    kernel = SquaredExponentialARD(h["signal_var"], h["lengthscales_m"], mean_var=h["mean_var"])
    model = SparseOnlineGP(kernel, h["noise_var"], capacity=summary["capacity"], prior_mean=h["prior_mean_m"])
    data = np.array(rows)
    model.update_batch(data[:, :2], data[:, 2])
    replayed_here = len(model.replay_pings()[1])
    c0 = time.process_time()
    model.with_hyperparameters(kernel, h["noise_var"])
    per_ping = (time.process_time() - c0) / replayed_here
    return {"replayed_pings": sum(r["n_replayed"] for r in summary["refits"]),
            "accepted_refits": sum(1 for r in summary["refits"] if r["accepted"]),
            "replay_us_per_ping": 1e6 * per_ping, "replay_timed_pings": replayed_here}, model


def _score_cost(model) -> dict:
    """One sample's exact score of ``model`` on the default trial's evaluation grid [us] (the BV
    set unchanged: the mat-vec alone, the least a sample costs; memory-bound BLAS, not Python)."""
    world = load_trial_world(TrialConfig())
    scorer = MapScorer(world.eval_grid.points)
    scorer.set_truth(world.eval_grid.values(world.truth(0)))
    scorer.score(model)
    c0 = time.process_time()
    for _ in range(50):
        scorer.score(model)
    return {"score_us_per_sample": 1e6 * (time.process_time() - c0) / 50, "eval_nodes": len(world.eval_grid.points)}


def run(argv: list[str]) -> dict:
    ap = argparse.ArgumentParser(prog="bench.py floors", description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=120.0, help="simulated seconds of the loop (120)")
    ap.add_argument("--samples", type=int, default=2000, help="kinematic trial length (2000)")
    args = ap.parse_args(argv)
    ref = yardsticks()
    bare_us = 1e4 / ref["bare_mj_step_rtf"]["cpu"]             # one bare step [us] here
    physics_us = 1e4 / ref["physics_alone_rtf"]["cpu"]         # one physics-alone step [us] here
    scale = DEV_BARE_STEP_US / bare_us                         # development machine / here
    loop = _loop_per_step(args.duration)
    with tempfile.TemporaryDirectory(prefix="bench-floors-") as tmp:
        cfg = TrialConfig(platform="kinematic", samples=args.samples, duration_s=0.0, seed=0)
        summary = run_trial(cfg, Path(tmp) / "kinematic", progress=False, figures=False)
        replay, model = _replay_cost(summary, Path(tmp) / "kinematic" / "samples.csv")
        replay.update(_score_cost(model))
        boat = run_trial(TrialConfig(), Path(tmp) / "mujoco", progress=False, figures=False)
    boat_steps = boat["sim_time_s"] / TrialConfig().mujoco.loop.vessel.timestep
    boat_replayed = sum(r["n_replayed"] for r in boat["refits"])

    def step_budget(rtf_dev: float) -> float:
        """Time [us here] one 10 ms physics step may take in all, for ``rtf_dev`` on the development machine."""
        return 1e4 / rtf_dev / scale

    budgets = {
        "trial_rtf": step_budget(GOALS["trial_rtf"]) - physics_us,
        "trial_over_physics": physics_us / GOALS["trial_over_physics"] - physics_us,
        "estimation_rtf": step_budget(GOALS["estimation_rtf"]) - physics_us,
        "estimation_over_physics": physics_us / GOALS["estimation_over_physics"] - physics_us,
    }
    beside = {"whole_loop_now": loop["loop_us_per_step"] - physics_us, "imu_path_now": loop["imu_path_us_per_step"],
              "gnss_conversions_now": loop["gnss_conversions_us_per_step"],
              # a sample a second (the 1 Hz sounder): one step in 100 scores one
              "scoring_now": replay["score_us_per_sample"] * 1e-2,
              "mechanisation_now": loop["mechanisation_us_per_step"],
              # the default MuJoCo trial's re-estimations, its pings replayed at the measured cost
              "trial_replays_now": boat_replayed * replay["replay_us_per_ping"] / boat_steps}
    kinematic_budget_s = cfg.samples / GOALS["kinematic_rtf"] / scale   # sim s = samples at the 1 Hz sounder
    replays_s = replay["replayed_pings"] * replay["replay_us_per_ping"] * 1e-6
    replays_at_goal_s = replay["replayed_pings"] * GOALS["sogp_update_us"] / scale * 1e-6
    # A pair of goals (T <= T_max, and everything but the physics R <= c P): some physics cost P
    # meets both iff R <= T_max c / (1 + c), whatever the physics costs (compiled or not).
    both = {}
    for name, rtf_goal, ratio_goal in (("trial", GOALS["trial_rtf"], GOALS["trial_over_physics"]),
                                       ("estimation", GOALS["estimation_rtf"], GOALS["estimation_over_physics"])):
        c = 1.0 / ratio_goal - 1.0
        both[name] = step_budget(rtf_goal) * c / (1.0 + c)
    return {
        "both_goals_leave_beside_physics_us_per_step": both,
        "reference": ref, "bare_step_us": bare_us, "physics_step_us": physics_us,
        "development_over_here": scale,
        "goals": GOALS,
        "beside_physics_us_per_step": {
            "budget": budgets, "now": beside,
            "budget_over_physics": {k: v / physics_us for k, v in budgets.items()},
            "now_over_physics": {k: v / physics_us for k, v in beside.items()},
            "budget_in_bare_steps": {k: v / bare_us for k, v in budgets.items()},
            "now_in_bare_steps": {k: v / bare_us for k, v in beside.items()},
        },
        "mujoco_trial": {"replayed_pings": boat_replayed, "steps": boat_steps, "wall_s": boat["wall_time_s"]},
        "kinematic": {"budget_s": kinematic_budget_s, "replays_s": replays_s,
                      "replays_at_sogp_goal_s": replays_at_goal_s, "trial_wall_s": summary["wall_time_s"],
                      **replay},
        "load_average_1min": os.getloadavg()[0],
    }
