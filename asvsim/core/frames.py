"""Frames, rotations and angles: the one home of the package's rotation and angle helpers.

Conventions (DESIGN.md): world ENU (x east, y north, z up), body FLU (x forward, y left,
z up); angles in radians; yaw 0 = facing east, positive counter-clockwise. An attitude is
R_world_from_body (body vectors into the world), from ZYX Euler angles
R = Rz(yaw) Ry(pitch) Rx(roll) or from a unit quaternion (w, x, y, z), MuJoCo's order.

Per-step code (the physics step, the EKF's prediction) inlines the same formulas on local
floats, where a call per step would cost more than the arithmetic.
"""

from __future__ import annotations

import math

import numpy as np


def wrap_angle(angle: float) -> float:
    """``angle`` [rad] wrapped to (-pi, pi] (the one convention of the package)."""
    wrapped = math.remainder(angle, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


def rotation_zyx(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R_world_from_body (3, 3) for ZYX Euler angles [rad] (ENU world, FLU body)."""
    sr, cr = math.sin(roll), math.cos(roll)
    sp, cp = math.sin(pitch), math.cos(pitch)
    sy, cy = math.sin(yaw), math.cos(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def rotate_xy(roll: float, pitch: float, yaw: float, b0: float, b1: float, b2: float):
    """Rows 0, 1 of R(roll, pitch, yaw) b and their Euler-angle derivatives.

    Returns (ax, ay, [dax/droll, dax/dpitch, dax/dyaw], [day/droll, day/dpitch, day/dyaw]).
    With g = Rx(roll) b and h = Ry(pitch) g: a = Rz(yaw) h, so d/dyaw rotates (ax, ay) by 90 deg,
    dh/dpitch = (h2, 0, -h0) and dh/droll = (sin(pitch) g1, -g2, cos(pitch) g1).
    """
    sr, cr = math.sin(roll), math.cos(roll)
    sp, cp = math.sin(pitch), math.cos(pitch)
    sy, cy = math.sin(yaw), math.cos(yaw)
    g1 = cr * b1 - sr * b2
    g2 = sr * b1 + cr * b2
    h0 = cp * b0 + sp * g2
    h2 = -sp * b0 + cp * g2
    ax = cy * h0 - sy * g1
    ay = sy * h0 + cy * g1
    return (ax, ay, [cy * sp * g1 + sy * g2, cy * h2, -ay], [sy * sp * g1 - cy * g2, sy * h2, ax])


def up_in_body(roll: float, pitch: float) -> np.ndarray:
    """The world's up axis in body axes (3,) at ``roll``, ``pitch`` [rad]: the last row of R."""
    return np.array([-math.sin(pitch), math.cos(pitch) * math.sin(roll), math.cos(pitch) * math.cos(roll)])


def quat_rotation_rows(qw: float, qx: float, qy: float, qz: float) -> tuple:
    """Rows of R_world_from_body for a unit quaternion (w, x, y, z), as plain floats."""
    return ((1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy - qw * qz), 2.0 * (qx * qz + qw * qy)),
            (2.0 * (qx * qy + qw * qz), 1.0 - 2.0 * (qx * qx + qz * qz), 2.0 * (qy * qz - qw * qx)),
            (2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy)))


def euler_zyx(R) -> tuple[float, float, float]:
    """(roll, pitch, yaw) [rad] of a rotation matrix (rows indexable as R[i][j]), ZYX.

    Pitch in [-pi/2, pi/2] (a rounding-error |R[2][0]| > 1 is clipped), roll and yaw in [-pi, pi].
    """
    roll = math.atan2(R[2][1], R[2][2])
    pitch = math.asin(max(-1.0, min(1.0, -R[2][0])))
    yaw = math.atan2(R[1][0], R[0][0])
    return roll, pitch, yaw


def into_axes_xy(angle: float, x: float, y: float) -> tuple[float, float]:
    """The world-plane vector (x, y) in axes rotated by ``angle`` [rad] (CCW): (along, left).

    With ``angle`` the yaw, a world velocity becomes body (surge, sway); with a path angle, an
    offset becomes (along-track, cross-track).
    """
    c, s = math.cos(angle), math.sin(angle)
    return x * c + y * s, -x * s + y * c


def skew(a) -> np.ndarray:
    """S(a) (3, 3) with S(a) b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
