"""Plain-float load models called every physics step: cross-flow drag and wind.

Both take and return body-frame (FLU) quantities at the body origin, SI units.
They are written with scalars, not arrays, because they run ~10^5 times per
simulated quarter hour and numpy's per-call overhead would dominate.
"""

from __future__ import annotations

import math

HALF_PI = 0.5 * math.pi


def _square_moments(v: float, r: float, a: float, b: float) -> tuple[float, float]:
    """(integral, first moment) of (v + x r)^2 over x in [a, b]."""
    a2, b2 = a * a, b * b
    a3, b3 = a2 * a, b2 * b
    i0 = v * v * (b - a) + v * r * (b2 - a2) + r * r * (b3 - a3) / 3.0
    i1 = 0.5 * v * v * (b2 - a2) + 2.0 * v * r * (b3 - a3) / 3.0 + 0.25 * r * r * (b2 * b2 - a2 * a2)
    return i0, i1


def crossflow(v: float, r: float, a: float, b: float) -> tuple[float, float]:
    """Exact strip integrals I = int s|s| dx and J = int x s|s| dx, s = v + x r, x in [a, b].

    Cross-flow drag (Hoerner strip theory) is then Y = -k I and N = -k J with
    k = 0.5 rho C_d T. s|s| is a signed square on each side of the point where
    the local lateral velocity changes sign, so the integral is split there and
    done in closed form: no quadrature error, a few dozen flops.
    """
    sa, sb = v + a * r, v + b * r
    if sa * sb >= 0.0:
        i0, i1 = _square_moments(v, r, a, b)
        return (i0, i1) if sa + sb >= 0.0 else (-i0, -i1)
    x0 = -v / r
    i0a, i1a = _square_moments(v, r, a, x0)
    i0b, i1b = _square_moments(v, r, x0, b)
    if sa < 0.0:
        return i0b - i0a, i1b - i1a
    return i0a - i0b, i1a - i1b


def wind_constants(wind: dict, length: float, air_density: float) -> tuple[float, ...]:
    """(kf, kl, ratio, delta, s_l, length) of :func:`wind_loads` from a hull's ``wind_*`` numerics."""
    area_f, area_l = wind["wind_frontal_area"], wind["wind_lateral_area"]
    cdl_af, cdt = wind["wind_cd_longitudinal"], wind["wind_cd_transverse"]
    # C_Dl / C_Dt with C_Dl referred to A_L; a hull without side area has no cross-force term
    ratio = cdl_af * area_f / (area_l * cdt) if area_l > 0 and cdt > 0 else 1.0
    return (0.5 * air_density * area_f * cdl_af, 0.5 * air_density * area_l * cdt, ratio,
            wind["wind_cross_force"], wind["wind_lateral_centroid_x"], length)


def wind_loads(au: float, av: float, kf: float, kl: float, ratio: float, delta: float,
               s_l: float, length: float) -> tuple[float, float, float]:
    """Blendermann (1994) wind force and yaw moment from the relative air velocity.

    au, av: velocity of the air relative to the hull, body axes [m/s].
    kf = 0.5 rho_a A_F C_Dl,AF and kl = 0.5 rho_a A_L C_Dt [kg/m]; ratio =
    C_Dl / C_Dt with C_Dl = C_Dl,AF A_F / A_L; delta the cross-force parameter;
    s_l the lateral area's centroid (body x) and length the reference length [m].

    With gamma the angle the wind comes *from*, measured from the bow (0 = head
    wind, +90 deg = from port/left), and V the relative air speed:
        den = 1 - delta/2 (1 - C_Dl/C_Dt) sin^2(2 gamma)
        X = -kf V^2 cos(gamma) / den      (head wind pushes aft)
        Y = -kl V^2 sin(gamma) / den      (wind from port pushes to starboard)
        N = x_e Y,  x_e = s_l - 0.18 (|gamma| - pi/2) length
    The centre of effort x_e moves to the windward end (forward in a head wind,
    aft in a following one), which is Blendermann's fit for C_N / C_Y.
    Returns (X [N], Y [N], N [N m]).
    """
    v2 = au * au + av * av
    if v2 == 0.0:
        return 0.0, 0.0, 0.0
    speed = math.sqrt(v2)
    cg = -au / speed
    sg = -av / speed
    s2 = 2.0 * sg * cg
    den = 1.0 - 0.5 * delta * (1.0 - ratio) * s2 * s2
    x = -kf * v2 * cg / den
    y = -kl * v2 * sg / den
    x_e = s_l - 0.18 * (math.atan2(abs(sg), cg) - HALF_PI) * length
    return x, y, x_e * y
