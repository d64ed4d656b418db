"""Fixed stern thrusters: normalised command -> shaft speed (first-order lag) -> thrust.

Command unit: each thruster takes ``c`` in [-1, 1], the *demanded shaft speed
as a fraction of its maximum* in that direction (c = 1: full ahead, c = -1:
full astern). The shaft speed ``n`` (same normalisation) follows the demand
with a first-order lag, dn/dt = (c - n) / tau, integrated exactly over a step
with the demand held constant:

    n(t + dt) = c + (n(t) - c) exp(-dt / tau).

Thrust follows the propeller law T = k n|n|, with different constants ahead
and astern (a propeller is less efficient backwards), written here through the
maxima: T = T_fwd n^2 for n >= 0 and T = -T_rev n^2 for n < 0 [N], along body +x.
Saturation is the command range itself: |c| <= 1 so |n| <= 1.
"""

from __future__ import annotations

import math

import numpy as np


def lag_factor(dt: float, time_constant: float) -> float:
    """exp(-dt / tau): the weight of the old shaft speed after one step of ``dt`` [s]."""
    if not time_constant > 0:
        raise ValueError(f"thruster time constant must be > 0 s, got {time_constant!r}")
    return math.exp(-dt / time_constant)


def thrust(n: np.ndarray | float, max_forward: float, max_reverse: float) -> np.ndarray:
    """Thrust [N] at normalised shaft speed ``n`` in [-1, 1] (propeller law k n|n|)."""
    n = np.asarray(n, dtype=float)
    return np.where(n >= 0.0, max_forward * n * n, -max_reverse * n * n)


def command_for_thrust(force: np.ndarray | float, max_forward: float, max_reverse: float) -> np.ndarray:
    """Steady-state command giving ``force`` [N] (inverse of :func:`thrust`), saturated to [-1, 1]."""
    force = np.asarray(force, dtype=float)
    n = np.where(force >= 0.0, np.sqrt(np.abs(force) / max_forward), -np.sqrt(np.abs(force) / max_reverse))
    return np.clip(n, -1.0, 1.0)
