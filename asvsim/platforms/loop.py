"""The multi-rate physical loop: physics, sensors, EKF and a controller on one integer clock.

Time is the physics step count k (t = k dt, never an accumulated float), and every rate is a
whole number of steps: the IMU (default 100 Hz), heading (10 Hz), GNSS (10 Hz, delivered
``latency_s`` after its epoch), sounder (1 Hz) and controller (``control_rate_hz``). A rate whose
period is not a multiple of the physics timestep is a ConfigError naming its key.

Order within a step at time t (the true state at t):
1. sensors due at t sample the truth: the IMU at its site, the heading from the hull's yaw,
   the GNSS antenna at its site (queued until its receive time), the sounder at its transducer;
2. the EKF takes the IMU sample, the heading, and every GNSS message received by t;
3. if the controller is due, it gets the EKF's estimate at t and its commands are held until its
   next call;
4. the physics advances one step.
Between two steps at which something other than the IMU is due, the physics runs in one call
(``VesselSim.advance_sampling_imu``) that reads the IMU truth of each state it passes, and those
samples go to the EKF after it, in order: the same floats as the order above, step by step
(tested), since nothing reads the EKF in between.
The EKF starts at t = 0 from the first sample of each sensor (``NavEkf.initialize``).

Depth pings (:class:`asvsim.sensors.sounder.Ping`, carrying the EKF's transducer position) collect
until ``pop_pings()``: the mission samples the *estimated* transducer position and the *measured*
depth; the true ones are kept for scoring only.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from asvsim.world.bathymetry import Bathymetry
from asvsim.errors import ConfigError
from asvsim.platforms.config import PhysicalLoopConfig
from asvsim.navigation.ekf import NavEkf, NavEstimate
from asvsim.core.frames import euler_zyx, rotation_zyx
from asvsim.core.geo import Datum, LocalFrame
from asvsim.sensors.gnss import GnssReceiver
from asvsim.world.lake import DATUM as DEFAULT_DATUM  # the paper's lake trial site (box centre)
from asvsim.core.rng import stream
from asvsim.sensors.imu import HeadingSensor, Imu
from asvsim.sensors.sounder import DepthSounder, Ping
from asvsim.physics.vessel import VesselSim, VesselState


#: The default loop (a frozen config, so one instance can be every call's default).
DEFAULT_LOOP = PhysicalLoopConfig()


class Controller(Protocol):
    """Anything with ``command(estimate, t) -> (left, right)``, commands in [-1, 1]."""

    def command(self, estimate: NavEstimate, t: float) -> tuple[float, float]: ...




def _ticks(key: str, rate_hz: float, dt: float) -> int:
    """Whole physics steps in one period of ``rate_hz``, or ConfigError naming ``key``."""
    n = round(1.0 / (rate_hz * dt))
    if n < 1 or abs(n * dt * rate_hz - 1.0) > 1e-6:
        raise ConfigError(f"{key}: a period of 1/{rate_hz} s is not a whole number of "
                          f"physics steps (vessel.timestep = {dt} s)")
    return n


class PhysicalLoop:
    """Physics + sensors + EKF + controller; see the module doc.

    cfg: PhysicalLoopConfig; seed: the trial's seed (every component's random stream derives from
    it); bathymetry: the depth field the sounder sees (None: no pings); datum: the world's
    geodetic origin (GNSS latitude/longitude are converted through it).
    """

    def __init__(self, cfg: PhysicalLoopConfig = DEFAULT_LOOP, seed: int = 0,
                 bathymetry: Bathymetry | None = None, datum: Datum = DEFAULT_DATUM) -> None:
        if not isinstance(cfg, PhysicalLoopConfig):
            raise TypeError(f"cfg must be a PhysicalLoopConfig, got {type(cfg).__name__}")
        if bathymetry is not None and not isinstance(bathymetry, Bathymetry):
            raise TypeError(f"bathymetry must be a Bathymetry or None, got {type(bathymetry).__name__}")
        if not isinstance(datum, Datum):
            raise TypeError(f"datum must be an asvsim.core.geo.Datum, got {type(datum).__name__}")
        self.cfg = cfg
        self.seed = seed
        self.bathymetry = bathymetry
        self.frame = LocalFrame(datum)
        self.sim = VesselSim(cfg.vessel, seed=seed)
        dt = self.sim.dt
        s = cfg.sensors
        self._every = {
            "imu": _ticks("sensors.imu.rate_hz", s.imu.rate_hz, dt),
            "heading": _ticks("sensors.heading.rate_hz", s.heading.rate_hz, dt),
            "gnss": _ticks("sensors.gnss.rate_hz", s.gnss.rate_hz, dt),
            "sounder": _ticks("sensors.sounder.rate_hz", s.sounder.rate_hz, dt),
            "control": _ticks("control_rate_hz", cfg.control_rate_hz, dt),
        }
        self.imu = Imu(s.imu, stream(seed, "sensors.imu"))
        self.heading = HeadingSensor(s.heading, stream(seed, "sensors.heading"))
        self.gnss = GnssReceiver(s.gnss, self.frame, stream(seed, "sensors.gnss"))
        self.sounder = DepthSounder(s.sounder, stream(seed, "sensors.sounder"))
        self.levers = {name: self._lever_arm(name) for name in ("imu", "gnss", "sounder")}
        self.ekf = NavEkf(cfg.ekf, self.frame, imu_lever_arm=self.levers["imu"],
                          gnss_lever_arm=self.levers["gnss"])
        self._k = 0
        self._pending_gnss: list = []
        self._pings: list[Ping] = []
        self.command = (0.0, 0.0)
        self._initialize_ekf()
        # The t = 0 samples of the IMU, heading and GNSS went into the initialisation.
        self._next_imu = self._every["imu"]
        self._next = {name: (0 if name in ("sounder", "control") else self._every[name])
                      for name in ("heading", "gnss", "sounder", "control")}
        self._next_event = 0

    # ----------------------------------------------------------------- set-up
    def _lever_arm(self, site: str) -> np.ndarray:
        """Position of ``site`` in the body frame FLU relative to the body origin [m]."""
        state = self.sim.state
        position, _ = self.sim.site_pose(site)
        R = rotation_zyx(*state.rpy)
        return R.T @ (np.asarray(position) - state.position)

    def _initialize_ekf(self) -> None:
        sim = self.sim
        omega, force = sim.imu_truth()
        imu = self.imu.sample(0.0, omega, force)
        heading = self.heading.measure(0.0, float(sim.state.rpy[2]))
        fix = self.gnss.measure(0.0, sim.site_pose("gnss")[0])
        self.ekf.initialize(0.0, imu, heading, fix, fallback_origin_xy=self.cfg.vessel.initial_xy)

    # ----------------------------------------------------------------- state
    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self._k * self.sim.dt

    @property
    def estimate(self) -> NavEstimate:
        """The EKF's estimate now."""
        return self.ekf.estimate()

    @property
    def truth(self) -> VesselState:
        """The true state now."""
        return self.sim.state

    def pop_pings(self) -> list[Ping]:
        """The depth pings since the last call (oldest first)."""
        pings, self._pings = self._pings, []
        return pings

    # ----------------------------------------------------------------- running
    def run_for(self, duration_s: float, controller: Controller) -> None:
        """Run for ``duration_s`` seconds (rounded to whole physics steps) under ``controller``."""
        if not (isinstance(duration_s, (int, float)) and math.isfinite(duration_s) and duration_s >= 0):
            raise ValueError(f"duration_s must be a finite number >= 0 s, got {duration_s!r}")
        if not callable(getattr(controller, "command", None)):
            raise TypeError(f"controller must have a command(estimate, t) method, got {controller!r}")
        sim = self.sim
        imu_truth, sample, add_imu = sim.imu_truth_floats, self.imu.sample, self.ekf.add_imu
        dt, imu_every = sim.dt, self._every["imu"]
        k = self._k
        end = k + round(duration_s / dt)
        readings: list = []
        while k < end:
            t = k * dt
            if k == self._next_imu:
                self._next_imu = k + imu_every
                omega, force = imu_truth()
                add_imu(sample(t, omega, force))
            if k >= self._next_event:
                self._events(k, t, controller)
            # Nothing but IMU samples falls due before the next event: the physics runs to it in
            # one call, reading the IMU truth on the way, and the samples follow in their order.
            n = max(1, min(end, self._next_event) - k)
            first = self._next_imu - k
            steps0 = sim.step_count
            try:
                sim.advance_sampling_imu(n, *self.command, range(first, n, imu_every), readings)
            finally:
                for i, (omega, force) in enumerate(readings):
                    add_imu(sample((k + first + i * imu_every) * dt, omega, force))
                if readings:
                    self._next_imu = k + first + len(readings) * imu_every
                readings.clear()
                k += sim.step_count - steps0
                self._k = k

    def _events(self, k: int, t: float, controller: Controller) -> None:
        """Heading, GNSS (sampling and delivery), sounder and controller due at step k (time t)."""
        nxt, every, sim, ekf = self._next, self._every, self.sim, self.ekf
        if k == nxt["gnss"] or k == nxt["heading"]:
            antenna, R = sim.site_pose("gnss")
            if k == nxt["heading"]:
                nxt["heading"] = k + every["heading"]
                ekf.add_heading(self.heading.measure(t, euler_zyx(R)[2]))
            if k == nxt["gnss"]:
                nxt["gnss"] = k + every["gnss"]
                self._pending_gnss.append(self.gnss.measure(t, antenna))
        pending = self._pending_gnss
        while pending and pending[0].receive_time <= t + 1e-9:
            ekf.add_gnss(pending.pop(0), now=t)
        if k == nxt["sounder"]:
            nxt["sounder"] = k + every["sounder"]
            if self.bathymetry is not None:
                self._ping(t)
        if k == nxt["control"]:
            nxt["control"] = k + every["control"]
            left, right = controller.command(ekf.estimate(), t)
            self.command = (left, right)
        # The next step at which anything here is due (a queued fix: its receive time).
        delivery = math.ceil((pending[0].receive_time - 1e-9) / sim.dt) if pending else math.inf
        self._next_event = min(min(nxt.values()), delivery)

    def _ping(self, t: float) -> None:
        position, R = self.sim.site_pose("sounder")
        speed = float(np.hypot(*self.sim.state.velocity_world[:2]))
        est = self.ekf.estimate()
        offset = rotation_zyx(est.roll, est.pitch, est.yaw) @ self.levers["sounder"]
        estimated_xy = (est.position[0] + offset[0], est.position[1] + offset[1])
        self._pings.append(self.sounder.ping(t, position, R, speed, self.bathymetry, estimated_xy))
