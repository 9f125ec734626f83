"""Rotation maths in plain Python floats (fast for one value; usable from a MuJoCo callback).

Quaternions are MuJoCo's (w, x, y, z).  A rotation vector theta (rad) is the axis times the
angle: R = exp([theta~]).  Matrices are row-major sequences of 9 floats unless stated.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

Floats = Sequence[float] | np.ndarray  #: numbers in a list, tuple or numpy array


def quat_from_rotvec(theta: Floats) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of the rotation vector ``theta`` (rad)."""
    x, y, z = (float(t) for t in theta)
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-12:
        return (1.0, 0.5 * x, 0.5 * y, 0.5 * z)
    s = math.sin(0.5 * angle) / angle
    return (math.cos(0.5 * angle), s * x, s * y, s * z)


def rotvec_from_quat(q: Floats) -> tuple[float, float, float]:
    """Rotation vector (rad, angle in [0, pi]) of the quaternion ``q`` (w, x, y, z; any norm)."""
    w, x, y, z = (float(t) for t in q)
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-300:
        return (0.0, 0.0, 0.0)
    angle = 2.0 * math.atan2(s, w)
    f = angle / s
    return (f * x, f * y, f * z)


def quat_from_matrix(r: Floats) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) of a rotation matrix (row-major 9), Shepperd's method."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
    tr = r00 + r11 + r22
    if tr >= r00 and tr >= r11 and tr >= r22:
        s = 2.0 * math.sqrt(max(1.0 + tr, 0.0))
        return (0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s)
    if r00 >= r11 and r00 >= r22:
        s = 2.0 * math.sqrt(max(1.0 + r00 - r11 - r22, 0.0))
        return ((r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s)
    if r11 >= r22:
        s = 2.0 * math.sqrt(max(1.0 + r11 - r00 - r22, 0.0))
        return ((r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s)
    s = 2.0 * math.sqrt(max(1.0 + r22 - r00 - r11, 0.0))
    return ((r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s)


def rotvec_from_matrix(r: Floats) -> tuple[float, float, float]:
    """log of a rotation matrix (row-major 9) as a rotation vector, rad."""
    return rotvec_from_quat(quat_from_matrix(r))


def relative_matrix(sb: Floats, sa: Floats) -> list[float]:
    """S_B^T S_A for two row-major rotation matrices (9 floats each), row-major."""
    return [
        sb[i] * sa[j] + sb[3 + i] * sa[3 + j] + sb[6 + i] * sa[6 + j]
        for i in range(3)
        for j in range(3)
    ]


def matrix_from_rotvec(theta: Floats) -> np.ndarray:
    """3x3 rotation matrix exp([theta~]) (numpy; not for the callback)."""
    w, x, y, z = quat_from_rotvec(theta)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])
