"""Angle helpers shared by the sensors, the EKF and the guidance laws (radians)."""

from __future__ import annotations

import math


def wrap_angle(angle: float) -> float:
    """``angle`` [rad] wrapped to (-pi, pi] (the one convention of the package)."""
    wrapped = math.remainder(angle, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped
