"""Finite rotations: the exponential and logarithm maps of SO(3), on stacks (..., 3)."""

from __future__ import annotations

import numpy as np

from pms_analytic.model.tolerances import SMALL_ANGLE  # rad: below it the series forms are used


def expmap(theta: np.ndarray) -> np.ndarray:
    """R = exp([theta~]) (Rodrigues) for rotation vectors theta (..., 3), rad -> (..., 3, 3)."""
    theta = np.asarray(theta, dtype=float)
    a2 = np.einsum("...i,...i->...", theta, theta)
    a = np.sqrt(a2)
    small = a < SMALL_ANGLE
    safe = np.where(small, 1.0, a)
    s = np.where(small, 1.0 - a2 / 6.0 + a2 * a2 / 120.0, np.sin(safe) / safe)
    c = np.where(small, 0.5 - a2 / 24.0 + a2 * a2 / 720.0, (1.0 - np.cos(safe)) / (safe * safe))
    x, y, z = theta[..., 0], theta[..., 1], theta[..., 2]
    zero = np.zeros_like(x)
    K = np.stack([np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1), np.stack([-y, x, zero], -1)], -2)
    return np.eye(3) + s[..., None, None] * K + c[..., None, None] * (K @ K)


def logmap(R: np.ndarray) -> np.ndarray:
    """Rotation vector theta (..., 3), rad, of rotation matrices R (..., 3, 3); angles below
    pi - 1e-6 (a mount is never turned that far)."""
    v = 0.5 * np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1)
    sin_a = np.linalg.norm(v, axis=-1)
    cos_a = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    a = np.arctan2(sin_a, cos_a)
    small = a < SMALL_ANGLE
    factor = np.where(small, 1.0 + a * a / 6.0, a / np.where(small, 1.0, sin_a))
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


def _skew(theta: np.ndarray) -> np.ndarray:
    """[theta~] (..., 3, 3) of vectors (..., 3)."""
    x, y, z = theta[..., 0], theta[..., 1], theta[..., 2]
    zero = np.zeros_like(x)
    return np.stack([np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1), np.stack([-y, x, zero], -1)], -2)


def left_jacobian(theta: np.ndarray) -> np.ndarray:
    """J_l (..., 3, 3) of SO(3) at rotation vectors theta (..., 3), rad: the small rotation
    (world axes) of exp([theta~]) when theta changes by d theta is J_l d theta,
    J_l = I + (1 - cos a) / a^2 [theta~] + (a - sin a) / a^3 [theta~]^2, a = |theta|."""
    theta = np.asarray(theta, dtype=float)
    flat = theta.reshape(-1, 3)
    a2 = np.einsum("mi,mi->m", flat, flat)
    a = np.sqrt(a2)
    small = a < SMALL_ANGLE
    safe = np.where(small, 1.0, a)
    c1 = np.where(small, 0.5 - a2 / 24.0, (1.0 - np.cos(safe)) / (safe * safe))
    c2 = np.where(small, 1.0 / 6.0 - a2 / 120.0, (safe - np.sin(safe)) / (safe ** 3))
    K = _skew(flat)
    out = np.eye(3) + c1[:, None, None] * K + c2[:, None, None] * (K @ K)
    return out.reshape(theta.shape + (3,))


def left_jacobian_inverse(theta: np.ndarray) -> np.ndarray:
    """J_l^-1 (..., 3, 3) at rotation vectors theta (..., 3): d(log Q) = J_l(log Q)^-1 (dQ Q^T)^v,
    J_l^-1 = I - [theta~]/2 + (1/a^2 - (1 + cos a) / (2 a sin a)) [theta~]^2."""
    theta = np.asarray(theta, dtype=float)
    flat = theta.reshape(-1, 3)
    a2 = np.einsum("mi,mi->m", flat, flat)
    a = np.sqrt(a2)
    small = a < SMALL_ANGLE
    safe = np.where(small, 1.0, a)
    coef = np.where(small, 1.0 / 12.0 + a2 / 720.0,
                    1.0 / (safe * safe) - (1.0 + np.cos(safe)) / (2.0 * safe * np.sin(safe)))
    K = _skew(flat)
    out = np.eye(3) - 0.5 * K + coef[:, None, None] * (K @ K)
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
