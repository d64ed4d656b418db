"""The machine's yardsticks, measured in the same run as a benchmark's real-time factor.

A real-time factor depends on the machine and on its load; divided by the bare
``mj_step`` factor of the same compiled model, measured in the same process
moments later, it is a ratio that another machine can check. The benchmarks call
:func:`yardsticks` and report their factors beside its figures (``*_over_bare``).
"""

from __future__ import annotations

import os
import time

import mujoco

from asvsim.physics.config import VesselConfig
from asvsim.physics.vessel import VesselSim

#: Steps of each yardstick: 300 s of simulated time at the default 10 ms timestep.
STEPS = 30_000


def _rates(simulated_s: float, wall_s: float, cpu_s: float) -> dict:
    """Real-time factors (simulated / elapsed) by the wall clock and by process CPU time."""
    return {"wall": simulated_s / wall_s, "cpu": simulated_s / cpu_s}


def bare_mj_step(model: mujoco.MjModel, steps: int = STEPS) -> dict:
    """Real-time factor of ``mj_step`` alone on ``model`` (no water, wind or thrust: it sinks)."""
    data = mujoco.MjData(model)
    step = mujoco.mj_step
    step(model, data)                   # first call pays one-off allocations
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        step(model, data)
    return _rates(steps * model.opt.timestep, time.perf_counter() - wall0, time.process_time() - cpu0)


def physics_alone(cfg: VesselConfig, steps: int = STEPS) -> dict:
    """Real-time factor of ``VesselSim`` (MuJoCo plus our water, air and thruster loads), turning."""
    sim = VesselSim(cfg, seed=0)
    sim.step(0.8, 0.6)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    sim.advance(0.8, 0.6, steps * sim.dt)
    return _rates(steps * sim.dt, time.perf_counter() - wall0, time.process_time() - cpu0)


def replay_physics(cfg: VesselConfig, seed: int, commands: list, hold: int, n_steps: int):
    """(wall s, CPU s, the boat) of physics alone replaying a loop's held ``commands`` (one per
    ``hold`` steps) for ``n_steps`` steps on a fresh ``VesselSim``: one ``advance`` per held
    command, as the loop runs its physics from event to event (the same steps as one
    ``step()`` each, without their per-call set-up)."""
    sim = VesselSim(cfg, seed=seed)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for start in range(0, n_steps, hold):
        sim.advance(*commands[start // hold], min(hold, n_steps - start) * sim.dt)
    return time.perf_counter() - wall0, time.process_time() - cpu0, sim


def yardsticks(cfg: VesselConfig | None = None, steps: int = STEPS) -> dict:
    """The bare ``mj_step`` and physics-alone factors of the boat of ``cfg``, and the load average.

    ``cfg`` defaults to the default boat (``VesselConfig()``).
    The boat is compiled exactly as a trial compiles it (``VesselSim``: timestep,
    integrator, folded added mass), so its ``mj_step`` costs what the trial's does.
    """
    cfg = VesselConfig() if cfg is None else cfg
    load_before = os.getloadavg()
    return {"model": cfg.model, "timestep_s": cfg.timestep, "steps": steps,
            "bare_mj_step_rtf": bare_mj_step(VesselSim(cfg, seed=0).model, steps),
            "physics_alone_rtf": physics_alone(cfg, steps),
            "load_average": {"before": list(load_before), "after": list(os.getloadavg())},
            "cpus": os.cpu_count()}


def over(rtf: dict, reference: dict) -> dict:
    """``rtf`` (wall, cpu) as a fraction of ``reference`` (wall, cpu), clock by clock."""
    return {clock: rtf[clock] / reference[clock] for clock in ("wall", "cpu")}
