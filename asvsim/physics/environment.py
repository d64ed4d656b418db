"""Wind and current fields acting on the boat (world frame ENU, SI).

Directions are given in degrees at the edge (configs) as the direction the air
or water moves *toward*, in the ENU convention: 0 = toward east, 90 = toward
north (so a "westerly" wind, blowing from the west, has ``toward_deg = 0``).

Wind: mean speed U and direction plus an Ornstein-Uhlenbeck gust on the speed
(and optionally on the direction),

    dg = -g / tau dt + K sqrt(2 / tau) dW      (stationary std K, correlation exp(-|t|/tau)),

sampled exactly at the update instants: g_{k+1} = g_k e^{-h/tau} + K sqrt(1 - e^{-2h/tau}) xi,
xi ~ N(0, 1), so the statistics do not depend on the update period h. The gust
starts in its stationary distribution. The wind speed is clipped at zero.

Current: uniform part + an analytic gyre (a divergence-free vortex with peak
tangential speed ``gyre_speed`` at ``gyre_radius``) + an optional gridded field
(npz with x (nx,), y (ny,), u (ny, nx), v (ny, nx), bilinear, edge values
outside), all multiplied by a slow modulation 1 + a sin(2 pi t / T). Forces act
through the velocity relative to the water (see asvsim.physics.vessel).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from asvsim.errors import ConfigError
from asvsim.physics.config import CurrentConfig, WindConfig
from asvsim.core.rng import stream
from asvsim.core.io import read_npz






class Wind:
    """Wind velocity (ENU, [m/s]) at the boat; gusts from the ``environment.wind`` random stream."""

    def __init__(self, cfg: WindConfig, seed: int) -> None:
        self.cfg = cfg
        self._rng = stream(seed, "environment.wind")
        self._mean_dir = math.radians(cfg.toward_deg)
        self._dir_std = math.radians(cfg.direction_std_deg)
        # stationary start: the first sample is drawn even when K = 0, so the
        # stream's use does not depend on the configured strength
        z = self._rng.standard_normal(2)
        self._gust = cfg.gust_std * float(z[0])
        self._dgust = self._dir_std * float(z[1])
        self._time = 0.0

    def advance_to(self, t: float) -> tuple[float, float]:
        """Move the gust processes to time ``t`` [s] (exact OU transition) and return (wx, wy)."""
        h = t - self._time
        if h < 0:
            raise ValueError(f"wind time must not go backwards ({t} < {self._time})")
        if h > 0:
            z = self._rng.standard_normal(2)
            c = self.cfg
            a = math.exp(-h / c.gust_time_constant_s)
            self._gust = a * self._gust + c.gust_std * math.sqrt(1 - a * a) * float(z[0])
            b = math.exp(-h / c.direction_time_constant_s)
            self._dgust = b * self._dgust + self._dir_std * math.sqrt(1 - b * b) * float(z[1])
            self._time = t
        return self.velocity()

    def velocity(self) -> tuple[float, float]:
        """Current wind velocity (wx, wy) [m/s] ENU."""
        speed = max(0.0, self.cfg.mean_speed + self._gust)
        d = self._mean_dir + self._dgust
        return speed * math.cos(d), speed * math.sin(d)


class Current:
    """Current velocity field (ENU, [m/s]) as a function of position [m] and time [s]."""

    def __init__(self, cfg: CurrentConfig) -> None:
        self.cfg = cfg
        d = math.radians(cfg.toward_deg)
        self._uniform = (cfg.speed * math.cos(d), cfg.speed * math.sin(d))
        self._grid = _load_grid(cfg.grid_file) if cfg.grid_file else None

    def velocity(self, x: float, y: float, t: float) -> tuple[float, float]:
        """(cx, cy) [m/s] at (x, y) [m] ENU and time t [s]."""
        c = self.cfg
        cx, cy = self._uniform
        if c.gyre_speed != 0.0:
            dx, dy = x - c.gyre_center[0], y - c.gyre_center[1]
            s = (dx * dx + dy * dy) / (c.gyre_radius * c.gyre_radius)
            # v_theta(r) = V (r/R) exp((1 - r^2/R^2)/2): peak V at r = R, divergence-free
            k = c.gyre_speed / c.gyre_radius * math.exp(0.5 * (1.0 - s))
            cx -= k * dy
            cy += k * dx
        if self._grid is not None:
            gx, gy = self._grid.at(x, y)
            cx += gx
            cy += gy
        if c.variation_amplitude != 0.0:
            f = 1.0 + c.variation_amplitude * math.sin(2.0 * math.pi * t / c.variation_period_s)
            cx *= f
            cy *= f
        return cx, cy


@dataclass(frozen=True, eq=False)
class _Grid:
    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    v: np.ndarray

    def at(self, x: float, y: float) -> tuple[float, float]:
        """Bilinear value at (x, y); outside the grid the nearest edge value."""
        fx = min(max((x - self.x[0]) / (self.x[1] - self.x[0]), 0.0), self.x.size - 1.000001)
        fy = min(max((y - self.y[0]) / (self.y[1] - self.y[0]), 0.0), self.y.size - 1.000001)
        i, j = int(fx), int(fy)
        tx, ty = fx - i, fy - j
        out = []
        for a in (self.u, self.v):
            lo = a[j, i] + tx * (a[j, i + 1] - a[j, i])
            hi = a[j + 1, i] + tx * (a[j + 1, i + 1] - a[j + 1, i])
            out.append(float(lo + ty * (hi - lo)))
        return out[0], out[1]


def _load_grid(path: str) -> _Grid:
    p = Path(path)
    key = "vessel.current.grid_file"
    try:
        arrays = read_npz(p, ("x", "y", "u", "v"), ConfigError)
        arrays = {k: np.asarray(arrays[k], dtype=float) for k in ("x", "y", "u", "v")}
    except ConfigError as exc:
        raise ConfigError(f"{key}: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{key}: {p}: x, y, u and v must be real numbers ({exc})") from None
    x, y, u, v = arrays["x"], arrays["y"], arrays["u"], arrays["v"]
    if x.ndim != 1 or y.ndim != 1 or x.size < 2 or y.size < 2:
        raise ConfigError(f"{key}: {p}: x and y must be 1-D with >= 2 values")
    for name, axis in (("x", x), ("y", y)):
        steps = np.diff(axis)
        if not (np.all(steps > 0) and np.allclose(steps, steps[0], rtol=1e-6)):
            raise ConfigError(f"{key}: {p}: {name} must be increasing and evenly spaced")
    for name, a in (("u", u), ("v", v)):
        if a.shape != (y.size, x.size):
            raise ConfigError(f"{key}: {p}: {name} must have shape (ny, nx) = {(y.size, x.size)}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ConfigError(f"{key}: {p}: {name} has non-finite values")
    return _Grid(x, y, u, v)
