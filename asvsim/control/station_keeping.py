"""Station keeping at a point for an underactuated (no sway thrust) boat.

The boat cannot push sideways, so it holds a point by pointing its bow at it and
controlling surge along the bow. With hysteresis on the aiming (aim once farther than
reaim_radius, stop re-aiming once inside aim_radius and keep that heading) a steady
disturbance (wind, current) pushes the boat downstream of the point, where aiming at
the point means facing into the disturbance: the boat settles bow-to-weather, the one
attitude in which surge alone can balance the push. The along-bow distance drives the
surge reference, whose integral action then removes the steady offset along the bow.
"""

from __future__ import annotations

import math

from asvsim.control.config import ParkGains
from asvsim.core.frames import into_axes_xy


class StationKeeper:
    """Commanded heading [rad] and surge speed [m/s] that hold the boat at a target point (ENU, m)."""

    def __init__(self, gains: ParkGains) -> None:
        self.gains = gains
        self.aiming = True
        self.hold_heading = None

    def reset(self) -> None:
        self.aiming, self.hold_heading = True, None

    def reference(self, x: float, y: float, yaw: float, target: tuple[float, float]) -> tuple[float, float]:
        """(heading command [rad], surge-speed command [m/s]) for the boat at (x, y) with heading yaw."""
        g = self.gains
        dx, dy = target[0] - x, target[1] - y
        dist = math.hypot(dx, dy)
        if dist > g.reaim_radius:
            self.aiming = True
        elif dist < g.aim_radius:
            if self.aiming or self.hold_heading is None:
                self.hold_heading = yaw
            self.aiming = False
        heading = math.atan2(dy, dx) if self.aiming or self.hold_heading is None else self.hold_heading
        along, _ = into_axes_xy(yaw, dx, dy)
        speed = min(max(g.speed_gain * along, -g.reverse_fraction * g.max_speed), g.max_speed)
        return heading, speed
