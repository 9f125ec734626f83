"""Finite rotations: the exponential and logarithm maps of SO(3), on stacks (..., 3)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pms_analytic.model.tolerances import SMALL_ANGLE  # rad: below it the series forms are used

#: [v~].flat = v @ SKEW9: the cross-product matrix as one product (each entry has one
#: non-zero term, so it is exact) - a few numpy calls, cheaper than stacking on small stacks
SKEW9 = np.zeros((3, 9))
for _i, _j, _k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    SKEW9[_k, 3 * _i + _j] = -1.0  # [v~]_ij = -eps_ijk v_k
    SKEW9[_k, 3 * _j + _i] = 1.0
#: R.flat @ VEE9 = (R32 - R23, R13 - R31, R21 - R12): twice the skew part of R as a vector
VEE9 = SKEW9.T.copy()


def skew(v: np.ndarray) -> np.ndarray:
    """[v~] (..., 3, 3) of vectors v (..., 3), so that [v~] w = v x w."""
    v = np.asarray(v, dtype=float)
    return (v @ SKEW9).reshape(v.shape[:-1] + (3, 3))


_I3 = np.eye(3)


def _by_angle(a2: np.ndarray, series: Callable[[np.ndarray], tuple[np.ndarray, ...]],
              exact: Callable[[np.ndarray], tuple[np.ndarray, ...]]) -> tuple[np.ndarray, ...]:
    """Coefficients of the rotation maps at squared angles a2: ``series(a2)`` (tuple of
    arrays) where the angle is below SMALL_ANGLE, ``exact(a)`` elsewhere - the same values
    as np.where(small, series, exact(where(small, 1, a))), without evaluating the side no
    angle needs (most calls have all angles on one side)."""
    a = np.sqrt(a2)
    small = a < SMALL_ANGLE
    if not small.any():
        return exact(a)
    if small.all():
        return series(a2)
    return tuple(np.where(small, lo, hi) for lo, hi in zip(series(a2), exact(np.where(small, 1.0, a))))


def expmap(theta: np.ndarray) -> np.ndarray:
    """R = exp([theta~]) (Rodrigues) for rotation vectors theta (..., 3), rad -> (..., 3, 3)."""
    theta = np.asarray(theta, dtype=float)
    a2 = np.einsum("...i,...i->...", theta, theta)
    s, c = _by_angle(a2, lambda a2: (1.0 - a2 / 6.0 + a2 * a2 / 120.0, 0.5 - a2 / 24.0 + a2 * a2 / 720.0),
                     lambda a: (np.sin(a) / a, (1.0 - np.cos(a)) / (a * a)))
    K = skew(theta)
    return _I3 + s[..., None, None] * K + c[..., None, None] * (K @ K)


def logmap(R: np.ndarray) -> np.ndarray:
    """Rotation vector theta (..., 3), rad, of rotation matrices R (..., 3, 3); angles below
    pi - 1e-6 (a mount is never turned that far)."""
    R = np.asarray(R, dtype=float)
    v = 0.5 * (R.reshape(R.shape[:-2] + (9,)) @ VEE9)  # 0.5 (R32 - R23, ...), each difference rounded once
    sin_a = np.sqrt(np.add.reduce(v * v, axis=-1))  # |v| (as np.linalg.norm, fewer calls)
    cos_a = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    a = np.arctan2(sin_a, cos_a)
    small = a < SMALL_ANGLE
    if small.any():
        factor = np.where(small, 1.0 + a * a / 6.0, a / np.where(small, 1.0, sin_a))
    else:
        factor = a / sin_a
    return factor[..., None] * v


def principal_rotation_vector(theta: np.ndarray) -> np.ndarray:
    """The rotation vectors theta (..., 3), rad, of the same rotations at their principal
    value, |theta| <= pi: theta (1 - 2 pi k / |theta|) with k = round(|theta| / (2 pi)),
    since exp([theta~]) turns by |theta| about theta / |theta| and a whole turn is none.
    Vectors already within pi are returned unchanged (bit for bit)."""
    theta = np.asarray(theta, dtype=float)
    a = np.linalg.norm(theta, axis=-1)
    k = np.round(a / (2.0 * np.pi))
    factor = np.where(k > 0, 1.0 - 2.0 * np.pi * k / np.where(k > 0, a, 1.0), 1.0)
    return np.where((a > np.pi)[..., None], factor[..., None] * theta, theta)


def left_jacobian(theta: np.ndarray) -> np.ndarray:
    """J_l (..., 3, 3) of SO(3) at rotation vectors theta (..., 3), rad: the small rotation
    (world axes) of exp([theta~]) when theta changes by d theta is J_l d theta,
    J_l = I + (1 - cos a) / a^2 [theta~] + (a - sin a) / a^3 [theta~]^2, a = |theta|."""
    theta = np.asarray(theta, dtype=float)
    flat = theta.reshape(-1, 3)
    a2 = np.einsum("mi,mi->m", flat, flat)
    c1, c2 = _by_angle(a2, lambda a2: (0.5 - a2 / 24.0, 1.0 / 6.0 - a2 / 120.0),
                       lambda a: ((1.0 - np.cos(a)) / (a * a), (a - np.sin(a)) / (a ** 3)))
    K = skew(flat)
    out = _I3 + c1[:, None, None] * K + c2[:, None, None] * (K @ K)
    return out.reshape(theta.shape + (3,))


def left_jacobian_inverse(theta: np.ndarray) -> np.ndarray:
    """J_l^-1 (..., 3, 3) at rotation vectors theta (..., 3): d(log Q) = J_l(log Q)^-1 (dQ Q^T)^v,
    J_l^-1 = I - [theta~]/2 + (1/a^2 - (1 + cos a) / (2 a sin a)) [theta~]^2."""
    theta = np.asarray(theta, dtype=float)
    flat = theta.reshape(-1, 3)
    a2 = np.einsum("mi,mi->m", flat, flat)
    coef, = _by_angle(a2, lambda a2: (1.0 / 12.0 + a2 / 720.0,),
                      lambda a: (1.0 / (a * a) - (1.0 + np.cos(a)) / (2.0 * a * np.sin(a)),))
    K = skew(flat)
    out = _I3 - 0.5 * K + coef[:, None, None] * (K @ K)
    return out.reshape(theta.shape + (3,))


def virtual_rotation_columns(M: np.ndarray, x: np.ndarray) -> np.ndarray:
    """M T^-1 for M (..., m, n) of derivatives by the unknowns x (..., n) (per body a
    translation and a rotation vector): each body's rotation columns mapped from d/d(theta)
    to d/d(small rotation about the current pose), T = blkdiag(I, J_l(theta_b)) per body
    (the coordinates of the exact kinematics' tangent stiffness)."""
    n = x.shape[-1]
    nb = n // 6
    Ti = np.linalg.inv(left_jacobian(x.reshape(x.shape[:-1] + (nb, 6))[..., 3:]))  # (..., nb, 3, 3)
    out = M.reshape(M.shape[:-1] + (nb, 6)).copy()
    out[..., 3:] = np.einsum("...mbi,...bij->...mbj", out[..., 3:], Ti)
    return out.reshape(M.shape)
