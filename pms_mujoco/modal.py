"""The modes of the MuJoCo model at a pose, from MuJoCo's own forces, and a ringdown check.

Linearisation (``linearize_at``).  At a pose (qpos; the reference, or MuJoCo's own static
answer for a load case, ``statics.newton_static``) with qvel = 0 and the mount-force callback
installed with the load, the generalized force Q = qfrc_passive - qfrc_bias (``mj_forward``:
mount forces and the load in qfrc_passive, gravity in qfrc_bias, the struts' gravcomp in
qfrc_passive) is differentiated by central differences, the pose perturbed by
``mj_integratePos`` with step FD_STEP (1e-6 m or rad) along each dof:

    K[:, j] = -(Q(q (+) h e_j) - Q(q (-) h e_j)) / (2 h)        (nv, nv), N/m, N m/rad, ...

and ``mj_fullM`` gives the mass matrix M (kg, kg m^2).  Both are in MuJoCo's qvel space: per
free body the world translation of its origin and the rotation in its BODY frame.  At a
loaded point K need not be symmetric (the load keeps its world directions).

Modes (``modes_of``).  ``massless``: the strut dofs are condensed statically,
K = Kpp - Kps Kss^+ Ksp (pseudo-inverse: a strut roll that nothing holds carries nothing),
with the kept dofs' block of M (the powertrain's, first, and a subframe's: a [[body]] keeps
its mass; so does a strut whose mass the model gives, when the caller names only the others);
otherwise K phi = w^2 M phi on all nv dofs with the struts' own mass (the MJCF's strut
bodies).  The shapes are returned in world axes: with
T = blkdiag(I, R_b) per body (R_b the body's rotation), phi_world = T phi and
M_world = T M T^T, K_world = T K T^T, the congruence that leaves the frequencies unchanged;
so the powertrain's shapes and kinetic energy distribution are in the PCS axes of the
analytic side (translation of the CG, rotation about the world axes).

Ringdown (``ringdown``).  From the static pose displaced along one mode shape (with the
struts' mass; amplitude ``amplitude`` m or rad on its largest component), at rest, no
damping, the model is stepped with MuJoCo's semi-implicit Euler at a time step h; the modal
coordinate (the M-weighted projection of the displacement from the pose on the mode shape)
is recorded and its frequency measured from its zero crossings (linear interpolation; the
first and last crossings span whole half periods).  Semi-implicit Euler rings at
w_h = (2 / h) asin(w h / 2): ``accurate_timestep`` picks h so that this shift is below
TIMESTEP_SHIFT (1e-5) relative for the highest mode rung.

Nothing here uses pms_analytic's kinematics or modes (see ``pms.layers``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pms_mujoco.callbacks import undamped_mount_forces
from pms_mujoco.forces import mount_forces
from pms_mujoco.system import MjSystem
from pms_mujoco.tolerances import (FD_STEP, MAX_RINGDOWN_STEP, PINV_RCOND, RINGDOWN_AMPLITUDE, RINGDOWN_PERIODS,
                                   TIMESTEP_SHIFT)


@dataclass(frozen=True)
class MjLinearization:
    """MuJoCo's linearisation at a pose.

    Attributes:
        qpos: (nq,) the pose.
        stiffness: (nv, nv) K = -dQ/dq (qvel space; N/m, N/rad, N m/m, N m/rad).
        mass: (nv, nv) ``mj_fullM`` (kg, kg m^2).
        residual: max |Q| at the pose with qvel = 0, N and N m (0 at an equilibrium).
        rotations: (nb, 3, 3) each moving body's rotation (body to world) at the pose.
        dof_adr: first dof of each moving body (powertrain first).
        load: (force N, moment N m) applied at the CG, world axes.
        strut_bodies: indices (into ``dof_adr``) of the strut bodies: the dofs a massless
            reading condenses (a subframe keeps its mass).
    """

    qpos: np.ndarray
    stiffness: np.ndarray
    mass: np.ndarray
    residual: float
    rotations: np.ndarray
    dof_adr: tuple[int, ...]
    load: tuple[tuple[float, ...], tuple[float, ...]]
    strut_bodies: tuple[int, ...] = ()

    def to_world(self) -> np.ndarray:
        """T (nv, nv) = blkdiag(I3, R_b) per body: qvel space to world axes (x_world = T x)."""
        nv = self.stiffness.shape[0]
        T = np.eye(nv)
        for b, a in enumerate(self.dof_adr):
            T[a + 3:a + 6, a + 3:a + 6] = self.rotations[b]
        return T


@dataclass(frozen=True)
class MjModes:
    """Modes of the MuJoCo linearisation, in world axes.

    Attributes:
        massless: the strut dofs were condensed (their mass ignored).
        lam: (k,) w^2 ascending, rad^2/s^2 (k = 6 when massless without a subframe, nv otherwise).
        frequencies_hz: (k,) f = sign(w^2) sqrt(|w^2|) / 2 pi, Hz.
        shapes: (n, k) mode shapes as columns, world axes, SI (n = 6 when massless, nv).
        mass: (n, n) the mass matrix in world axes (M_world = T M T^T).
        stiffness: (n, n) the (condensed) stiffness in world axes.
        powertrain_share: (k,) share of each mode's kinetic energy in the powertrain dofs
            (phi^T M phi over those dofs / the whole), 0-1.
        imaginary_part: largest |Im| of an eigenvalue relative to the largest |eigenvalue|.
    """

    massless: bool
    lam: np.ndarray
    frequencies_hz: np.ndarray
    shapes: np.ndarray
    mass: np.ndarray
    stiffness: np.ndarray
    powertrain_share: np.ndarray
    imaginary_part: float

    def powertrain_modes(self) -> np.ndarray:
        """Indices of the six modes with the largest powertrain share, ascending in frequency."""
        if self.massless and len(self.lam) == 6:
            return np.arange(6)
        return np.sort(np.argsort(-self.powertrain_share, kind="stable")[:6])

    def strut_modes(self) -> np.ndarray:
        """Indices of the other modes (the struts' own), ascending; empty when massless."""
        return np.setdiff1d(np.arange(len(self.lam)), self.powertrain_modes())


def _generalized_force(system: MjSystem, d, qpos: np.ndarray) -> np.ndarray:
    """Q = qfrc_passive - qfrc_bias at qpos, qvel = 0 (the callback must be installed)."""
    import mujoco

    d.qpos[:] = qpos
    d.qvel[:] = 0.0
    d.qacc[:] = 0.0
    mujoco.mj_forward(system.model, d)
    return d.qfrc_passive - d.qfrc_bias


def linearize_at(system: MjSystem, qpos: np.ndarray | None = None, load=None, h: float = FD_STEP) -> MjLinearization:
    """K (central differences of MuJoCo's own generalized forces, step ``h``) and M
    (``mj_fullM``) at ``qpos`` (None: the reference qpos0) under ``load`` ((force N, moment
    N m) at the CG in world axes, a LoadCase, a case name or None); see the module docstring."""
    import mujoco

    from pms_mujoco.statics import _resolve_load

    m = system.model
    load = _resolve_load(system, load)
    q0 = np.array(m.qpos0 if qpos is None else qpos, dtype=float)
    d = mujoco.MjData(m)
    nv = m.nv
    K = np.zeros((nv, nv))
    plus, minus, e = np.zeros_like(q0), np.zeros_like(q0), np.zeros(nv)
    with mount_forces(system, load):
        residual = float(np.max(np.abs(_generalized_force(system, d, q0))))
        for j in range(nv):
            e[:] = 0.0
            e[j] = 1.0
            plus[:] = q0
            minus[:] = q0
            mujoco.mj_integratePos(m, plus, e, h)
            mujoco.mj_integratePos(m, minus, e, -h)
            K[:, j] = -(_generalized_force(system, d, plus) - _generalized_force(system, d, minus)) / (2.0 * h)
        d.qpos[:] = q0
        mujoco.mj_forward(m, d)
        M = np.zeros((nv, nv))
        mujoco.mj_fullM(m, d, M)
    rotations = np.array([d.xmat[b].reshape(3, 3) for b in system.body_ids])
    return MjLinearization(q0, K, M, residual, rotations, tuple(system.dof_adr),
                           (tuple(load[0]), tuple(load[1])), tuple(system.strut_bodies))


def condense(K: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Static condensation on the dofs ``keep``: K_kk - K_ks K_ss^+ K_sk."""
    rest = np.setdiff1d(np.arange(K.shape[0]), keep)
    if not rest.size:
        return K[np.ix_(keep, keep)].copy()
    Kss_pinv = np.linalg.pinv(K[np.ix_(rest, rest)], rcond=PINV_RCOND)
    return K[np.ix_(keep, keep)] - K[np.ix_(keep, rest)] @ Kss_pinv @ K[np.ix_(rest, keep)]


def eigen(K: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """w^2 ascending (real parts), real eigenvectors (columns) and the relative imaginary
    part of K phi = w^2 M phi (the general eigenproblem: K may be non-symmetric)."""
    lam, vec = np.linalg.eig(np.linalg.solve(M, K))
    order = np.argsort(lam.real)
    lam, vec = lam[order], vec[:, order]
    imag = float(np.abs(lam.imag).max() / max(float(np.abs(lam).max()), 1e-300))
    k = np.argmax(np.abs(vec), axis=0)
    phase = vec[k, np.arange(vec.shape[1])]
    vec = (vec * (np.abs(phase) / np.where(phase == 0, 1.0, phase))).real
    return lam.real, vec, imag


def frequencies_hz(lam: np.ndarray) -> np.ndarray:
    """Hz of eigenvalues w^2 (rad^2/s^2); a negative one as -sqrt(|w^2|) / 2 pi."""
    return np.sign(lam) * np.sqrt(np.abs(lam)) / (2.0 * math.pi)


def modes_of(lin: MjLinearization, massless: bool = True, condensed: Sequence[int] | None = None) -> MjModes:
    """The modes of ``lin`` in world axes (see the module docstring): the strut dofs condensed
    (``massless``; the powertrain's and a subframe's dofs kept, the powertrain's first) or kept
    with their mass.  ``condensed``: the strut bodies (indices into ``lin.dof_adr``) that
    ``massless`` condenses (default every strut body; a strut left out keeps its mass)."""
    T = lin.to_world()
    Kw = T @ lin.stiffness @ T.T
    Mw = T @ lin.mass @ T.T
    pt = np.arange(lin.dof_adr[0], lin.dof_adr[0] + 6)
    if massless:
        bodies = lin.strut_bodies if condensed is None else tuple(condensed)
        struts = [d for b in bodies for d in range(lin.dof_adr[b], lin.dof_adr[b] + 6)]
        others = [d for d in range(Kw.shape[0]) if d not in struts and d not in pt]
        keep = np.concatenate([pt, np.array(others, dtype=int)])  # the powertrain's rows first
        K, M = condense(Kw, keep), Mw[np.ix_(keep, keep)]
        pt = np.arange(6)
    else:
        K, M = Kw, Mw
    lam, phi, imag = eigen(K, M)
    if massless and len(lam) == 6:
        share = np.ones(len(lam))
    else:
        total = np.einsum("ij,ij->j", phi, M @ phi)
        sub = phi[pt]
        share = np.einsum("ij,ij->j", sub, M[np.ix_(pt, pt)] @ sub) / total
    return MjModes(massless, lam, frequencies_hz(lam), phi, M, K, share, imag)


def powertrain_shape(modes: MjModes, lin: MjLinearization, j: int) -> np.ndarray:
    """The powertrain's six components (world axes, SI) of mode ``j``."""
    if modes.massless:
        return modes.shapes[:6, j].copy()
    a = lin.dof_adr[0]
    return modes.shapes[a:a + 6, j].copy()


def semi_implicit_shift(omega: float, h: float) -> float:
    """Relative frequency shift of semi-implicit Euler at step h (s) for an undamped mode of
    angular frequency omega (rad/s): (2 / h) asin(omega h / 2) / omega - 1 (nan when
    omega h >= 2, unstable)."""
    x = omega * h / 2.0
    return math.asin(x) / x - 1.0 if 0.0 < x < 1.0 else (0.0 if x == 0.0 else math.nan)


def accurate_timestep(omega: float, shift: float = TIMESTEP_SHIFT, cap: float = MAX_RINGDOWN_STEP) -> float:
    """The time step (s, at most ``cap``) at which semi-implicit Euler shifts a mode of
    angular frequency ``omega`` (rad/s) by less than ``shift`` relative: the shift is
    (w h)^2 / 24 + O((w h)^4), so h = 0.9 sqrt(24 shift) / w."""
    if omega <= 0.0:
        return cap
    return min(cap, 0.9 * math.sqrt(24.0 * shift) / omega)


@dataclass(frozen=True)
class Ringdown:
    """One free oscillation started in a mode shape.

    Attributes:
        mode: the mode's index in the ``MjModes`` it was started from.
        linear_hz: that mode's linear frequency, Hz.
        measured_hz: the oscillation's frequency from its zero crossings, Hz.
        relative_error: measured / linear - 1.
        dt: the time step, s.
        shift: the semi-implicit Euler shift predicted at that step for this mode (relative).
        steps: time steps run.
        crossings: zero crossings used.
        amplitude: initial displacement on the shape's largest component, m or rad.
        decay: the modal coordinate's largest |value| over the last period / its first
            (1 for an undamped linear oscillation; a drift shows nonlinearity or mixing).
    """

    mode: int
    linear_hz: float
    measured_hz: float
    relative_error: float
    dt: float
    shift: float
    steps: int
    crossings: int
    amplitude: float
    decay: float


def zero_crossing_frequency(t: np.ndarray, y: np.ndarray) -> tuple[float, int]:
    """Frequency (Hz) of a sampled oscillation from its zero crossings (linear interpolation
    between the samples either side), and the number of crossings: (n - 1) half periods
    between the first and the last.  (nan, n) with fewer than 3 crossings."""
    s = np.signbit(y)
    idx = np.flatnonzero(s[1:] != s[:-1])
    if idx.size < 3:
        return math.nan, int(idx.size)
    t0, t1, y0, y1 = t[idx], t[idx + 1], y[idx], y[idx + 1]
    tc = t0 - y0 * (t1 - t0) / (y1 - y0)
    return (idx.size - 1) / (2.0 * (tc[-1] - tc[0])), int(idx.size)


def ringdown(system: MjSystem, lin: MjLinearization, modes: MjModes, j: int,
             amplitude: float = RINGDOWN_AMPLITUDE, periods: float = RINGDOWN_PERIODS,
             dt: float | None = None) -> Ringdown:
    """Ring mode ``j`` of ``modes`` (from ``modes_of(lin, massless=False)``, so that the
    struts move in their own share of it) about ``lin.qpos`` under ``lin.load``, no damping,
    for ``periods`` periods at time step ``dt`` (default ``accurate_timestep`` of the mode),
    and measure its frequency (see the module docstring)."""
    import mujoco

    if modes.massless:
        raise ValueError("ringdown: start from the modes with the struts' mass (modes_of(lin, massless=False))")
    m = system.model
    f = float(modes.frequencies_hz[j])
    if not f > 0.0:
        raise ValueError(f"ringdown: mode {j} has no positive frequency ({f!r} Hz)")
    omega = 2.0 * math.pi * f
    h = accurate_timestep(omega) if dt is None else float(dt)
    n_steps = int(math.ceil(periods / (f * h)))
    T = lin.to_world()
    phi_q = T.T @ modes.shapes[:, j]  # qvel space (T orthogonal)
    phi_q = phi_q * (amplitude / float(np.max(np.abs(phi_q))))
    weight = lin.mass @ phi_q  # M-weighted projection onto the shape
    norm = float(phi_q @ weight)
    d = mujoco.MjData(m)
    saved = (m.opt.timestep, m.dof_damping.copy())
    ys = np.empty(n_steps + 1)
    ts = np.arange(n_steps + 1) * h
    dq = np.zeros(m.nv)
    try:
        m.opt.timestep = h
        m.dof_damping[:] = 0.0
        d.qpos[:] = lin.qpos
        mujoco.mj_integratePos(m, d.qpos, phi_q, 1.0)
        d.qvel[:] = 0.0
        with undamped_mount_forces(system, d, lin.load, stepping=True):
            for k in range(n_steps + 1):
                mujoco.mj_differentiatePos(m, dq, 1.0, lin.qpos, d.qpos)
                ys[k] = float(dq @ weight) / norm
                if k < n_steps:
                    mujoco.mj_step(m, d)
    finally:
        m.opt.timestep = saved[0]
        m.dof_damping[:] = saved[1]
    measured, n = zero_crossing_frequency(ts, ys)
    per = max(2, int(round(1.0 / (f * h))))
    decay = float(np.max(np.abs(ys[-per:])) / max(float(np.max(np.abs(ys[:per]))), 1e-300))
    return Ringdown(j, f, measured, measured / f - 1.0, h, semi_implicit_shift(omega, h), n_steps, n,
                    amplitude, decay)
