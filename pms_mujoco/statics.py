"""Static equilibria on the MuJoCo side: by damped time-stepping (``settle``) and by Newton on
MuJoCo's inverse-dynamics residual (``newton_static``), and the mount states at any pose.

Poses are (nb, 6) arrays in SI: per moving body (powertrain first, then the struts in order)
the translation of its reference point from the reference pose (m) and the rotation vector
(rad) in world (= PCS) axes, R = exp([theta~]) R_ref with R_ref = I.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from pms_analytic.model import units
from pms_analytic.model.results import MountResult
from pms_analytic.model.tolerances import STABILITY_TOL

from pms_mujoco.callbacks import undamped_mount_forces
from pms_mujoco.forces import load_vector, spring_law
from pms_mujoco.series import MjSeries
from pms_mujoco.linear import frequencies
from pms_mujoco.system import MjSystem, max_slopes, origin_slopes, poses_array, reference_linearization
from pms_mujoco.tolerances import (DIVERGED_TRANSLATION, NEWTON_RESIDUAL_TOL, SETTLE_POSE_TOL,
                                   SETTLE_RESIDUAL_TOL, SETTLE_VELOCITY_TOL)

Vec3 = tuple[float, float, float]



@dataclass(frozen=True)
class MjStatic:
    """A static answer of the MuJoCo model, SI; the views ``cg_translation_mm`` and
    ``cg_rotation_deg`` in the field's units.

    Attributes:
        method: 'settle' or 'newton'.
        converged: True when the stopping rule was met.
        iterations: time steps (settle) or Newton iterations (newton).
        wall_s: wall time of the solve, s.
        max_residual: max |qfrc_inverse| at the final pose with qvel = qacc = 0, N and N m.
        message: what happened (why it stopped).
        poses: (nb, 6) final poses (SI, see the module docstring).
        cg_translation_m: powertrain CG displacement from the reference, m (PCS).
        cg_rotation_rad: powertrain rotation vector, rad (PCS).
        mounts: per-connection states at the final pose.
        load: (force N, moment N m) applied at the CG, PCS axes.
        dt: time step used, s (settle only; 0 for newton).
        warnings: the system's warnings (e.g. an ill-posed strut roll).
        stable: newton only: False when the symmetric part of the stiffness dr/dq at the
            answer has a negative eigenvalue (an unstable equilibrium); None if not checked.
    """

    method: str
    converged: bool
    iterations: int
    wall_s: float
    max_residual: float
    message: str
    poses: np.ndarray
    cg_translation_m: Vec3
    cg_rotation_rad: Vec3
    mounts: tuple[MountResult, ...]
    load: tuple[Vec3, Vec3]
    dt: float = 0.0
    warnings: tuple[str, ...] = field(default=())
    stable: bool | None = None

    @property
    def cg_translation_mm(self) -> Vec3:
        """``cg_translation_m`` in mm."""
        return _vec(units.mm(np.array(self.cg_translation_m)))

    @property
    def cg_rotation_deg(self) -> Vec3:
        """``cg_rotation_rad`` in deg."""
        return _vec(units.deg(np.array(self.cg_rotation_rad)))


def _vec(a) -> Vec3:
    return (float(a[0]), float(a[1]), float(a[2]))


def _resolve_load(system: MjSystem, case_or_load):
    """(force, moment) lists from a case name, a LoadCase, a (force, moment) pair or None."""
    if isinstance(case_or_load, str):
        case_or_load = system.case(case_or_load)
    return load_vector(case_or_load)


def mount_states(system: MjSystem, poses=None) -> tuple[MountResult, ...]:
    """Deflections (m, rad), reactions on side A (N, N m, PCS) and ranges of every
    connection at ``poses`` ((nb, 6) SI; None = the reference), from MuJoCo's site frames."""
    import mujoco

    m, d = system.model, system.data
    d.qpos[:] = system.qpos_from_poses(poses_array(system, poses))
    mujoco.mj_kinematics(m, d)
    xpos, xmat = d.site_xpos.tolist(), d.site_xmat.tolist()
    out = []
    for c in system.connections:
        curves = (*c.translational, *c.rotational)
        e, _, F, M = spring_law(xmat[c.site_a], xmat[c.site_b], xpos[c.site_a], xpos[c.site_b],
                                curves, c.preload, True)
        index = tuple(curves[k].evaluate(e[k])[2] for k in range(6))
        own = [cv.own(x) if isinstance(cv, MjSeries) else x for cv, x in zip(curves, e)]  # the mount's own
        body = [x - o for x, o in zip(e, own)]  # the attachment's (0 where the body side is rigid)
        out.append(MountResult(
            c.name,
            _vec(own[:3]),
            _vec(own[3:]),
            _vec([-x for x in F]),
            _vec([-x for x in M]),
            (index[0], index[1], index[2]), (index[3], index[4], index[5]),
            tuple(cv.index_name for cv in curves),
            _vec(body[:3]), _vec(body[3:]),
        ))
    return tuple(out)


def _residual_at_qpos(system: MjSystem, d, qpos: np.ndarray) -> np.ndarray:
    """qfrc_inverse at qpos with qvel = qacc = 0 (the callback must be installed)."""
    import mujoco

    d.qpos[:] = qpos
    d.qvel[:] = 0.0
    d.qacc[:] = 0.0
    mujoco.mj_inverse(system.model, d)
    return d.qfrc_inverse.copy()


def inverse_residual(system: MjSystem, poses=None, load=None) -> float:
    """max |qfrc_inverse| (N, N m) of ``mj_inverse`` at ``poses`` ((nb, 6) SI; None = the
    reference) with qvel = qacc = 0 and ``load`` ((force, moment), a LoadCase, a case name
    or None) in the callback: zero at an equilibrium."""
    import mujoco

    load = _resolve_load(system, load)
    d = mujoco.MjData(system.model)
    qpos = system.qpos_from_poses(poses_array(system, poses))
    with undamped_mount_forces(system, d, load):
        r = _residual_at_qpos(system, d, qpos)
    return float(np.max(np.abs(r)))


def _result(system: MjSystem, method: str, converged: bool, iterations: int, wall: float,
            residual: float, message: str, qpos: np.ndarray, load, dt: float = 0.0) -> MjStatic:
    poses = system.poses_from_qpos(qpos) if np.all(np.isfinite(qpos)) else np.full((system.nb, 6), np.nan)
    mounts = mount_states(system, poses) if np.all(np.isfinite(poses)) else ()
    return MjStatic(method, converged, iterations, wall, residual, message, poses,
                    _vec(poses[0, :3]), _vec(poses[0, 3:]), mounts,
                    (_vec(load[0]), _vec(load[1])), dt, system.warnings)


# ---------------------------------------------------------------------------------------------
# settle: damped time-stepping


@dataclass(frozen=True)
class SettleScheme:
    """The fictitious masses, damping and time step of ``settle`` (see its docstring).

    Attributes:
        dt: time step, s.
        dof_damping: (nv,) MuJoCo dof damping (N s/m, N m s/rad), integrated implicitly.
        strut_mass: kg and strut_inertia: kg m^2 (isotropic) given to every strut body while
            settling (None when there is no strut).
        omega_min, omega_max: lowest angular frequency at the origin slopes and highest at the
            largest slope of every curve, rad/s (with the settle masses).
    """

    dt: float
    dof_damping: np.ndarray
    strut_mass: float | None
    strut_inertia: float | None
    omega_min: float
    omega_max: float


def settle_scheme(system: MjSystem, dt: float | None = None, courant: float = 1.5) -> SettleScheme:
    """Size the settle masses, damping and time step from the linear stiffness (pure maths on
    the reference-pose Jacobians; no stepping).

    K0 / Kmax: stiffness matrices with every curve at its origin slope / its largest slope.
    Struts (dynamic relaxation): each strut body gets, while settling, a fictitious mass and
    isotropic inertia that put its own highest frequency (strut dofs, powertrain fixed, Kmax)
    at the powertrain's highest one (powertrain dofs, struts fixed, Kmax); with gravcomp the
    strut mass does not enter the static answer.
    Damping: dof damping 2 omega_min diag(M) (mass-proportional, critical for the slowest
    mode; faster modes decay at the same rate omega_min).
    dt (when None): courant / omega_max (semi-implicit Euler is stable for dt omega < 2).
    """
    lin = reference_linearization(system)
    (k0t, k0r), (kmt, kmr) = origin_slopes(system), max_slopes(system)
    K0 = lin.combine(np.hstack([k0t, k0r]))
    Km = lin.combine(np.hstack([kmt, kmr]))
    M = lin.mass.copy()
    p0 = system.dof_adr[0]
    pt = slice(p0, p0 + 6)
    w_pt = float(frequencies(Km[pt, pt], M[pt, pt]).max())
    ms: float | None = None
    inertia = 0.0
    strut_dofs = [system.dof_adr[b] for b in system.strut_bodies]  # a [[body]] keeps its own mass
    for a in strut_dofs:
        t, r = slice(a, a + 3), slice(a + 3, a + 6)
        lt, lr = float(np.linalg.eigvalsh(Km[t, t]).max()), float(np.linalg.eigvalsh(Km[r, r]).max())
        ms = max(ms or 0.0, lt / w_pt ** 2)
        inertia = max(inertia, lr / w_pt ** 2)
    if ms is not None:
        for a in strut_dofs:
            M[a:a + 3, :] = M[:, a:a + 3] = 0.0
            M[a + 3:a + 6, :] = M[:, a + 3:a + 6] = 0.0
            M[a:a + 3, a:a + 3] = ms * np.eye(3)
            M[a + 3:a + 6, a + 3:a + 6] = inertia * np.eye(3)
    w0, wm = frequencies(K0, M), frequencies(Km, M)
    positive = w0[w0 > 1e-6 * max(float(w0.max()), 1e-300)]
    omega_min = float(positive.min()) if positive.size else 1.0
    omega_max = float(max(wm.max(), omega_min))
    h = float(dt) if dt is not None else courant / omega_max
    return SettleScheme(h, 2.0 * omega_min * np.diag(M), ms, inertia, omega_min, omega_max)


def diverged_distance(system: MjSystem) -> float:
    """m: the distance from its reference beyond which ``settle`` takes a body for diverged:
    DIVERGED_TRANSLATION plus twice the largest distance of a mount site from the
    powertrain's reference point (a rigid turn about a mount moves that point by at most
    twice the mount's distance from it)."""
    points = np.array([c.position for c in system.connections], dtype=float).reshape(-1, 3)
    reach = float(np.linalg.norm(points - system.reference[0], axis=1).max()) if len(points) else 0.0
    return DIVERGED_TRANSLATION + 2.0 * reach


def settle(system: MjSystem, case_or_load=None, *, dt: float | None = None, max_steps: int = 20000,
           check_every: int = 10, residual_tol: float = SETTLE_RESIDUAL_TOL,
           velocity_tol: float = SETTLE_VELOCITY_TOL, pose_tol: float = SETTLE_POSE_TOL) -> MjStatic:
    """Static equilibrium by damped time-stepping (dynamic relaxation) from the reference pose.

    The load (a case name, a LoadCase, (force N, moment N m) in PCS axes, or None for the
    weight alone) is applied in full at the CG from t = 0 in the passive callback.

    Scheme (``settle_scheme``, sized from the reference-pose stiffness at the origin slopes,
    K0, and at the largest slope of every curve, Kmax):
    - strut bodies get fictitious masses while settling (mass and isotropic inertia that put
      the strut's own highest frequency at the powertrain's); with gravcomp = 1 the static
      answer does not depend on them (the model's values are restored afterwards);
    - damping: MuJoCo dof damping 2 omega_min diag(M), integrated implicitly by the Euler
      integrator (mass-proportional, critical for the slowest mode, every faster mode decays
      at the same rate); the model's mount damping is not used;
    - dt (unless given) = 1.5 / omega_max (semi-implicit Euler is stable for dt omega < 2).

    Stopping rule, checked every ``check_every`` steps: max |qfrc_inverse| at the current pose
    (qvel = qacc = 0, ``mj_inverse`` with the callback) < residual_tol (N, N m) AND
    max |qvel| < velocity_tol AND max |change of qpos| since the last check < pose_tol.
    Failure (converged False and a message): NaN/Inf or a MuJoCo bad-acceleration warning
    (unstable time step), a body further than ``diverged_distance`` from its reference
    (divergence), or max_steps reached.  A turn is no limit (a settle may pass near half a
    turn on its way to an answer).

    Returns MjStatic with iterations = time steps, dt and wall_s (including the sizing).
    """
    import mujoco

    t0 = time.perf_counter()
    load = _resolve_load(system, case_or_load)
    m = system.model
    scheme = settle_scheme(system, dt)
    d = mujoco.MjData(m)
    probe = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    struts = [system.body_ids[b] for b in system.strut_bodies]
    saved = (m.opt.timestep, m.dof_damping.copy(), m.body_mass[struts].copy(), m.body_inertia[struts].copy())
    bad = int(mujoco.mjtWarning.mjWARN_BADQACC)
    steps, residual, message, ok = 0, math.inf, "", False
    last = d.qpos.copy()
    qadr = system.qpos_adr
    too_far = diverged_distance(system)
    try:
        m.opt.timestep = scheme.dt
        m.dof_damping[:] = scheme.dof_damping
        if struts:
            m.body_mass[struts] = scheme.strut_mass
            m.body_inertia[struts] = scheme.strut_inertia
        with undamped_mount_forces(system, d, load, also=probe, stepping=True) as cb:
            while True:
                for _ in range(check_every):
                    mujoco.mj_step(m, d)
                steps += check_every
                q = d.qpos
                if d.warning[bad].number > 0 or not np.all(np.isfinite(q)) or not np.all(np.isfinite(d.qvel)):
                    message = (f"unstable: NaN/Inf in the state after {steps} steps at dt = {scheme.dt:.3g} s "
                               f"(the time step is too large for the stiffness; omega_max = {scheme.omega_max:.4g} rad/s)"
                               + (f"; MuJoCo: {cb.mujoco_warnings[0]}" if cb.mujoco_warnings else ""))
                    residual = math.nan
                    break
                far = max(float(np.linalg.norm(q[a:a + 3] - system.reference[b])) for b, a in enumerate(qadr))
                rot = float(np.linalg.norm(system.poses_from_qpos(q)[0, 3:]))
                if far > too_far:
                    message = (f"diverged after {steps} steps at dt = {scheme.dt:.3g} s: a body moved "
                               f"{far:.3g} m, the powertrain turned {units.deg(rot):.3g} deg")
                    residual = math.nan
                    break
                residual = float(np.max(np.abs(_residual_at_qpos(system, probe, q))))
                vel = float(np.max(np.abs(d.qvel)))
                moved = float(np.max(np.abs(q - last)))
                last[:] = q
                if residual < residual_tol and vel < velocity_tol and moved < pose_tol:
                    ok = True
                    message = (f"settled in {steps} steps (dt = {scheme.dt:.3g} s): residual "
                               f"{residual:.2g}, |qvel| {vel:.2g}")
                    break
                if steps >= max_steps:
                    message = (f"step limit {max_steps} reached: residual {residual:.3g} N, |qvel| {vel:.3g}, "
                               f"pose change {moved:.3g} per {check_every} steps")
                    break
    finally:
        m.opt.timestep = saved[0]
        m.dof_damping[:] = saved[1]
        if struts:
            m.body_mass[struts] = saved[2]
            m.body_inertia[struts] = saved[3]
    qfinal = d.qpos.copy()
    return _result(system, "settle", ok, steps, time.perf_counter() - t0, residual, message, qfinal,
                   load, scheme.dt)


# ---------------------------------------------------------------------------------------------
# Newton on the inverse-dynamics residual



def _jacobian(system: MjSystem, d, x: np.ndarray, eps: float, out: np.ndarray) -> np.ndarray:
    """dr/dq (nv, nv) at x in MuJoCo's tangent space by ``mjd_inverseFD`` (its output is the
    transpose; ``out`` is the scratch it writes into)."""
    import mujoco

    d.qpos[:] = x
    d.qvel[:] = 0.0
    d.qacc[:] = 0.0
    mujoco.mjd_inverseFD(system.model, d, eps, False, out, None, None, None, None, None, None)
    return out.T.copy()


def stiffness_min_eigenvalue(J: np.ndarray) -> float:
    """Smallest eigenvalue of the symmetric part of the stiffness J = dr/dq, scaled to a unit
    diagonal (D^-1/2 sym(J) D^-1/2, D = |diag J|): its sign is that of the smallest eigenvalue
    of sym(J) itself (Sylvester's law of inertia) but it is free of the units (N/m, N m/rad).
    Negative: the equilibrium is unstable (a buckled strut, a snap-through)."""
    Ks = 0.5 * (J + J.T)
    dg = np.abs(np.diag(Ks))
    dg = np.maximum(dg, 1e-12 * max(float(dg.max()), 1e-300))
    s = 1.0 / np.sqrt(dg)
    return float(np.linalg.eigvalsh(s[:, None] * Ks * s[None, :]).min())


def _newton_iterations(system: MjSystem, d, x: np.ndarray, tol: float, max_iter: int, eps: float):
    """Newton on r(q) = qfrc_inverse from x (changed in place), the callback installed:
    least-squares steps, Armijo backtracking on |r|.
    Returns (converged, iterations, residual vector, message)."""
    import mujoco

    m = system.model
    scratch = np.zeros((m.nv, m.nv))
    trial = np.zeros_like(x)
    r = _residual_at_qpos(system, d, x)
    rn = float(np.linalg.norm(r))
    history = [rn]
    for it in range(max_iter + 1):
        if float(np.max(np.abs(r))) < tol:
            return True, it, r, ""
        if it == max_iter:
            break
        if len(history) > NEWTON_STALL and rn > 0.5 * history[-1 - NEWTON_STALL]:
            return False, it, r, (f"Newton stalled (|r| not halved in {NEWTON_STALL} iterations): "
                                  f"residual {np.max(np.abs(r)):.3g}")
        J = _jacobian(system, d, x, eps, scratch)
        step = -np.linalg.lstsq(J, r, rcond=1e-12)[0]
        alpha = 1.0
        while True:
            trial[:] = x
            mujoco.mj_integratePos(m, trial, step, alpha)
            rt = _residual_at_qpos(system, d, trial)
            rtn = float(np.linalg.norm(rt))
            if np.isfinite(rtn) and (rtn <= (1 - 1e-4 * alpha) * rn or alpha < 1e-6):
                break
            alpha *= 0.5
        if not np.isfinite(rtn):
            return False, it + 1, rt, f"non-finite residual at iteration {it + 1}"
        x[:] = trial
        r, rn = rt, rtn
        history.append(rn)
    return False, max_iter, r, f"no convergence in {max_iter} iterations: residual {np.max(np.abs(r)):.3g}"


NEWTON_STALL = 10  #: Newton gives up when |r| has not halved over this many iterations
PTC_DELTA0 = 10.0  #: first pseudo-time step of the pseudo-transient continuation (see below)
PTC_MAX_DELTA = 1e15  #: pseudo-time step beyond which the step is Newton's to round-off
PTC_REJECT = 10.0  #: a pseudo-time step that raises |r| by more than this factor is retried
PTC_MAX_REJECTIONS = 30  #: retries (pseudo-time step / 4 each) before the continuation gives up


def _ptc_iterations(system: MjSystem, d, x: np.ndarray, tol: float, max_iter: int, eps: float,
                    delta0: float = PTC_DELTA0):
    """Pseudo-transient continuation (Kelley & Keyes 1998) from x (changed in place), the
    callback installed: (D / delta + J) p = -r, x <- x (+) p, with D = |diag J| at the start
    (delta is then dimensionless: delta = 1 moves each stiff dof about half of its Newton step)
    and the switched-evolution-relaxation rule delta <- delta |r_old| / |r_new| (up to
    PTC_MAX_DELTA, where the step is Newton's).  Each step is one implicit-Euler step of the
    gradient flow D dq/dt = -r, so the iterates follow the flow downhill away from unstable
    equilibria (like ``settle``), and become Newton's near a stable one.  A step whose |r|
    is not finite or grows by more than PTC_REJECT is retried with delta / 4.
    Returns (converged, iterations, residual vector, message)."""
    import mujoco

    m = system.model
    scratch = np.zeros((m.nv, m.nv))
    trial = np.zeros_like(x)
    r = _residual_at_qpos(system, d, x)
    rn = float(np.linalg.norm(r))
    delta, D = float(delta0), None
    for it in range(max_iter + 1):
        if float(np.max(np.abs(r))) < tol:
            return True, it, r, ""
        if it == max_iter:
            break
        J = _jacobian(system, d, x, eps, scratch)
        if D is None:
            D = np.abs(np.diag(J))
            D = np.maximum(D, 1e-9 * max(float(D.max()), 1e-300))
        for _ in range(PTC_MAX_REJECTIONS):
            A = J + np.diag(D / delta)
            try:
                step = np.linalg.solve(A, -r)
            except np.linalg.LinAlgError:
                step = -np.linalg.lstsq(A, r, rcond=1e-12)[0]
            trial[:] = x
            mujoco.mj_integratePos(m, trial, step, 1.0)
            rt = _residual_at_qpos(system, d, trial)
            rtn = float(np.linalg.norm(rt))
            if np.isfinite(rtn) and rtn <= PTC_REJECT * rn:
                break
            delta *= 0.25
        else:
            return False, it, r, (f"pseudo-transient continuation: no acceptable step at iteration {it + 1} "
                                  f"(residual {np.max(np.abs(r)):.3g})")
        x[:] = trial
        delta = min(delta * rn / max(rtn, 1e-300), PTC_MAX_DELTA)
        r, rn = rt, rtn
    return False, max_iter, r, (f"pseudo-transient continuation: no convergence in {max_iter} iterations: "
                                f"residual {np.max(np.abs(r)):.3g}")


def newton_static(system: MjSystem, case_or_load=None, *, qpos0: np.ndarray | None = None,
                  tol: float = NEWTON_RESIDUAL_TOL, max_iter: int = 50, eps: float = 1e-7,
                  ptc_max_iter: int = 300, ptc_delta0: float = PTC_DELTA0) -> MjStatic:
    """Static equilibrium by Newton's method on r(q) = qfrc_inverse(q, qvel = 0, qacc = 0).

    Jacobian: ``mjd_inverseFD`` (forward differences of step ``eps`` in MuJoCo's tangent space;
    its output is transposed); steps applied with ``mj_integratePos``.  Converged when
    max |r| < tol (N, N m).  Starts from the reference pose unless ``qpos0`` is given.

    Globalization, in this order (each stage from the start pose; the first that converges
    to a stable equilibrium wins):

    1. Newton: least-squares steps (minimum norm when a strut mode is free), backtracking on
       |r| (halving, Armijo) to cross the curves' kinks; at most ``max_iter`` iterations,
       fewer when |r| has not halved over NEWTON_STALL iterations (stalled).
       An answer is accepted when it is the start pose itself (0 iterations) or stable: the
       symmetric part of the stiffness dr/dq at the answer has no negative eigenvalue
       (``stiffness_min_eigenvalue``).
    2. Pseudo-transient continuation (``_ptc_iterations``, at most ``ptc_max_iter``
       iterations): implicit-Euler steps of the gradient flow D dq/dt = -r with a pseudo-time
       step growing from ``ptc_delta0`` as |r| falls, i.e. Newton's step damped by D / delta.
       Needed where the start is (close to) an unstable equilibrium: a strut preloaded in
       compression may buckle, the reference pose is then a saddle and Newton or any descent
       on |r| is drawn to the unstable branch, which ends at a limit point below the full
       load (tests/data/hard_random.toml, c1); the flow, like ``settle``, goes downhill to a
       stable equilibrium and the step becomes Newton's there (quadratic convergence).
    3. Load stepping: the load in increments from the start pose, each solved by Newton and,
       if that fails, by the continuation from the last equilibrium (an increment that fails
       is halved, down to 1e-3 of the load).

    An unstable equilibrium from stage 1 is returned (converged, with ``stable`` False) only
    when stages 2-3 find none.  Returns MjStatic with iterations = all iterations of all
    stages and ``stable`` from the stiffness at the answer.
    """
    import mujoco

    t0 = time.perf_counter()
    load = _resolve_load(system, case_or_load)
    d = mujoco.MjData(system.model)
    nv = system.model.nv
    scratch = np.zeros((nv, nv))
    start = np.array(system.model.qpos0 if qpos0 is None else qpos0, dtype=float)

    def stable_at(q) -> bool:
        return stiffness_min_eigenvalue(_jacobian(system, d, q, eps, scratch)) > -STABILITY_TOL

    with undamped_mount_forces(system, d, load) as cb:
        x = start.copy()
        ok, it, r, message = _newton_iterations(system, d, x, tol, max_iter, eps)
        stable = None
        fallback = None  # an unstable equilibrium of stage 1
        if ok:
            stable = stable_at(x)
            if it > 0 and not stable:
                fallback = (x.copy(), r, it)
                ok = False
                message = "Newton found an unstable equilibrium"
        if not ok:
            xp = start.copy()
            ok_p, it_p, r_p, msg_p = _ptc_iterations(system, d, xp, tol, ptc_max_iter, eps, ptc_delta0)
            it += it_p
            if ok_p:
                stable = stable_at(xp)
            if ok_p and (stable or fallback is None):
                ok, x, r = True, xp, r_p
                message = f"by pseudo-transient continuation ({it_p} iterations) after: {message}"
            else:
                message = f"{message}; {msg_p or 'the continuation found an unstable equilibrium too'}"
        if not ok and fallback is None:
            full = (list(cb.force), list(cb.moment))
            x, lam, inc, stepped = start.copy(), 0.0, 0.25, 0
            try:
                while lam < 1.0:
                    target = min(1.0, lam + inc)
                    cb.force = [target * v for v in full[0]]
                    cb.moment = [target * v for v in full[1]]
                    xt = x.copy()
                    ok_t, it_t, r, _ = _newton_iterations(system, d, xt, tol, max_iter, eps)
                    it += it_t
                    if not ok_t:
                        xt = x.copy()
                        ok_t, it_t, r, _ = _ptc_iterations(system, d, xt, tol, ptc_max_iter, eps, ptc_delta0)
                        it += it_t
                    if ok_t:
                        x, lam, inc, stepped = xt, target, 2.0 * inc, stepped + 1
                    else:
                        inc *= 0.5
                        if inc < 1e-3:
                            break
            finally:
                cb.force, cb.moment = full
            ok = lam >= 1.0
            r = _residual_at_qpos(system, d, x)
            if ok:
                stable = stable_at(x)
            message = (f"by load stepping ({stepped} increments) after: {message}" if ok else
                       f"Newton did not converge ({message}); load stepping stalled at {lam:.4g} of the load")
        if not ok and fallback is not None:
            x, r, _ = fallback
            ok, stable = True, False
            message = f"to an UNSTABLE equilibrium (no stable one found: {message})"
    res = float(np.max(np.abs(r)))
    if ok:
        ok = res < tol
        message = f"Newton converged in {it} iterations{' ' + message if message else ''}: residual {res:.2g}"
        if stable is False and "UNSTABLE" not in message:
            message += " (an UNSTABLE equilibrium: the stiffness has a negative eigenvalue)"
    out = _result(system, "newton", ok, it, time.perf_counter() - t0, res, message, x, load)
    return dataclasses.replace(out, stable=stable)

