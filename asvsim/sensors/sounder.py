"""Single-beam depth sounder: the shallowest return inside a tilted cone, as a real one reports.

Geometry. The transducer sits at ``position`` (ENU, m; the water surface is z = 0, so its depth
below the waterline is -z) and looks along its body -z axis, rotated into the world by
``R_world_from_body``: the boat's roll and pitch tilt the cone. The cone (full angle
``beam_deg``, 7 deg for the Furuno 235DST-PWE) is sampled by rays: the axis plus ``rings``
rings at evenly spaced angles out to the half-angle, the outer ring exactly on the cone's edge
(where the shallowest point of a sloping bottom lies). Along each ray the depth of the ray,
``z_depth = t_d + s * c`` (s: slant range, c = cosine of the ray to the vertical), is marched
against the bathymetry ``D(x, y)`` in steps of ``march_step_m`` of slant range, and the first crossing
``z_depth >= D`` is refined by linear interpolation. Marching (rather than a fixed-point
iteration) finds the *first* crossing even on a step, where fixed-point iterations oscillate.
The echo's first return is the shortest slant range over the rays.

Measurement. measured = round_to_resolution(range * c_assumed / c_water + noise + draft), where
the scale c_assumed / c_water is the speed-of-sound error (the sounder converts travel time with
its configured sound speed), and ``draft`` is the transducer's depth below the waterline, added
so the reported depth is below the *water surface*, comparable with the bathymetry. By default
(``draft_offset_m`` unset) the true instantaneous transducer depth is used (a heave-compensated
install); a fixed number models a fixed keel offset. No return (NaN): slant range beyond
``max_range_m``, no water under any ray, or a dropout. Dropouts happen with probability
``dropout_probability``, plus ``aeration_dropout_per_m_s`` per m/s of speed above
``aeration_speed_m_s`` (aerated water under the hull at speed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from asvsim.world.bathymetry import Bathymetry
from asvsim.sensors.config import SounderConfig




@dataclass(frozen=True, slots=True)
class Ping:
    """One depth ping: the one record that goes from the sounder through the platforms to the mission.

    time: when the sounder fired [s] (simulated).
    x_true, y_true: the transducer's true position (world ENU, m); for scoring only.
    x_est, y_est: the transducer's position as the navigation estimates it (world ENU, m);
        what the mission learns from.
    depth_measured: the reported depth below the water surface [m] (positive down); NaN when
        there was no return (``status`` says why).
    depth_true: the bathymetry under the true transducer position [m] (NaN: land / off the grid).
    status: "ok" (a return), "dropout", "out_of_range" (bottom beyond ``max_range_m``) or
        "no_bottom" (no water under the cone).
    """

    time: float
    x_true: float
    y_true: float
    x_est: float
    y_est: float
    depth_measured: float
    depth_true: float
    status: str


def cone_directions(beam_deg: float, rings: int) -> np.ndarray:
    """(n, 3) unit ray directions in the transducer's body frame (looking down -z) filling the cone."""
    half = math.radians(beam_deg) / 2.0
    dirs = [(0.0, 0.0, -1.0)]
    for k in range(1, rings + 1):
        angle = half * k / rings
        count = 6 * k  # about even spacing on the cone's cross-section
        for j in range(count):
            az = 2.0 * math.pi * j / count
            dirs.append((math.sin(angle) * math.cos(az), math.sin(angle) * math.sin(az), -math.cos(angle)))
    return np.array(dirs)


class DepthSounder:
    """``ping(t, position, R_world_from_body, speed, bathymetry, estimated_xy)`` -> Ping."""

    def __init__(self, cfg: SounderConfig, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self.period = 1.0 / cfg.rate_hz
        self._rng = rng
        self._dirs_body = cone_directions(cfg.beam_deg, cfg.rings)
        self.scale = cfg.sound_speed_assumed_m_s / cfg.sound_speed_water_m_s

    def shallowest_range(self, position, R_world_from_body, bathymetry: Bathymetry) -> float:
        """Shortest slant range [m] from the transducer to the bottom inside the cone (NaN if none).

        Rays are marched down to ``max_range_m``: a bottom farther than that gives NaN.
        """
        p = np.asarray(position, dtype=float)
        dirs = self._dirs_body @ np.asarray(R_world_from_body, dtype=float).T  # (n, 3) world
        down = -dirs[:, 2]
        if np.any(down <= 0.05):
            return math.nan  # cone near or above the horizon: the boat has capsized
        t_depth = -p[2]
        best = math.inf
        for ranges in self._range_chunks():
            x = p[0] + ranges * dirs[:, 0:1]
            y = p[1] + ranges * dirs[:, 1:2]
            gap = bathymetry.depth_at(x, y) - (t_depth + ranges * down[:, None])  # > 0: in water
            dry = ~(gap > 0.0)  # land / off the grid (NaN) returns like the shallowest bottom
            first = np.argmax(dry, axis=1)
            rows = np.nonzero(dry[np.arange(dry.shape[0]), first] & (first > 0))[0]
            if rows.size:
                j = first[rows]
                g0, g1 = gap[rows, j - 1], gap[rows, j]
                r0, r1 = ranges[0, j - 1], ranges[0, j]
                # Linear interpolation of the crossing between the last wet and first dry sample.
                r = np.where(np.isfinite(g1), r0 + (r1 - r0) * g0 / (g0 - np.nan_to_num(g1)), r0)
                best = min(best, float(np.min(r)))
            if np.isfinite(best) or not np.any(gap[:, 0] > 0.0):
                break  # the chunk's first ray to hit is the shortest: later chunks are farther
        return best if math.isfinite(best) else math.nan

    def _range_chunks(self):
        """Slant ranges (1, m) to sample [m], chunk by chunk (40 steps each, one step overlap).

        Sampling in slant range (the same for every ray) makes the chunks ordered by range, so
        the first chunk in which any ray hits holds the shortest range.
        """
        cfg = self.cfg
        n_steps = int(math.ceil(cfg.max_range_m / cfg.march_step_m))
        chunk = 40
        for start in range(0, n_steps, chunk):
            steps = np.arange(start, min(start + chunk, n_steps) + 1) * cfg.march_step_m
            yield np.minimum(steps, cfg.max_range_m)[None, :]

    def ping(self, t: float, position, R_world_from_body, speed: float, bathymetry: Bathymetry,
             estimated_xy=None) -> Ping:
        """Ping at time ``t`` [s] from the transducer pose, at boat speed ``speed`` [m/s].

        position: the transducer's true position (ENU, m); R_world_from_body: its attitude;
        estimated_xy: where the navigation believes the transducer is (ENU, m), recorded in the
        ping (None: the true position, an ideal navigation).
        """
        x, y = float(position[0]), float(position[1])
        x_est, y_est = (x, y) if estimated_xy is None else (float(estimated_xy[0]), float(estimated_xy[1]))
        under = float(bathymetry.depth_at(position[0], position[1]))
        depth, status = self._measure(position, R_world_from_body, speed, bathymetry, under)
        return Ping(time=float(t), x_true=x, y_true=y, x_est=x_est, y_est=y_est, depth_measured=depth,
                    depth_true=under, status=status)

    def _measure(self, position, R_world_from_body, speed: float, bathymetry: Bathymetry,
                 under: float) -> tuple[float, str]:
        """(reported depth [m] or NaN, status) of one ping; ``under``: the depth below the transducer [m]."""
        cfg = self.cfg
        u_drop, noise = self._rng.random(), self._rng.standard_normal()
        p_drop = cfg.dropout_probability + cfg.aeration_dropout_per_m_s * max(0.0, speed - cfg.aeration_speed_m_s)
        if u_drop < p_drop:
            return math.nan, "dropout"
        slant = self.shallowest_range(position, R_world_from_body, bathymetry)
        if math.isnan(slant):
            no_water = not math.isfinite(under) or under + position[2] <= 0
            return math.nan, "no_bottom" if no_water else "out_of_range"
        draft = -float(position[2]) if cfg.draft_offset_m is None else cfg.draft_offset_m
        depth = slant * self.scale + cfg.noise_m * noise + draft
        if cfg.resolution_m > 0:
            depth = round(depth / cfg.resolution_m) * cfg.resolution_m
        return float(depth), "ok"
