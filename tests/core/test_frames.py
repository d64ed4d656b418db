"""Rotations and angles (asvsim.core.frames) against independent constructions: elementary
rotations multiplied out, MuJoCo's quaternion conversion, numpy's cross product, finite differences."""

import math

import mujoco
import numpy as np
import pytest

from asvsim.core.frames import (euler_zyx, into_axes_xy, quat_rotation_rows, rotate_xy, rotation_zyx, skew,
                                up_in_body, wrap_angle)

RNG = np.random.default_rng(11)
#: (roll, pitch, yaw) [rad] away from gimbal lock, yaw over the whole circle.
ANGLES = RNG.uniform([-1.2, -1.4, -math.pi], [1.2, 1.4, math.pi], size=(25, 3))


def elementary(axis: int, angle: float) -> np.ndarray:
    """The right-handed rotation by ``angle`` about coordinate axis ``axis``, written out."""
    c, s = math.cos(angle), math.sin(angle)
    i, j = (axis + 1) % 3, (axis + 2) % 3
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def test_rotation_zyx_is_yaw_after_pitch_after_roll():
    for roll, pitch, yaw in ANGLES:
        expected = elementary(2, yaw) @ elementary(1, pitch) @ elementary(0, roll)
        np.testing.assert_allclose(rotation_zyx(roll, pitch, yaw), expected, atol=1e-14)
    # Yaw 0 faces east, positive counter-clockwise: the bow at yaw 90 deg points north.
    np.testing.assert_allclose(rotation_zyx(0.0, 0.0, math.pi / 2) @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)


def test_quaternion_rows_match_mujoco_and_the_euler_matrix():
    for roll, pitch, yaw in ANGLES:
        quat = np.empty(4)
        mujoco.mju_euler2Quat(quat, np.array([roll, pitch, yaw]), "XYZ")   # MuJoCo's name for Rz Ry Rx
        mat = np.empty(9)
        mujoco.mju_quat2Mat(mat, quat)
        rows = np.array(quat_rotation_rows(*quat))
        np.testing.assert_allclose(rows, mat.reshape(3, 3), atol=1e-14)
        np.testing.assert_allclose(rows, rotation_zyx(roll, pitch, yaw), atol=1e-14)


def test_euler_zyx_inverts_rotation_zyx_and_survives_rounding_at_gimbal_lock():
    for angles in ANGLES:
        np.testing.assert_allclose(euler_zyx(rotation_zyx(*angles)), angles, atol=1e-12)
        # Rows as tuples of floats (the physics step's form) give the same angles.
        assert euler_zyx(tuple(map(tuple, rotation_zyx(*angles)))) == euler_zyx(rotation_zyx(*angles))
    R = rotation_zyx(0.0, math.pi / 2, 0.0)
    R[2, 0] = -1.0 - 1e-15                                       # a rounding error past the pole
    assert euler_zyx(R)[1] == math.pi / 2


def test_into_axes_xy_is_the_inverse_yaw_rotation():
    for _, _, angle in ANGLES:
        v = RNG.normal(size=2)
        expected = (rotation_zyx(0.0, 0.0, angle).T @ [v[0], v[1], 0.0])[:2]
        np.testing.assert_allclose(into_axes_xy(angle, *v), expected, atol=1e-14)
    # A boat heading north sailing north: all surge, no sway.
    assert into_axes_xy(math.pi / 2, 0.0, 2.0) == pytest.approx((2.0, 0.0), abs=1e-15)


def test_up_in_body_is_the_world_vertical_seen_from_the_hull():
    for roll, pitch, yaw in ANGLES:
        np.testing.assert_allclose(up_in_body(roll, pitch), rotation_zyx(roll, pitch, yaw).T @ [0.0, 0.0, 1.0],
                                   atol=1e-14)


def test_skew_is_the_cross_product_matrix():
    for _ in range(10):
        a, b = RNG.normal(size=3), RNG.normal(size=3)
        np.testing.assert_allclose(skew(a) @ b, np.cross(a, b), atol=1e-14)
        np.testing.assert_array_equal(skew(a), -skew(a).T)


def test_wrap_angle_is_the_half_open_interval_minus_pi_to_pi():
    # atan2(sin, cos) is an independent wrap (to [-pi, pi]); the two agree away from the boundary.
    for a in np.linspace(-20.0, 20.0, 4001):
        w = wrap_angle(a)
        assert -math.pi < w <= math.pi
        assert w == pytest.approx(math.atan2(math.sin(a), math.cos(a)), abs=1e-12)
    # On the boundary both ends map to +pi: one convention for the sensors, EKF and guidance.
    assert wrap_angle(-math.pi) == math.pi and wrap_angle(math.pi) == math.pi
    assert wrap_angle(3.0 * math.pi) == math.pi


def test_rotate_xy_derivatives_match_finite_differences():
    rng = np.random.default_rng(0)
    for _ in range(20):
        angles = rng.uniform([-0.5, -0.5, -math.pi], [0.5, 0.5, math.pi])
        b = rng.normal(size=3)
        ax, ay, dax, day = rotate_xy(*angles, *b)
        assert np.allclose([ax, ay], (rotation_zyx(*angles) @ b)[:2])
        for i in range(3):
            d = np.zeros(3)
            d[i] = 1e-6
            hi = rotate_xy(*(angles + d), *b)
            lo = rotate_xy(*(angles - d), *b)
            assert (hi[0] - lo[0]) / 2e-6 == pytest.approx(dax[i], abs=1e-6)
            assert (hi[1] - lo[1]) / 2e-6 == pytest.approx(day[i], abs=1e-6)
