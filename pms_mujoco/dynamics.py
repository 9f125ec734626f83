"""Dynamic response to a ramped load: the time history and its CSV text.

From the reference pose at rest (the dead-weight equilibrium) the load at the CG rises
linearly from 0 to its full value over ``ramp_s`` and is then held until ``duration_s``.
The mount law and the mount damping (viscous, on the relative velocity of the two sites, in
the LCS; the model's values or the generator's default, see ``mjcf.default_damping``) are
applied in the passive callback; the callback damping is explicit, so the default time step
is chosen from the linearization (stiffest slopes, mount damping, the model's masses) to be
half the largest stable step of the semi-implicit Euler integrator.
"""

from __future__ import annotations

import io
import math
import time
from dataclasses import dataclass

import numpy as np

from pms_analytic import units
from pms_analytic.model import GROUND, ModelError

from .forces import load_vector, mount_forces, spring_law
from .preload import connection_kinematics
from .system import MjSystem, max_slopes

STABILITY_SAFETY = 0.5  #: default dt = this x the largest stable step of the linearization


@dataclass(frozen=True)
class TimeHistory:
    """A simulated response (samples in rows).

    Attributes:
        names: connection names.
        t: (n,) time, s.
        cg_mm: (n, 3) powertrain CG displacement from the reference, mm (PCS).
        cg_deg: (n, 3) powertrain rotation vector, deg (PCS).
        force_N: (n, nc, 3) elastic reaction of every mount on its side A (-F), N, PCS axes.
        moment_Nm: (n, nc, 3) elastic reaction moment on side A (-M), N m.
        load_scale: (n,) fraction of the load applied.
        dt: time step, s; steps: number of steps; wall_s: wall time, s.
        load: (force N, moment N m) at full value.
    """

    names: tuple[str, ...]
    t: np.ndarray
    cg_mm: np.ndarray
    cg_deg: np.ndarray
    force_N: np.ndarray
    moment_Nm: np.ndarray
    load_scale: np.ndarray
    dt: float
    steps: int
    wall_s: float
    load: tuple[tuple[float, ...], tuple[float, ...]]


def _linear_matrices(system: MjSystem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M, Kmax, C) at the reference pose: mass matrix, stiffness with the largest slopes and
    the mount damping matrix, from the site Jacobians."""
    import mujoco

    m, d = system.model, mujoco.MjData(system.model)
    d.qpos[:] = m.qpos0
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_crb(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    B = connection_kinematics(m, d, [(c.site_a, c.site_b, c.body_b == GROUND) for c in system.connections])
    kt, kr = max_slopes(system)
    K = np.einsum("cin,ci,cim->nm", B, np.hstack([kt, kr]), B)
    c = np.array([c.damping for c in system.connections])
    C = np.einsum("cin,ci,cim->nm", B, c, B)
    return M, K, C


def spectral_radius(M: np.ndarray, K: np.ndarray, C: np.ndarray, h: float) -> float:
    """Spectral radius of one semi-implicit Euler step with explicit forces -K x - C v:
    v+ = v + h M^-1 (-K x - C v), x+ = x + h v+ (pure maths)."""
    n = M.shape[0]
    a = np.linalg.solve(M, np.hstack([K, C]))
    ak, ac = a[:, :n], a[:, n:]
    av = np.hstack([-h * ak, np.eye(n) - h * ac])
    ax = np.hstack([np.eye(n), np.zeros((n, n))]) + h * av
    return float(np.abs(np.linalg.eigvals(np.vstack([ax, av]))).max())


def stable_timestep(system: MjSystem, safety: float = STABILITY_SAFETY) -> float:
    """``safety`` x the largest time step (s) for which the linearization is stable
    (bisection on ``spectral_radius``)."""
    M, K, C = _linear_matrices(system)
    w = np.sqrt(np.maximum(np.linalg.eigvals(np.linalg.solve(M, K)).real, 0.0)).max()
    lo, hi = 0.0, 2.0 / max(float(w), 1e-9)
    if spectral_radius(M, K, C, hi) <= 1.0 + 1e-12:
        return safety * hi
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if spectral_radius(M, K, C, mid) <= 1.0 + 1e-12:
            lo = mid
        else:
            hi = mid
    return safety * lo


def _sample(system: MjSystem, d) -> tuple[list[float], list[list[float]], list[list[float]]]:
    """(powertrain pose row, reactions -F, -M per connection) from d's kinematics."""
    xpos, xmat = d.site_xpos.tolist(), d.site_xmat.tolist()
    forces, moments = [], []
    for c in system.connections:
        _, _, F, M = spring_law(xmat[c.site_a], xmat[c.site_b], xpos[c.site_a], xpos[c.site_b],
                                (*c.translational, *c.rotational), c.preload, True)
        forces.append([-x for x in F])
        moments.append([-x for x in M])
    pose = system.poses_from_qpos(d.qpos)[0]
    return pose.tolist(), forces, moments


def simulate(system: MjSystem, load, ramp_s: float = 0.2, duration_s: float = 1.0,
             dt: float | None = None, sample_s: float = 1e-3) -> TimeHistory:
    """Time response to ``load`` (a case name, LoadCase or (force N, moment N m), PCS axes at
    the CG) ramped linearly over ``ramp_s`` s and held until ``duration_s`` s.

    dt: time step (s; None = ``stable_timestep``).  sample_s: recording interval (s, at
    least one step).  Raises ModelError for bad times and RuntimeError when the state turns
    non-finite (unstable time step).
    """
    import mujoco

    if not (ramp_s >= 0 and duration_s > 0 and math.isfinite(ramp_s) and math.isfinite(duration_s)):
        raise ModelError(f"simulate: need ramp >= 0 and duration > 0 seconds (got {ramp_s}, {duration_s})")
    if isinstance(load, str):
        load = system.case(load)
    force, moment = load_vector(load)
    t0 = time.perf_counter()
    h = float(dt) if dt is not None else stable_timestep(system)
    m = system.model
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    n_steps = int(math.ceil(duration_s / h - 1e-9))
    every = max(1, int(round(sample_s / h)))
    saved = (m.opt.timestep, m.dof_damping.copy())
    rows_t, rows_pose, rows_f, rows_m, rows_s = [], [], [], [], []

    def record(scale: float) -> None:
        mujoco.mj_kinematics(m, d)
        pose, f, mo = _sample(system, d)
        rows_t.append(d.time)
        rows_pose.append(pose)
        rows_f.append(f)
        rows_m.append(mo)
        rows_s.append(scale)

    try:
        m.opt.timestep = h
        m.dof_damping[:] = 0.0
        with mount_forces(system, (force, moment), damping=True) as cb:
            record(0.0)
            for k in range(1, n_steps + 1):
                scale = min(1.0, d.time / ramp_s) if ramp_s > 0 else 1.0
                cb.force = [scale * x for x in force]
                cb.moment = [scale * x for x in moment]
                mujoco.mj_step(m, d)
                if k % every == 0 or k == n_steps:
                    if not np.all(np.isfinite(d.qpos)) or d.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)].number:
                        raise RuntimeError(f"simulate: unstable at t = {d.time:.4g} s with dt = {h:.3g} s "
                                           "(state not finite; use a smaller time step)"
                                           + (f"; MuJoCo: {cb.mujoco_warnings[0]}" if cb.mujoco_warnings else ""))
                    record(scale)
    finally:
        m.opt.timestep = saved[0]
        m.dof_damping[:] = saved[1]
    poses = np.array(rows_pose)
    return TimeHistory(
        names=tuple(c.name for c in system.connections), t=np.array(rows_t),
        cg_mm=units.mm(poses[:, :3]), cg_deg=units.deg(poses[:, 3:]),
        force_N=np.array(rows_f), moment_Nm=np.array(rows_m), load_scale=np.array(rows_s),
        dt=h, steps=n_steps, wall_s=time.perf_counter() - t0, load=(tuple(force), tuple(moment)))


def history_csv(hist: TimeHistory) -> str:
    """The time history as CSV text (one row per sample; SI time, mm, deg, N, N m)."""
    head = ["t_s", "load_scale", "cg_x_mm", "cg_y_mm", "cg_z_mm", "cg_rx_deg", "cg_ry_deg", "cg_rz_deg"]
    for n in hist.names:
        head += [f"{n}:F{a}_N" for a in "xyz"] + [f"{n}:M{a}_Nm" for a in "xyz"]
    out = io.StringIO()
    out.write(",".join(head) + "\n")
    for i in range(len(hist.t)):
        row = [hist.t[i], hist.load_scale[i], *hist.cg_mm[i], *hist.cg_deg[i]]
        for c in range(len(hist.names)):
            row += [*hist.force_N[i, c], *hist.moment_Nm[i, c]]
        out.write(",".join(repr(float(x)) for x in row) + "\n")
    return out.getvalue()
