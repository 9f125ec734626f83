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
from pms_analytic.model import ModelError

from .forces import load_vector, mount_forces, spring_law
from .linear import STABILITY_SAFETY, largest_stable_step
from .linear import spectral_radius  # noqa: F401  (re-exported: the stability test of one step)
from .system import MjSystem, damping_coefficients, max_slopes, reference_linearization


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
    the mount damping matrix (``linear.linearize``)."""
    lin = reference_linearization(system)
    kt, kr = max_slopes(system)
    return lin.mass, lin.combine(np.hstack([kt, kr])), lin.combine(damping_coefficients(system))


def stable_timestep(system: MjSystem, safety: float = STABILITY_SAFETY) -> float:
    """``safety`` x the largest time step (s) for which the linearization is stable
    (``linear.largest_stable_step``)."""
    return safety * largest_stable_step(*_linear_matrices(system))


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
