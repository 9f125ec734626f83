"""The linearisation of a pms MuJoCo model at its reference pose (qpos0), in one place.

At the reference pose the site Jacobians give, per connection, the small-angle kinematics
B_c = [S_B^T (Jp_A - Jp_B); S_B^T (Jr_A - Jr_B)] (6 x nv): the relative translation of the
mount point as a point of A with respect to B, and the relative rotation, in the LCS
(S_B = site frame of B = R_B A_m^T).  For per-direction coefficients k_c (N/m along u v w,
N m/rad about u v w) the stiffness is K = sum_c B_c^T diag(k_c) B_c; the same sum with the
mount damping (N s/m, N m s/rad) gives the damping matrix C.  The mass matrix M comes from
``mj_fullM``.  Used by the static preload (origin slopes), ``settle``'s scheme (origin and
largest slopes) and the dynamics' time step and default duration (largest / origin slopes
with the mount damping).

The rest is pure maths on (M, K, C): the spectral radius of one semi-implicit Euler step with
explicit spring and damper forces, the largest stable step, and the modal decay rates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Sequence

import numpy as np

from pms_mujoco.tolerances import STABLE_RADIUS

SitePairs = Sequence[tuple[int, int, bool]]  #: per connection (site on A, site on B, B is the world)
STABILITY_SAFETY = 0.5  #: the dynamic time step = this x the largest stable step
BISECTION_STEPS = 40  #: bisection steps of ``largest_stable_step`` (relative accuracy 2^-40)


@dataclass(frozen=True)
class Linearization:
    """Connection kinematics and mass matrix of a model at its reference pose.

    Attributes:
        kinematics: (nc, 6, nv) B_c (rows: translation u v w, m per unit of qvel; rotation
            u v w, rad per unit of qvel).
        mass: (nv, nv) mass matrix, kg and kg m^2 (MuJoCo's qvel space).
    """

    kinematics: np.ndarray
    mass: np.ndarray

    def combine(self, coefficients) -> np.ndarray:
        """sum_c B_c^T diag(coefficients[c]) B_c (nv, nv) for (nc, 6) per-direction
        coefficients: slopes (N/m, N m/rad) give K, damping (N s/m, N m s/rad) gives C."""
        k = np.asarray(coefficients, float).reshape(self.kinematics.shape[0], 6)
        return np.einsum("cin,ci,cim->nm", self.kinematics, k, self.kinematics)


def connection_kinematics(m, d, site_pairs: SitePairs) -> np.ndarray:
    """B_c (nc, 6, nv) at the pose in ``d`` (kinematics must be current).

    Args:
        m, d: MjModel and MjData.
        site_pairs: per connection (site id on A, site id on B, B is the world).
    """
    import mujoco

    nv = m.nv
    out = np.zeros((len(site_pairs), 6, nv))
    jpa, jra = np.zeros((3, nv)), np.zeros((3, nv))
    jpb, jrb = np.zeros((3, nv)), np.zeros((3, nv))
    for c, (sa, sb, b_world) in enumerate(site_pairs):
        mujoco.mj_jacSite(m, d, jpa, jra, sa)
        if b_world:
            jpb[:] = 0.0
            jrb[:] = 0.0
        else:
            mujoco.mj_jacSite(m, d, jpb, jrb, sb)
        sbt = d.site_xmat[sb].reshape(3, 3).T
        out[c, :3] = sbt @ (jpa - jpb)
        out[c, 3:] = sbt @ (jra - jrb)
    return out


def linearize(m, site_pairs: SitePairs, d=None) -> Linearization:
    """B (``connection_kinematics``) and M (``mj_fullM``) at the reference pose qpos0 of the
    compiled model ``m`` (no passive callback needed).  ``d``: an MjData to use (its qpos is
    set to qpos0 and its kinematics, com and mass matrix computed; a new one when None)."""
    import mujoco

    if d is None:
        d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_crb(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    return Linearization(connection_kinematics(m, d, site_pairs), M)


def frequencies(K: np.ndarray, M: np.ndarray) -> np.ndarray:
    """Angular frequencies (rad/s) of K x = w^2 M x (negative round-off clipped to 0)."""
    return np.sqrt(np.maximum(np.linalg.eigvals(np.linalg.solve(M, K)).real, 0.0))


def spectral_radius(M: np.ndarray, K: np.ndarray, C: np.ndarray, h: float) -> float:
    """Spectral radius of one semi-implicit Euler step of length h (s) with explicit forces
    -K x - C v: v+ = v + h M^-1 (-K x - C v), x+ = x + h v+ (pure maths)."""
    n = M.shape[0]
    a = np.linalg.solve(M, np.hstack([K, C]))
    ak, ac = a[:, :n], a[:, n:]
    av = np.hstack([-h * ak, np.eye(n) - h * ac])
    ax = np.hstack([np.eye(n), np.zeros((n, n))]) + h * av
    return float(np.abs(np.linalg.eigvals(np.vstack([ax, av]))).max())


def flip_step(M: np.ndarray, K: np.ndarray, C: np.ndarray) -> float | None:
    """The smallest step h (s) at which an eigenvalue of the semi-implicit Euler step reaches
    -1 (a flip), or None when there is none.  With x_n = z^n X the step gives
    (z - 1)^2 M + h (z - 1) C + h^2 z K = 0; at z = -1 that is 4 M - 2 h C - h^2 K = 0, i.e.
    with mu = 1 / h the quadratic eigenproblem (mu^2 M - mu C / 2 - K / 4) X = 0, whose largest
    real eigenvalue gives h = 1 / mu (one eigenvalue problem of size 2 nv)."""
    n = M.shape[0]
    a = np.linalg.solve(M, np.hstack([K, C]))
    companion = np.block([[np.zeros((n, n)), np.eye(n)], [0.25 * a[:, :n], 0.5 * a[:, n:]]])
    mu = np.linalg.eigvals(companion)
    real = mu.real[(np.abs(mu.imag) <= 1e-9 * np.abs(mu).max()) & (mu.real > 0)] if mu.size else mu.real
    return 1.0 / float(real.max()) if real.size else None


def largest_stable_step(M: np.ndarray, K: np.ndarray, C: np.ndarray) -> float:
    """The largest time step (s) for which semi-implicit Euler with explicit forces -K x - C v
    is stable (spectral radius <= STABLE_RADIUS).

    Usually the stability is lost by a flip (an eigenvalue through -1): ``flip_step`` gives
    that step directly, and it is accepted when the spectral radius is <= STABLE_RADIUS just
    below it (1 - 1e-9) and above just beyond it (1 + 1e-6).  Otherwise: bisection below
    2 / omega_max (the undamped limit; damping only lowers it), BISECTION_STEPS steps."""
    h = flip_step(M, K, C)
    if (h is not None and spectral_radius(M, K, C, h * (1 - 1e-9)) <= STABLE_RADIUS
            and spectral_radius(M, K, C, h * (1 + 1e-6)) > STABLE_RADIUS):
        return h
    w = float(frequencies(K, M).max())
    lo, hi = 0.0, 2.0 / max(w, 1e-9)
    if spectral_radius(M, K, C, hi) <= STABLE_RADIUS:
        return hi
    for _ in range(BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        if spectral_radius(M, K, C, mid) <= STABLE_RADIUS:
            lo = mid
        else:
            hi = mid
    return lo


@dataclass(frozen=True)
class Modes:
    """Damped modes of M x'' + C x' + K x = 0 (eigenvalues lambda of the first-order form,
    one per complex-conjugate pair, zero modes left out).

    Attributes:
        decay: (k,) decay rates -Re(lambda), 1/s (amplitude ~ exp(-decay t)).
        frequency_hz: (k,) damped frequencies |Im(lambda)| / 2 pi, Hz (0: overdamped).
        damping_ratio: (k,) -Re(lambda) / |lambda| (modal damping ratio; 1 when overdamped).
    """

    decay: np.ndarray
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray

    @property
    def slowest_decay(self) -> float:
        """The smallest decay rate, 1/s (math.inf when there is no mode)."""
        return float(self.decay.min()) if self.decay.size else math.inf


def damped_modes(M: np.ndarray, K: np.ndarray, C: np.ndarray, zero_tol: float = 1e-9) -> Modes:
    """The damped modes of (M, K, C) (see ``Modes``).  Eigenvalues with |lambda| below
    ``zero_tol`` x the largest (free mechanisms) are left out."""
    n = M.shape[0]
    a = np.linalg.solve(M, np.hstack([K, C]))
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-a[:, :n], -a[:, n:]]])
    lam = np.linalg.eigvals(A)
    big = float(np.abs(lam).max()) if lam.size else 0.0
    lam = lam[(np.abs(lam) > zero_tol * big) & (lam.imag >= 0.0)]
    return Modes(-lam.real, np.abs(lam.imag) / (2 * math.pi), -lam.real / np.abs(lam))
