"""Standard manoeuvres of a twin-thruster boat, run open loop from rest in calm water.

Each manoeuvre drives a *plant*: anything with ``advance(left, right, duration)`` taking
normalised thruster commands in [-1, 1] (``asvsim.physics.thrusters``) and a ``state`` with
``time`` [s], ``position`` (3,) [m, world], ``rpy`` (3,) [rad, yaw counter-clockwise] and
``nu`` (6,) [body FLU, m/s and rad/s] - the VesselSim interface. The figures are
frame-invariant (speeds, rates, angles, distances), so a reference model in another frame
can be compared through a thin adapter.

* steady speed: both thrusters at one command until the surge speed settles;
* turning circle: steady values of an unequal-thrust turn (yaw rate, speed, drift angle,
  diameter 2 U / |r|, exact for a steady turn);
* zig-zag by differential thrust: cruise command +- a difference, switched each time the
  heading deviates by ``switch_deg`` from the initial heading; overshoot angles, the
  period of the full cycles and the yaw-rate peaks (one per half cycle);
* crash stop: from steady cruise ahead, full astern on both; time to zero surge speed and
  the head reach along the initial heading.

Samples are taken every ``sample_dt`` [s] (a whole number of the plant's steps); the
sampled time series is returned with each result (``Track``) for plots and identification.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from asvsim.core.frames import wrap_angle


@dataclass(frozen=True, eq=False)
class Track:
    """Sampled run: time (n,) [s], heading (n,) [rad], body velocities u, v, r (n,) [m/s, rad/s],
    world x, y (n,) [m], and the commands (n, 2) held over the interval that starts there."""

    time: np.ndarray
    heading: np.ndarray
    u: np.ndarray
    v: np.ndarray
    r: np.ndarray
    x: np.ndarray
    y: np.ndarray
    commands: np.ndarray


class _Recorder:
    """Steps a plant in ``sample_dt`` intervals and keeps the samples of a Track."""

    def __init__(self, plant, sample_dt: float) -> None:
        self.plant, self.sample_dt = plant, sample_dt
        self.rows: list[tuple] = []
        self._sample((0.0, 0.0))

    def _sample(self, command: tuple[float, float]) -> None:
        s = self.plant.state
        self.rows.append((s.time, float(s.rpy[2]), *(float(s.nu[i]) for i in (0, 1, 5)),
                          float(s.position[0]), float(s.position[1]), *command))

    def hold(self, left: float, right: float, duration: float) -> None:
        """Hold the commands for ``duration`` [s], sampling as it goes."""
        self.rows[-1] = self.rows[-1][:7] + (left, right)
        for _ in range(round(duration / self.sample_dt)):
            self.plant.advance(left, right, self.sample_dt)
            self._sample((left, right))

    @property
    def last(self) -> tuple:
        return self.rows[-1]

    def track(self) -> Track:
        a = np.array(self.rows)
        return Track(time=a[:, 0], heading=np.unwrap(a[:, 1]), u=a[:, 2], v=a[:, 3], r=a[:, 4],
                     x=a[:, 5], y=a[:, 6], commands=a[:, 7:9])


@dataclass(frozen=True)
class TurningCircle:
    """Steady turn: yaw rate [rad/s] (FLU, + counter-clockwise), speed U [m/s], drift angle
    beta = atan2(v, u) [deg], diameter 2 U / |r| [m]."""

    yaw_rate: float
    speed: float
    drift_deg: float
    diameter: float


@dataclass(frozen=True)
class ZigZag:
    """Overshoot angles beyond the switching heading [deg] (one per switch), the mean period of
    the full cycles [s], and the peak |yaw rate| of each half cycle [rad/s]."""

    overshoots_deg: tuple[float, ...]
    period: float
    yaw_rate_peaks: tuple[float, ...]


@dataclass(frozen=True)
class CrashStop:
    """Time from the astern command to zero surge speed [s] and the head reach [m] in it."""

    stop_time: float
    head_reach: float


def steady_speed(plant, command: float, duration: float = 20.0, sample_dt: float = 0.1) -> float:
    """Surge speed [m/s] after ``duration`` [s] at ``command`` on both thrusters, from rest."""
    rec = _Recorder(plant, sample_dt)
    rec.hold(command, command, duration)
    return rec.last[2]


def turning_circle(plant, left: float, right: float, duration: float = 40.0, average_s: float = 5.0,
                   sample_dt: float = 0.1) -> tuple[TurningCircle, Track]:
    """Steady turn at commands (left, right) from rest; figures averaged over the last ``average_s``."""
    rec = _Recorder(plant, sample_dt)
    rec.hold(left, right, duration)
    tr = rec.track()
    tail = tr.time >= tr.time[-1] - average_s
    u, v, r = (float(np.mean(a[tail])) for a in (tr.u, tr.v, tr.r))
    speed = math.hypot(u, v)
    return TurningCircle(yaw_rate=r, speed=speed, drift_deg=math.degrees(math.atan2(v, u)),
                         diameter=2.0 * speed / abs(r)), tr


def zigzag(plant, cruise: float, difference: float, switch_deg: float = 20.0, switches: int = 5,
           approach_s: float = 15.0, timeout_s: float = 120.0, sample_dt: float = 0.1) -> tuple[ZigZag, Track]:
    """Zig-zag by differential thrust after ``approach_s`` [s] straight at ``cruise``.

    The first half cycle turns clockwise (left thruster at cruise + difference). A half cycle
    ends when the heading deviation from the approach heading passes -+switch_deg; the
    overshoot is how far the deviation goes beyond it before turning back.
    """
    rec = _Recorder(plant, sample_dt)
    rec.hold(cruise, cruise, approach_s)
    t_start, psi0 = rec.last[0], rec.last[1]
    sign, switch_times, end = -1.0, [], rec.last[0] + timeout_s
    limit = math.radians(switch_deg)
    while len(switch_times) < switches + 1 and rec.last[0] < end:
        left, right = cruise - sign * difference, cruise + sign * difference
        rec.hold(left, right, sample_dt)
        if sign * wrap_angle(rec.last[1] - psi0) >= limit:
            switch_times.append(rec.last[0])
            sign = -sign
    if len(switch_times) < switches + 1:
        raise RuntimeError(f"zig-zag: only {len(switch_times)} switches in {timeout_s} s; "
                           f"is a difference of {difference} enough to turn {switch_deg} deg?")
    tr = rec.track()
    start = int(np.searchsorted(tr.time, t_start - 1e-9))
    dev = np.degrees(np.abs(tr.heading - tr.heading[start]))
    overshoots, peaks = [], []
    for lo, hi in itertools.pairwise(switch_times):     # one command held in between
        inside = (tr.time >= lo - 1e-9) & (tr.time <= hi + 1e-9)
        overshoots.append(float(np.max(dev[inside])) - switch_deg)
        peaks.append(float(np.max(np.abs(tr.r[inside]))))
    cycles = np.array(switch_times[2:]) - np.array(switch_times[:-2])
    return ZigZag(overshoots_deg=tuple(overshoots), period=float(np.mean(cycles)),
                  yaw_rate_peaks=tuple(peaks)), tr


def crash_stop(plant, ahead: float, astern: float = -1.0, approach_s: float = 20.0,
               timeout_s: float = 60.0, sample_dt: float = 0.05) -> tuple[CrashStop, Track]:
    """From ``approach_s`` [s] straight at ``ahead``, ``astern`` on both until the surge speed is 0."""
    rec = _Recorder(plant, sample_dt)
    rec.hold(ahead, ahead, approach_s)
    t0, psi0, x0, y0 = rec.last[0], rec.last[1], rec.last[5], rec.last[6]
    prev = rec.last
    while rec.last[2] > 0.0:
        if rec.last[0] - t0 > timeout_s:
            raise RuntimeError(f"crash stop: still moving ahead {timeout_s} s after going astern")
        prev = rec.last
        rec.hold(astern, astern, sample_dt)
    # interpolate the zero crossing of u between the last two samples
    w = prev[2] / (prev[2] - rec.last[2])
    t = prev[0] + w * (rec.last[0] - prev[0])
    x, y = (prev[i] + w * (rec.last[i] - prev[i]) for i in (5, 6))
    reach = (x - x0) * math.cos(psi0) + (y - y0) * math.sin(psi0)
    return CrashStop(stop_time=t - t0, head_reach=reach), rec.track()


@dataclass(frozen=True)
class Profile:
    """Commands of the standard manoeuvres (normalised shaft speeds in [-1, 1]).

    speeds: one steady-speed run per command; turn: (left, right) of the turning circle;
    zigzag: (cruise, difference); crash_ahead: the approach command of the crash stop.
    """

    speeds: tuple[float, ...]
    turn: tuple[float, float]
    zigzag: tuple[float, float]
    crash_ahead: float


def _otter_profile() -> Profile:
    """Fossen's shaft speeds for the Otter [rad/s] over his forward limit."""
    from asvsim.physics.otter_reference import N_MAX
    return Profile(speeds=(60 / N_MAX, 80 / N_MAX, 100 / N_MAX), turn=(90 / N_MAX, 60 / N_MAX),
                   zigzag=(80 / N_MAX, 20 / N_MAX), crash_ahead=100 / N_MAX)


# the default boat: half thrust (c = 0.707) is its 1.5 m/s cruise (docs/physics.md)
ASV_PROFILE = Profile(speeds=(0.5, 0.707, 1.0), turn=(0.9, 0.6), zigzag=(0.707, 0.2), crash_ahead=0.707)


def profile_for(model: str) -> Profile:
    """The standard commands for a model name; any other boat (an MJCF file) gets the asv's."""
    return _otter_profile() if model == "otter" else ASV_PROFILE


@dataclass(frozen=True)
class Sheet:
    """A boat's manoeuvring sheet: steady speeds [m/s] per profile command and the other three."""

    speeds: tuple[float, ...]
    turn: TurningCircle
    zigzag: ZigZag
    crash: CrashStop


def sheet(make_plant, profile: Profile, zigzag_switches: int = 3) -> Sheet:
    """All standard manoeuvres, each on a fresh plant from ``make_plant()`` (from rest)."""
    # 10 s is 5-10 surge time constants of both boats; 30 s settles a turn to < 0.1 %
    speeds = tuple(steady_speed(make_plant(), c, 10.0) for c in profile.speeds)
    turn, _ = turning_circle(make_plant(), *profile.turn, duration=30.0)
    zz, _ = zigzag(make_plant(), *profile.zigzag, switches=zigzag_switches, approach_s=10.0, sample_dt=0.02)
    crash, _ = crash_stop(make_plant(), profile.crash_ahead, approach_s=10.0)
    return Sheet(speeds=speeds, turn=turn, zigzag=zz, crash=crash)
