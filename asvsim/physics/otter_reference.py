"""Fossen's Otter USV as published (NED/FRD), and its one-time conversion to our FLU frame.

Source: Fossen (2021), Handbook of Marine Craft Hydrodynamics and Motion
Control, 2nd ed., and the MSS toolbox's Otter model; figures collected in
reference/figures.md. Everything here is in Fossen's body frame (x forward,
y starboard, z down) at his CO (midships, on the waterline) until
:func:`flu_model_values` converts it. ``asvsim/models/otter.xml`` holds those
converted values; tests check that the file, loaded by our code, reproduces
these matrices through the conversion.

Conversion NED/FRD -> ENU/FLU in the body: a rotation by pi about x,
T = diag(1, -1, -1): vectors v -> T v, tensors A -> T A T^T, 6-DOF matrices
with T6 = diag(T, T).
"""

from __future__ import annotations

import math

import numpy as np

from asvsim.core.frames import skew
from asvsim.physics.vessel_params import GRAVITY

RHO = 1025.0           # sea water [kg/m^3]
G = GRAVITY            # 9.81, as in Fossen's reference [m/s^2]
HULL_MASS = 55.0       # [kg]
HULL_CG = np.array([0.2, 0.0, -0.2])        # NED [m]
PAYLOAD_MASS = 25.0
PAYLOAD_POS = np.array([0.05, 0.0, -0.35])  # NED [m]
L, B = 2.0, 1.08
B_PONT = 0.25
Y_PONT = 0.395
CW_PONT, CB_PONT = 0.75, 0.4
LCF = -0.2             # published centre of flotation, x from the CO [m]
U_MAX = 6 * 0.5144     # 6 knots [m/s]
K_POS, K_NEG = 0.01108, 0.006445       # [N / (rad/s)^2]
N_MAX, N_MIN = 103.9, -101.7           # shaft speed limits [rad/s]
T_N = 0.1                              # shaft-speed lag [s]
ZETA = (0.3, 0.2, 0.4)                 # heave, roll, pitch damping ratios
T_SWAY, T_YAW = 1.0, 1.0               # [s]
# our section shape (not published): vertical sides over the top 20 % of the draft,
# a power-law bottom below, so heave sees a wall-sided waterline
CHINE_FRACTION = 0.8
PUBLISHED_M_DIAG = (85.5, 162.5, 135.0, 24.9, 45.5, 42.7)
PUBLISHED_G_DIAG = (0.0, 0.0, 7541.0, 967.0, 2743.0, 0.0)
PUBLISHED_D_DIAG = (77.6, 162.5, 605.0, 62.0, 267.0, 42.7)

T3 = np.diag([1.0, -1.0, -1.0])
T6 = np.diag([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])


def ned_to_flu_vector(v: np.ndarray) -> np.ndarray:
    """A body vector (3,) or 6-DOF vector (6,) from FRD to FLU."""
    v = np.asarray(v, dtype=float)
    return (T3 if v.shape == (3,) else T6) @ v


def ned_to_flu_matrix(a: np.ndarray) -> np.ndarray:
    """A 3x3 tensor or a 6x6 matrix (mass, damping, restoring) from FRD to FLU."""
    a = np.asarray(a, dtype=float)
    t = T3 if a.shape == (3, 3) else T6
    return t @ a @ t.T


def published() -> dict:
    """The Otter's quantities, NED/FRD at the CO, computed as Fossen's model does.

    Note Fossen's inertia: the hull's radii of gyration give Ig_CG for the hull
    mass only; the parallel-axis terms for the (combined) CG and the payload are
    added to it, and the result is then treated as the inertia about the
    combined CG when M_RB is moved to the CO. We reproduce that literally, since
    the published matrices come from it.
    """
    m = HULL_MASS + PAYLOAD_MASS
    rg = (HULL_MASS * HULL_CG + PAYLOAD_MASS * PAYLOAD_POS) / m
    ig_cg = HULL_MASS * np.diag([(0.4 * B) ** 2, (0.25 * L) ** 2, (0.25 * L) ** 2])
    ig = ig_cg - HULL_MASS * skew(rg) @ skew(rg) - PAYLOAD_MASS * skew(PAYLOAD_POS) @ skew(PAYLOAD_POS)
    S = skew(rg)
    m_rb = np.block([[m * np.eye(3), -m * S], [m * S, ig - m * S @ S]])
    added = np.array([0.1 * HULL_MASS, 1.5 * HULL_MASS, 1.0 * HULL_MASS,
                      0.2 * ig[0, 0], 0.8 * ig[1, 1], 1.7 * ig[2, 2]])
    M = m_rb + np.diag(added)

    volume = m / RHO
    draft = volume / (2 * CB_PONT * B_PONT * L)
    aw_pont = CW_PONT * L * B_PONT
    i_t = 2 * (L * B_PONT ** 3 / 12 * (6 * CW_PONT ** 3 / ((1 + CW_PONT) * (1 + 2 * CW_PONT)))
               + aw_pont * Y_PONT ** 2)
    i_l = 0.8 * 2 * L ** 3 * B_PONT / 12
    kb = (5 * draft / 2 - 0.5 * volume / (L * B_PONT)) / 3
    kg = draft - rg[2]
    gm_t = kb + i_t / volume - kg
    gm_l = kb + i_l / volume - kg
    g_cf = np.diag([0.0, 0.0, RHO * G * 2 * aw_pont, RHO * G * volume * gm_t, RHO * G * volume * gm_l, 0.0])
    # damping from the natural frequencies at the CF, as the reference model does
    w = [math.sqrt(g_cf[i, i] / M[i, i]) for i in (2, 3, 4)]
    D = np.diag([24.4 * G / U_MAX, M[1, 1] / T_SWAY, 2 * ZETA[0] * w[0] * M[2, 2],
                 2 * ZETA[1] * w[1] * M[3, 3], 2 * ZETA[2] * w[2] * M[4, 4], M[5, 5] / T_YAW])
    H = np.eye(6)
    H[:3, 3:] = skew(np.array([LCF, 0.0, 0.0])).T
    g_co = H.T @ g_cf @ H
    return {"mass": m, "rg": rg, "Ig": ig, "M_RB": m_rb, "added_mass": added, "M": M, "D": D,
            "G_CF": g_cf, "G": g_co, "volume": volume, "draft": draft, "aw": 2 * aw_pont,
            "I_T": i_t, "I_L": i_l, "yaw_quadratic": 10.0 * D[5, 5],
            "max_forward": K_POS * N_MAX ** 2, "max_reverse": K_NEG * N_MIN ** 2}


def planform_coefficients(x_f: float) -> np.ndarray:
    """Quadratic planform p(xi) = c0 + c1 xi + c2 xi^2 (L = 2 m so xi = x) reproducing
    the published pontoon waterplane area (Cw L B) and longitudinal inertia I_L about
    the centre of flotation, with the centre of flotation at body x = ``x_f``."""
    ref = published()
    half = L / 2
    area_p, il_p = ref["aw"] / 2, ref["I_L"] / 2
    # area: B half (2 c0 + 2 c2 / 3); first moment: B half^2 (2 c1 / 3); second: B half^3 (2 c0/3 + 2 c2/5)
    A = np.array([[2.0, 0.0, 2.0 / 3.0],
                  [0.0, 2.0 / 3.0, 0.0],
                  [2.0 / 3.0, 0.0, 2.0 / 5.0]])
    rhs = np.array([area_p / (B_PONT * half), x_f * area_p / (B_PONT * half ** 2),
                    (il_p + area_p * x_f ** 2) / (B_PONT * half ** 3)])
    return np.linalg.solve(A, rhs)


def flu_model_values() -> dict:
    """The numbers written into asvsim/models/otter.xml (FLU, at the CO).

    One deliberate change: the centre of flotation (and buoyancy) is put under
    the CG (x_f = x_g) instead of 0.2 m aft, because Fossen's linear model never
    needs the two to balance but a hull integrated from its geometry would trim
    by about 6 degrees. The restoring about the centre of flotation is unchanged.
    """
    ref = published()
    com = ned_to_flu_vector(ref["rg"])
    inertia = ned_to_flu_matrix(ref["Ig"])
    return {
        "mass": ref["mass"], "com": com, "inertia_com": inertia,
        "added_mass": ref["added_mass"], "linear_damping": np.diag(ned_to_flu_matrix(ref["D"])),
        "keel_z": -ref["draft"], "chine_height": CHINE_FRACTION * ref["draft"],
        # vertical prismatic coefficient Cb / Cw = k / (n + 1) + (1 - k), k = chine / draft
        "section_exponent": CHINE_FRACTION / (CB_PONT / CW_PONT - 1.0 + CHINE_FRACTION) - 1.0,
        "planform": planform_coefficients(float(com[0])),
        "pontoon_y": (Y_PONT, -Y_PONT), "yaw_quadratic": ref["yaw_quadratic"],
        "max_forward": ref["max_forward"], "max_reverse": ref["max_reverse"],
    }
