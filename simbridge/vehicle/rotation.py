"""Attitude conversions, written once: quaternion <-> ZYX Euler angles (with the wrapped yaw
error the controllers steer by), quaternion -> rotation matrix, yaw.

Quaternions are (w, x, y, z), unit, rotating body FRD vectors into NED; Euler angles are ZYX
(yaw about down, then pitch, then roll), yaw clockwise from north. Plain floats, no numpy: the
controllers call :func:`attitude_terms` every physics step (see :mod:`simbridge.vehicle.quadrotor`).
"""

from __future__ import annotations

import math
from math import asin, atan2, sqrt

_PI = math.pi
_TWO_PI = 2.0 * math.pi

Matrix3 = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]
# attitude_terms' (roll, pitch, yaw, yaw_error, sin_pitch, cos_yaw, sin_yaw)
AttitudeTerms = tuple[float, float, float, float, float, float, float]


def attitude_terms(
    qw: float, qx: float, qy: float, qz: float, yaw_target_rad: float
) -> AttitudeTerms:
    """``(roll, pitch, yaw, yaw_error, sin_pitch, cos_yaw, sin_yaw)``: the Euler angles in rad,
    ``yaw_target_rad - yaw`` wrapped to [-pi, pi), and the terms the angles come from.

    ``sin_pitch`` is taken before clipping to [-1, 1] for ``asin``; ``cos_yaw, sin_yaw`` are the
    direction of the body x axis over the floor (both 0 when it points straight up or down). One
    call gives a controller all it needs: wrapping the yaw error in a second call cost 2.5 % of a
    Minidrone update and 1 % of a cascade update (``redline-bench-controller``).
    """
    yy = qy * qy
    roll = atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + yy))
    s = 2.0 * (qw * qy - qz * qx)
    pitch = asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
    hx = 1.0 - 2.0 * (yy + qz * qz)  # the body x axis: north and east components
    hy = 2.0 * (qw * qz + qx * qy)
    try:
        hn = 1.0 / sqrt(hx * hx + hy * hy)
    except ZeroDivisionError:  # the body x axis is vertical
        hn = 0.0
    yaw = atan2(hy, hx)
    return roll, pitch, yaw, (yaw_target_rad - yaw + _PI) % _TWO_PI - _PI, s, hx * hn, hy * hn


def euler_from_quaternion(qw: float, qx: float, qy: float, qz: float) -> tuple[float, float, float]:
    """(roll, pitch, yaw) in rad."""
    roll, pitch, yaw, _, _, _, _ = attitude_terms(qw, qx, qy, qz, 0.0)
    return roll, pitch, yaw


def yaw_from_quaternion(qw: float, qx: float, qy: float, qz: float) -> float:
    """Yaw in rad: the heading of the body x axis, clockwise from north."""
    return attitude_terms(qw, qx, qy, qz, 0.0)[2]


def quaternion_from_euler(
    roll_rad: float, pitch_rad: float, yaw_rad: float
) -> tuple[float, float, float, float]:
    """(w, x, y, z) of the ZYX Euler angles (body -> NED)."""
    cr, sr = math.cos(roll_rad / 2), math.sin(roll_rad / 2)
    cp, sp = math.cos(pitch_rad / 2), math.sin(pitch_rad / 2)
    cy, sy = math.cos(yaw_rad / 2), math.sin(yaw_rad / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def rotation_from_quaternion(qw: float, qx: float, qy: float, qz: float) -> Matrix3:
    """Body -> NED rotation matrix (rows = NED axes) of a unit quaternion."""
    xx, yy, zz = qx * qx, qy * qy, qz * qz
    xy, xz, yz = qx * qy, qx * qz, qy * qz
    wx, wy, wz = qw * qx, qw * qy, qw * qz
    return (
        (1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy)),
        (2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx)),
        (2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy)),
    )
