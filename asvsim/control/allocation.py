"""Thrust allocation for two fixed stern thrusters, yaw moment first.

Thruster i pushes along body x with thrust T_i in [-max_reverse, max_forward] [N]; the
left one sits at y = +l, the right one at y = -l (FLU), so

    X = T_L + T_R,    N = l (T_R - T_L).

Writing T_L = c - d/2, T_R = c + d/2 separates a common mode c = X/2 (surge) from a
differential d = N/l (yaw). When the demand is infeasible the differential is kept (and
clipped only to what the thrusters can ever give, max_forward + max_reverse), and the
common mode is clipped into the interval that still leaves room for it: heading
authority is never traded for speed. A boat that loses heading authority in a hard
speed demand cannot recover its course, whereas a little lost speed costs only time.
"""

from __future__ import annotations


def allocate(surge_force: float, yaw_moment: float, lever: float,
             max_forward: float, max_reverse: float) -> tuple[float, float]:
    """Thrusts (T_left, T_right) [N] for a demanded surge force [N] and yaw moment [N m].

    Exact when feasible; otherwise the yaw moment is honoured first (see module doc).
    """
    span = max_forward + max_reverse
    diff = min(max(yaw_moment / lever, -span), span)
    half = 0.5 * abs(diff)
    # Common-mode interval keeping both thrusters inside their limits with this differential.
    lo = -max_reverse + half
    hi = max_forward - half
    common = min(max(0.5 * surge_force, lo), hi)
    return common - 0.5 * diff, common + 0.5 * diff
