"""Dynamic response to a ramped load: the time history, whether it settled, and its CSV text.

From the reference pose at rest (the dead-weight equilibrium) the load at the CG rises
linearly from 0 to its full value over ``ramp_s`` and is then held until ``duration_s``.
The mount law and the mount damping (viscous, on the relative velocity of the two sites, in
the LCS; the model's values or the generator's default, see ``mjcf.default_damping``) are
applied in the passive callback.

Time step.  The callback's forces are explicit in MuJoCo's semi-implicit Euler, so the
default step (``stable_timestep``) is STABILITY_SAFETY = 0.5 x the largest stable step of
that integrator for the linearisation at the reference pose with every curve at its largest
slope, the mount damping and the model's masses (``linear.largest_stable_step``); it is the
``<option timestep>`` that ``generate_mjcf`` writes.  A step above it draws a warning
(``TimestepWarning``).

Duration.  The default (``default_duration``) is the ramp plus the time in which the
slowest-decaying mode of the linearisation at the reference pose (origin slopes, mount
damping, ``linear.damped_modes``) falls to DECAY_FRACTION (1e-4) of its amplitude.  The
default mount damping (``mjcf.DAMPING_RATIO`` = 5 % for the lightest body a mount joins,
alone on that spring) gives modal damping ratios of 5.7-14 % for the powertrain modes of the
paper's model (models/shangguan2011.toml, generic strut, set I; 6.0-12 % for the strut
modes): its slowest mode (lateral with roll, 5.25 Hz, 5.7 %) decays at 1.9 1/s, so the
default run lasts 4.9 s after the ramp (5.1 s with the default 0.2 s ramp).

A run longer than ``max_steps`` (MAX_STEPS) steps is refused (ModelError) before it starts.
"""

from __future__ import annotations

import io
import math
import time
import warnings
from dataclasses import dataclass
from collections.abc import Callable

import numpy as np

from pms_analytic.model import tolerances as tol
from pms_analytic.model import units
from pms_analytic.model.model import ModelError

from pms_mujoco.forces import load_vector, mount_forces, spring_law
from pms_mujoco.linear import STABILITY_SAFETY, Modes, damped_modes, largest_stable_step
from pms_mujoco.linear import spectral_radius  # noqa: F401  (re-exported: the stability test of one step)
from pms_mujoco.system import MjSystem, damping_coefficients, max_slopes, origin_slopes, reference_linearization
from pms_mujoco.tolerances import DECAY_FRACTION

MAX_STEPS = 1_000_000  #: ``simulate`` refuses longer runs (about 1-3 min of wall time per 1e6 steps)
PROGRESS_CALLS = 200  #: ``simulate`` reports progress about this many times per run

ProgressFn = Callable[[int, int], None]  #: progress(steps done, steps in all)


class SimulationUnstable(RuntimeError):
    """The simulated state turned non-finite or MuJoCo flagged a bad acceleration (the time
    step is too large for the stiffness): the run did not compute an answer."""


class TimestepWarning(UserWarning):
    """A time step above the stable one (``stable_timestep``)."""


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
        deflection_mm: (n, nc, 3) mount deflection along u, v, w (LCS), total (the static
            preload included, as ``pms_analytic.model.results.MountResult``), mm.
        rotation_deg: (n, nc, 3) mount rotation about u, v, w (LCS), total, deg.
        load_scale: (n,) fraction of the load applied.
        dt: time step, s; steps: number of steps; wall_s: wall time, s.
        load: (force N, moment N m) at full value.
        ramp_s, duration_s: the load ramp and the simulated time, s.
    """

    names: tuple[str, ...]
    t: np.ndarray
    cg_mm: np.ndarray
    cg_deg: np.ndarray
    force_N: np.ndarray
    moment_Nm: np.ndarray
    deflection_mm: np.ndarray
    rotation_deg: np.ndarray
    load_scale: np.ndarray
    dt: float
    steps: int
    wall_s: float
    load: tuple[tuple[float, ...], tuple[float, ...]]
    ramp_s: float = 0.0
    duration_s: float = 0.0


def dynamic_matrices(system: MjSystem, slopes: str = "max") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M, K, C) at the reference pose: mass matrix (kg, kg m^2), stiffness with every curve at
    its largest slope (``slopes='max'``) or at its origin slope (``'origin'``) (N/m, N m/rad),
    and the mount damping matrix (N s/m, N m s/rad), from ``linear.linearize``."""
    if slopes not in ("max", "origin"):
        raise ValueError(f"slopes must be 'max' or 'origin', got {slopes!r}")
    lin = reference_linearization(system)
    kt, kr = max_slopes(system) if slopes == "max" else origin_slopes(system)
    return lin.mass, lin.combine(np.hstack([kt, kr])), lin.combine(damping_coefficients(system))


def stable_timestep(system: MjSystem, safety: float = STABILITY_SAFETY) -> float:
    """``safety`` x the largest time step (s) for which the linearisation (largest slopes,
    mount damping) is stable with semi-implicit Euler (``linear.largest_stable_step``)."""
    return safety * largest_stable_step(*dynamic_matrices(system, "max"))


def modes(system: MjSystem) -> Modes:
    """The damped modes at the reference pose (origin slopes, mount damping)."""
    return damped_modes(*dynamic_matrices(system, "origin"))


def default_duration(system: MjSystem, ramp_s: float) -> float:
    """ramp_s + ln(1 / DECAY_FRACTION) / (slowest modal decay rate), s (see the module
    docstring).  Raises ModelError when some mode does not decay (no damping on it)."""
    rate = modes(system).slowest_decay
    if not (rate > 0 and math.isfinite(rate)):
        raise ModelError(f"simulate: a mode of '{system.name}' has no damping (decay rate {rate:.3g} 1/s): "
                         "give the duration")
    return float(ramp_s) + math.log(1.0 / DECAY_FRACTION) / rate


def step_count(duration_s: float, dt: float) -> int:
    """Number of steps of ``dt`` (s) that cover ``duration_s`` (s)."""
    return int(math.ceil(duration_s / dt - 1e-9))


def timestep_warning(system: MjSystem, dt: float) -> str | None:
    """The warning text when ``dt`` (s) is above ``stable_timestep`` (None otherwise)."""
    largest = largest_stable_step(*dynamic_matrices(system, "max"))
    stable = STABILITY_SAFETY * largest
    if not dt > stable:
        return None
    if dt > largest:
        return (f"time step {dt:.3g} s is above the largest stable step {largest:.3g} s of the linearised "
                f"mounts (stable step {stable:.3g} s): the run will most likely go unstable")
    return (f"time step {dt:.3g} s is above the stable step {stable:.3g} s ({STABILITY_SAFETY:g} x the "
            f"largest stable step {largest:.3g} s of the linearised mounts): little margin is left")


def _sample(system: MjSystem, d) -> tuple[list[float], list[list[float]], list[list[float]], list[list[float]]]:
    """(powertrain pose row, reactions -F, -M, deflections e per connection) from d's kinematics."""
    xpos, xmat = d.site_xpos.tolist(), d.site_xmat.tolist()
    forces, moments, deflections = [], [], []
    for c in system.connections:
        e, _, F, M = spring_law(xmat[c.site_a], xmat[c.site_b], xpos[c.site_a], xpos[c.site_b],
                                (*c.translational, *c.rotational), c.preload, True)
        forces.append([-x for x in F])
        moments.append([-x for x in M])
        deflections.append(e)
    pose = system.poses_from_qpos(d.qpos)[0]
    return pose.tolist(), forces, moments, deflections


def _check_times(ramp_s: float, duration_s: float | None) -> None:
    """ModelError unless 0 <= ramp_s <= duration_s < inf (duration None: the ramp alone)."""
    if not (ramp_s >= 0 and math.isfinite(ramp_s)) or (
            duration_s is not None and not (duration_s > 0 and math.isfinite(duration_s))):
        raise ModelError(f"simulate: need ramp >= 0 and duration > 0 seconds (got {ramp_s}, {duration_s})")
    if duration_s is not None and ramp_s > duration_s:
        raise ModelError(f"simulate: the load ramp ({ramp_s:g} s) is longer than the duration ({duration_s:g} s): "
                         f"the run would end at {100 * duration_s / ramp_s:.3g} % of the load; "
                         "make the duration at least the ramp")


def simulate(system: MjSystem, load, ramp_s: float = 0.2, duration_s: float | None = None,
             dt: float | None = None, sample_s: float = 1e-3, max_steps: int = MAX_STEPS,
             progress: ProgressFn | None = None) -> TimeHistory:
    """Time response to ``load`` (a case name, LoadCase or (force N, moment N m), PCS axes at
    the CG) ramped linearly over ``ramp_s`` s and held until ``duration_s`` s.

    duration_s: None = ``default_duration`` (the ramp plus the slowest mode's decay to
    DECAY_FRACTION).  dt: time step (s; None = ``stable_timestep``; a larger one warns with
    TimestepWarning).  sample_s: recording interval (s, at least one step).  max_steps: a
    run of more steps is refused.  progress: called as progress(done, total) about
    PROGRESS_CALLS times.  The model's timestep and dof damping are restored afterwards.

    Raises ModelError for bad times (negative, a ramp longer than the duration, more than
    ``max_steps`` steps) and SimulationUnstable (a RuntimeError) when the state turns
    non-finite or MuJoCo reports a bad acceleration (unstable time step).
    """
    t0 = time.perf_counter()
    _check_times(ramp_s, duration_s)
    if duration_s is None:
        duration_s = default_duration(system, ramp_s)
    if isinstance(load, str):
        load = system.case(load)
    force, moment = load_vector(load)
    h = _timestep(system, dt)
    n_steps = step_count(duration_s, h)
    if n_steps > max_steps:
        raise ModelError(f"simulate: {n_steps} steps ({duration_s:g} s at dt = {h:.3g} s) exceed the limit of "
                         f"{max_steps} steps (max_steps)")
    every = max(1, int(round(sample_s / h)))
    rec = _Recorder(n_steps // every + 2, len(system.connections))
    m = system.model
    saved = (m.opt.timestep, m.dof_damping.copy())
    try:
        m.opt.timestep = h
        m.dof_damping[:] = 0.0
        _run(system, (force, moment), ramp_s, h, n_steps, every, rec, progress)
    finally:
        m.opt.timestep = saved[0]
        m.dof_damping[:] = saved[1]
    n = rec.n
    return TimeHistory(
        names=tuple(c.name for c in system.connections), t=rec.t[:n].copy(),
        cg_mm=units.mm(rec.pose[:n, :3]), cg_deg=units.deg(rec.pose[:n, 3:]),
        force_N=rec.force[:n].copy(), moment_Nm=rec.moment[:n].copy(),
        deflection_mm=units.mm(rec.e[:n, :, :3]), rotation_deg=units.deg(rec.e[:n, :, 3:]),
        load_scale=rec.scale[:n].copy(), dt=h, steps=n_steps, wall_s=time.perf_counter() - t0,
        load=(tuple(force), tuple(moment)), ramp_s=float(ramp_s), duration_s=float(duration_s))


def _timestep(system: MjSystem, dt: float | None) -> float:
    """``dt`` checked (warned about above the stable step), or the stable step when None."""
    if dt is None:
        return stable_timestep(system)
    h = float(dt)
    if not (h > 0 and math.isfinite(h)):
        raise ModelError(f"simulate: the time step must be a positive number of seconds (got {dt})")
    text = timestep_warning(system, h)
    if text:
        warnings.warn(text, TimestepWarning, stacklevel=3)
    return h


def _run(system: MjSystem, load, ramp_s: float, h: float, n_steps: int, every: int, rec: _Recorder,
         progress: ProgressFn | None) -> None:
    """Step from the reference at rest (the model's timestep already h), the load ramped, and
    record every ``every`` steps; SimulationUnstable on a bad state."""
    import mujoco

    m, d = system.model, mujoco.MjData(system.model)
    d.qpos[:] = m.qpos0
    bad = int(mujoco.mjtWarning.mjWARN_BADQACC)
    report = max(1, n_steps // PROGRESS_CALLS)
    force, moment = load

    def scale_at(t: float) -> float:
        return min(1.0, t / ramp_s) if ramp_s > 0 else 1.0

    def record(t: float) -> None:
        mujoco.mj_kinematics(m, d)
        rec.add(t, scale_at(t) if t > 0 else 0.0, *_sample(system, d))

    with mount_forces(system, (force, moment), damping=True) as cb:
        record(0.0)
        for k in range(1, n_steps + 1):
            scale = scale_at((k - 1) * h)  # the load at the start of the step
            cb.force = [scale * x for x in force]
            cb.moment = [scale * x for x in moment]
            mujoco.mj_step(m, d)
            if k % every == 0 or k == n_steps:
                if d.warning[bad].number or not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
                    raise SimulationUnstable(
                        f"simulate: unstable by t = {k * h:.4g} s with dt = {h:.3g} s (MuJoCo flagged a bad "
                        "acceleration or the state is not finite; use a smaller time step)"
                        + (f"; MuJoCo: {cb.mujoco_warnings[0].strip()}" if cb.mujoco_warnings else ""))
                record(k * h)
            if progress is not None and (k % report == 0 or k == n_steps):
                progress(k, n_steps)


class _Recorder:
    """Preallocated sample arrays (8 bytes a number, whatever the run's length)."""

    def __init__(self, rows: int, nc: int):
        self.n = 0
        self.t, self.scale = np.zeros(rows), np.zeros(rows)
        self.pose = np.zeros((rows, 6))
        self.force, self.moment = np.zeros((rows, nc, 3)), np.zeros((rows, nc, 3))
        self.e = np.zeros((rows, nc, 6))

    def add(self, t: float, scale: float, pose, force, moment, e) -> None:
        """Append one sample (SI)."""
        i = self.n
        self.t[i], self.scale[i] = t, scale
        self.pose[i], self.force[i], self.moment[i], self.e[i] = pose, force, moment, e
        self.n = i + 1


@dataclass(frozen=True)
class SettleCheck:
    """The end of a time history against MuJoCo's static answer (``statics.newton_static``)
    for the same load.

    Attributes:
        settled: True when both distances are within the tolerances (False also when the
            static solve failed).
        distance_mm: largest |difference| of the CG translation and of every mount's
            deflection u v w, mm (nan when the static solve failed).
        distance_deg: largest |difference| of the CG rotation vector and of every mount's
            rotation u v w, deg (nan when the static solve failed).
        tolerance_mm, tolerance_deg: the cross-check tolerances (``tolerances.CROSSCHECK_MM``
            and ``CROSSCHECK_DEG``).
        static_converged: the static solve met its residual tolerance.
        static_residual: its max |qfrc_inverse|, N and N m.
        message: the static solve's message.
    """

    settled: bool
    distance_mm: float
    distance_deg: float
    tolerance_mm: float
    tolerance_deg: float
    static_converged: bool
    static_residual: float
    message: str


def settle_check(system: MjSystem, hist: TimeHistory) -> SettleCheck:
    """Compare the last sample of ``hist`` with ``newton_static`` under the full load of
    ``hist`` (MuJoCo side only)."""
    from pms_mujoco.statics import newton_static

    st = newton_static(system, hist.load)
    if not st.converged:
        return SettleCheck(False, math.nan, math.nan, tol.CROSSCHECK_MM, tol.CROSSCHECK_DEG, False,
                           st.max_residual, st.message)
    d_mm = [np.abs(hist.cg_mm[-1] - st.cg_translation_mm).max()]
    d_deg = [np.abs(hist.cg_deg[-1] - st.cg_rotation_deg).max()]
    for c, ms in enumerate(st.mounts):
        d_mm.append(np.abs(hist.deflection_mm[-1, c] - ms.deflection_mm).max())
        d_deg.append(np.abs(hist.rotation_deg[-1, c] - ms.rotation_deg).max())
    mm_, deg_ = float(max(d_mm)), float(max(d_deg))
    return SettleCheck(mm_ <= tol.CROSSCHECK_MM and deg_ <= tol.CROSSCHECK_DEG, mm_, deg_, tol.CROSSCHECK_MM,
                       tol.CROSSCHECK_DEG, True, st.max_residual, st.message)


def _csv_value(x) -> str:
    if isinstance(x, (bool, np.bool_)):
        return "true" if x else "false"
    return repr(float(x))


def history_csv(hist: TimeHistory, check: SettleCheck | None = None) -> str:
    """The time history as CSV text: one header line, one row per sample (SI time, mm, deg,
    N, N m): t_s, load_scale, cg_x/y/z_mm, cg_rx/ry/rz_deg, then per mount NAME:Fx/Fy/Fz_N,
    NAME:Mx/My/Mz_Nm (reactions on side A, PCS axes), NAME:u/v/w_mm and NAME:ru/rv/rw_deg
    (deflections in the LCS, static preload included).

    With ``check``, trailing comment lines ``# key,value`` (booleans ``true``/``false``):
    settled, final_vs_static_mm, final_vs_static_deg, tolerance_mm, tolerance_deg,
    static_converged, static_residual (the final sample against ``statics.newton_static``;
    read the table with ``comments='#'``)."""
    head = ["t_s", "load_scale", "cg_x_mm", "cg_y_mm", "cg_z_mm", "cg_rx_deg", "cg_ry_deg", "cg_rz_deg"]
    for n in hist.names:
        head += [f"{n}:F{a}_N" for a in "xyz"] + [f"{n}:M{a}_Nm" for a in "xyz"]
        head += [f"{n}:{a}_mm" for a in "uvw"] + [f"{n}:r{a}_deg" for a in "uvw"]
    out = io.StringIO()
    out.write(",".join(head) + "\n")
    for i in range(len(hist.t)):
        row = [hist.t[i], hist.load_scale[i], *hist.cg_mm[i], *hist.cg_deg[i]]
        for c in range(len(hist.names)):
            row += [*hist.force_N[i, c], *hist.moment_Nm[i, c], *hist.deflection_mm[i, c], *hist.rotation_deg[i, c]]
        out.write(",".join(repr(float(x)) for x in row) + "\n")
    if check is not None:
        for key, value in (("settled", check.settled), ("final_vs_static_mm", check.distance_mm),
                           ("final_vs_static_deg", check.distance_deg), ("tolerance_mm", check.tolerance_mm),
                           ("tolerance_deg", check.tolerance_deg), ("static_converged", check.static_converged),
                           ("static_residual", check.static_residual)):
            out.write(f"# {key},{_csv_value(value)}\n")
    return out.getvalue()
