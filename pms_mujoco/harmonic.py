"""The steady harmonic response of the MuJoCo model, by time-stepping: the check of ``pms frf``.

Nothing here uses the analytic side's frequency response (or its kinematics): the model is
stepped in time with its own mount law and damping, and the amplitudes are fitted.

Load.  From the operating pose at rest (the reference pose, i.e. the dead weight's
equilibrium; or MuJoCo's own static answer under a load case, ``statics.newton_static``) the
load at the CG (PCS axes) is

    F(t) = F_case + s(t) Re(F e^{i w t})

applied with the mount damping on (``mount_forces(..., damping=True)``), the load set in
the callback at the time of each integrator stage (``d.time``) before the mount forces are
evaluated; s(t) = sin^2(pi t / 2 T_r) rises smoothly from 0 to 1 over T_r (RAMP_CYCLES
periods of the lowest mode, in whole periods of the load), so that the start excites little
free vibration away from the load's frequency.

The mount forces come from the compiled callback (``compiled_forces``) by default, or the
Python one (``forces.MountForces``, ``callback='python'``): the same forces to round-off.

Integrator and time step.  MuJoCo's RK4 (the callback runs at each of its four stages, at
t, t + h/2, t + h/2, t + h).  Semi-implicit Euler, MuJoCo's default, evaluates the dampers
with a velocity half a step behind the position, which changes the response by about
zeta w h (1 % at 100 steps a period and zeta = 0.15): too much for this check.  A load held
over each step (set between steps) is no better: measured on a mass-spring-damper under
RK4, the velocity's amplitude came out 2.4e-3 low at 100 steps a period (second order),
against 2e-6 with the load evaluated at the stages' times.  The step is h = T / N, T the
load's period and N the number of steps a period, the smallest whole number with

- N >= STEPS_PER_PERIOD (50): RK4's error on the forced response, (w h)^4 / 120 or so, is
  then about 3e-5 (measured 1.7e-6 at 100 steps a period);
- h <= RK4_SAFETY x the largest step for which RK4 is stable (``rk4_stable_step``) on the
  linearisation at the reference pose with every curve at its slope at the operating
  deflection (the response is small: it stays on that part of the curve), the mount damping
  and the model's masses.  The struts' kHz modes set this step; with the load evaluated at
  the stages RK4 follows a stiff mode's quasi-static response accurately right up to the
  stability limit (a 1 kHz mode forced at 5 Hz: 3e-6 at w_n h = 2, 2e-5 at 2.5), so no
  further bound is needed for it;

rounded up so that N is a multiple of the sampling interval (SAMPLES_PER_PERIOD samples a
period).

Settling and the fit.  After the ramp the response is fitted window by window: a window is
W whole periods (at least WINDOW_S, at least WINDOW_LOW_PERIODS periods of the lowest mode,
at least one period), and in each one the least-squares fit of a0 + a cos(w t) + b sin(w t)
to every sample gives the complex amplitude A = a - i b (the quantity is Re(A e^{i w t})).
MuJoCo's own free modes about the operating pose (``operating_poles``: K and C by central
differences of its forces, M from ``mj_fullM``) are fitted alongside, each as
e^{Re lambda tau} (cos, sin)(Im lambda tau) in the window's time tau (``transient_basis``:
those that have not died out within a window and lie more than RESONANCE_BINS / T_w from the
load's frequency), so that a transient still ringing is not taken for the response.  What
is left decays at least as fast as the slowest pole, exp(-sigma t); between two windows it
falls by q = exp(-sigma T_w), so what is left in the latest window is at most q / (1 - q)
times the change of the fit between the two.  The run stops when that, relative to the
largest amplitude of each quantity, is below SETTLE_TOL (1e-4), or at the latest after
T_r + ln(1 / DECAY_FRACTION) / sigma (the slowest mode decayed to 1e-4) plus two windows, or
``max_steps`` steps; ``settled`` says which.

Fitted quantities: the CG translation from the operating pose (m), the small rotation of the
powertrain from it (rad, world axes: log(R R_op^T)), and per connection the force and moment
on the side it is fixed to (the body, or the strut for a strut's mount 1), PCS axes, the
damping force included (the callback's own damper, ``MountForces.add_damping``); with the
time-domain mounts also every fluid body's displacement along its axis (m; not part of the
settling estimate: it follows the mount's deflection).

Structural damping has no time-domain form; ``equivalent_damping`` gives its viscous
equivalent at one frequency, c = eta k / w (k the slope of MuJoCo's own curve at the
operating deflection).
"""

from __future__ import annotations

import contextlib
import functools
import math
import time
from dataclasses import dataclass, field, replace
from collections.abc import Callable

import numpy as np

from pms_analytic.model import units
from pms_analytic.model.model import ModelError

from pms_mujoco.dynamics import MAX_STEPS
from pms_mujoco.forces import deflections, load_vector, mount_forces, scaled_slopes, spring_law
from pms_mujoco.rotations import rotvec_from_matrix
from pms_mujoco.system import FluidLink, MjSystem, damping_coefficients, reference_linearization, time_domain_laws
from pms_mujoco.time_domain import at_rest, branch_poles, kinematics_at, stiffening
from pms_mujoco.tolerances import DECAY_FRACTION, FIT_RCOND, QUIET, SETTLE_TOL, VELOCITY_STEP

STEPS_PER_PERIOD = 50  #: at least this many RK4 steps a period of the load
SAMPLES_PER_PERIOD = 25  #: samples a period for the fit (harmonics up to the 23rd are rejected)
RK4_SAFETY = 0.8  #: the step is at most this x the largest stable RK4 step
WINDOW_S = 0.1  #: s: a fit window lasts about this (whole periods, at least one)
RAMP_CYCLES = 2.0  #: the load's ramp lasts this many periods of the lowest mode
TRANSIENT_DEAD = 50.0  #: a free mode decayed by e^-50 within a window is not fitted
RESONANCE_BINS = 1.0  #: a free mode within this many 1 / T_w of the load's frequency is not fitted
WINDOW_LOW_PERIODS = 2.0  #: a fit window lasts at least this many periods of the lowest mode
PROGRESS_S = 2.0  #: s of wall time between progress reports


@dataclass(frozen=True)
class HarmonicResponse:
    """MuJoCo's steady response to one harmonic load (complex amplitudes, SI, PCS axes; a
    quantity is Re(A e^{i w t})).

    Attributes:
        frequency_Hz: the load's frequency, Hz.
        load: (6,) the harmonic load's amplitude at the CG (force N, moment N m).
        names: the connection names.
        cg_translation: (3,) m.   cg_rotation: (3,) rad (small, about the operating pose).
        transmitted: (nc, 6) force (N) and moment (N m) of every connection on the side it
            is fixed to, damping included.
        fluid: (number of fluid bodies,) the displacement of every hydraulic fluid body along
            its slide joint, m, in the order of ``fluid_links`` (empty without them).
        damping: (nc, 6) the viscous damping used (N s/m, N m s/rad).
        dt: the time step, s; steps_per_period: N; steps: steps taken; duration_s: time
            simulated, s; ramp_s: the ramp, s; window_periods: W.
        settled: the transient estimate fell below SETTLE_TOL (else the run hit its longest
            duration).
        transient: the estimate of the transient left in the last window, relative.
        slowest_decay: sigma, 1/s, of the linearisation.
        wall_s: wall time, s.
    """

    frequency_Hz: float
    load: np.ndarray
    names: tuple[str, ...]
    cg_translation: np.ndarray
    cg_rotation: np.ndarray
    transmitted: np.ndarray
    damping: np.ndarray
    dt: float
    steps_per_period: int
    steps: int
    duration_s: float
    ramp_s: float
    window_periods: int
    settled: bool
    transient: float
    slowest_decay: float
    wall_s: float
    fluid: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=complex))


def rk4_amplification(z: np.ndarray) -> np.ndarray:
    """RK4's amplification factor 1 + z + z^2/2 + z^3/6 + z^4/24 at z = h lambda."""
    return 1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))


def rk4_stable_step(M: np.ndarray, K: np.ndarray, C: np.ndarray) -> float:
    """The largest step h (s) for which RK4 is stable on M x'' + C x' + K x = 0 (every
    eigenvalue lambda of the first-order form with |R(h lambda)| <= 1 + 1e-12; bisection
    below 3 / max |lambda|, 50 steps)."""
    n = M.shape[0]
    a = np.linalg.solve(M, np.hstack([K, C]))
    lam = np.linalg.eigvals(np.block([[np.zeros((n, n)), np.eye(n)], [-a[:, :n], -a[:, n:]]]))
    big = float(np.abs(lam).max())
    lam = lam[np.abs(lam) > 1e-9 * big]
    if not lam.size:
        return math.inf

    def stable(h: float) -> bool:
        return bool(np.all(np.abs(rk4_amplification(h * lam)) <= 1.0 + 1e-12))

    lo, hi = 0.0, 3.0 / big
    if stable(hi):
        return hi
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def operating_qpos(system: MjSystem, case: str | None) -> np.ndarray:
    """qpos of the operating point: the reference (case None) or MuJoCo's own static answer
    under the load case ``case`` (``statics.newton_static``; ModelError when it does not
    converge)."""
    if case is None:
        return np.array(system.model.qpos0, dtype=float)
    from pms_mujoco.statics import newton_static

    st = newton_static(system, case)
    if not st.converged:
        raise ModelError(f"{system.source or system.name}: load case '{case}': MuJoCo's static solve did not "
                         f"converge ({st.message}), so there is no operating point to oscillate about")
    return system.qpos_from_poses(st.poses)


def operating_deflections(system: MjSystem, qpos: np.ndarray) -> np.ndarray:
    """(nc, 6) deflections (m, rad; the preload included) of every connection at ``qpos``
    (``forces.deflections``)."""
    return deflections(system, qpos)


def equivalent_damping(system: MjSystem, loss_factor: np.ndarray | None, omega: float,
                       qpos: np.ndarray | None = None) -> np.ndarray:
    """(nc, 6) viscous damping (N s/m, N m s/rad): the system's (the MJCF's) where
    ``loss_factor`` (nc, 6) is NaN (or None: everywhere), and eta k / omega where it is given,
    k the slope of the connection's curve at its deflection at ``qpos`` (None: the reference
    pose) and omega in rad/s."""
    c = np.array([conn.damping for conn in system.connections], dtype=float).reshape(len(system.connections), 6)
    if loss_factor is None:
        return c
    eta = np.asarray(loss_factor, dtype=float).reshape(c.shape)
    e = operating_deflections(system, system.model.qpos0 if qpos is None else qpos)
    k = np.array([[curve.tangent(e[i, j]) for j, curve in enumerate((*conn.translational, *conn.rotational))]
                  for i, conn in enumerate(system.connections)]).reshape(c.shape)
    structural = np.isfinite(eta)
    return np.where(structural, np.where(structural, eta, 0.0) * k / omega, c)


def timestep(system: MjSystem, frequency_hz: float, qpos: np.ndarray | None = None,
             steps_per_period: int = STEPS_PER_PERIOD) -> tuple[float, int, int]:
    """(h s, N steps a period, sampling interval in steps) for a load at ``frequency_hz``
    about the operating pose ``qpos`` (None: the reference; see the module docstring)."""
    lin = reference_linearization(system)
    e = operating_deflections(system, system.model.qpos0 if qpos is None else qpos)
    k = np.array([[curve.tangent(e[i, j]) for j, curve in enumerate((*c.translational, *c.rotational))]
                  for i, c in enumerate(system.connections)]).reshape(e.shape)
    K_laws, C_laws = stiffening(system, lin.kinematics)  # zero without time-domain laws
    h_max = RK4_SAFETY * rk4_stable_step(lin.mass, lin.combine(k) + K_laws,
                                         lin.combine(damping_coefficients(system)) + C_laws)
    period = 1.0 / frequency_hz
    n = max(int(steps_per_period), int(math.ceil(period / h_max)))
    every = int(math.ceil(n / SAMPLES_PER_PERIOD))
    n = every * SAMPLES_PER_PERIOD
    return period / n, n, every


def operating_poles(system: MjSystem, qpos: np.ndarray, load=None) -> np.ndarray:
    """The poles of MuJoCo's linearisation about ``qpos`` under ``load`` (the damping on):
    the eigenvalues lambda of x' = [[0, I], [-M^-1 K, -M^-1 C]] x with K = -dQ/dq
    (``modal.linearize_at``), C = -dQ/dv (central differences of its own generalized forces
    Q = qfrc_passive - qfrc_bias in qvel, step VELOCITY_STEP: the damping forces are linear in
    the velocity and the velocity-squared terms of qfrc_bias cancel) and M (``mj_fullM``);
    one of each complex-conjugate pair (Im >= 0) and every real one."""
    import mujoco

    from pms_mujoco.modal import linearize_at

    lin = linearize_at(system, qpos, load)
    m = system.model
    d = mujoco.MjData(m)
    nv = m.nv
    C = np.zeros((nv, nv))
    with mount_forces(system, load, damping=True):
        for j in range(nv):
            out = []
            for sign in (1.0, -1.0):
                d.qpos[:] = qpos
                d.qvel[:] = 0.0
                d.qvel[j] = sign * VELOCITY_STEP
                mujoco.mj_forward(m, d)
                out.append(d.qfrc_passive - d.qfrc_bias)
            C[:, j] = -(out[0] - out[1]) / (2.0 * VELOCITY_STEP)
    if any(c.branches for c in system.connections):  # the branches' own states (held at rest above)
        lam = branch_poles(system, kinematics_at(system, qpos), lin.stiffness, C, lin.mass)
    else:
        a = np.linalg.solve(lin.mass, np.hstack([lin.stiffness, C]))
        lam = np.linalg.eigvals(np.block([[np.zeros((nv, nv)), np.eye(nv)], [-a[:, :nv], -a[:, nv:]]]))
    big = float(np.abs(lam).max())
    return lam[lam.imag >= -1e-12 * big]


def transient_basis(poles: np.ndarray, omega: float, window_s: float) -> np.ndarray:
    """The poles a fit window models (``fit_harmonic``): those that have not died out within
    a window (Re lambda T_w > -TRANSIENT_DEAD) and whose frequency is not within
    RESONANCE_BINS / T_w (rad/s: 2 pi x that) of the load's, where the two cannot be told
    apart in one window (that mode's transient is left to decay)."""
    keep = (poles.real * window_s > -TRANSIENT_DEAD) & (
        np.abs(np.abs(poles.imag) - omega) * window_s > 2.0 * math.pi * RESONANCE_BINS)
    return poles[keep]


def harmonic_response(system: MjSystem, frequency_hz: float, load, case: str | None = None, *,
                      loss_factor: np.ndarray | None = None, slope_factors: np.ndarray | None = None,
                      steps_per_period: int = STEPS_PER_PERIOD, max_steps: int = MAX_STEPS,
                      callback: str = "compiled",
                      progress: Callable[[float, float], None] | None = None) -> HarmonicResponse:
    """MuJoCo's steady response to the harmonic load ``load`` ((6,) force N and moment N m at
    the CG, PCS; complex for phases) at ``frequency_hz`` (> 0) about the operating point
    ``case`` (None: the reference pose, the dead weight's), the mount damping on (structural
    damping through ``equivalent_damping`` of ``loss_factor``).  See the module docstring.
    ``slope_factors`` (nc, 6): the laws' slopes scaled by them about the operating
    deflections (``forces.scaled_slopes``: the mounts' dynamic factors), the loss factors'
    k with them.  ``callback``: 'compiled' (``compiled_forces``, the default where the system
    allows it) or 'python' (``forces.MountForces``): the same forces, to round-off.
    ``progress(simulated s, longest s)`` is called about every PROGRESS_S of wall time.  A
    run stops unsettled after ``max_steps`` steps.  ModelError for a frequency that is not
    positive."""
    import mujoco

    t0 = time.perf_counter()
    f = float(frequency_hz)
    if not (f > 0 and math.isfinite(f)):
        raise ModelError(f"harmonic response: the frequency must be positive, got {frequency_hz}")
    F = np.asarray(load, dtype=complex).reshape(6)
    w = 2.0 * math.pi * f
    qpos_op = at_rest(system, operating_qpos(system, case))  # the fluid bodies at rest there too
    mean_f, mean_m = load_vector(system.case(case) if case is not None else None)
    if slope_factors is not None:
        system = scaled_slopes(system, qpos_op, slope_factors)
    damping = equivalent_damping(system, loss_factor, w, qpos_op)
    sysd = replace(system, connections=tuple(replace(c, damping=tuple(float(v) for v in row))
                                             for c, row in zip(system.connections, damping)))
    poles = operating_poles(sysd, qpos_op, (mean_f, mean_m))
    sigma = float(-poles.real.max())
    if not (sigma > 0 and math.isfinite(sigma)):
        raise ModelError(f"harmonic response: a mode of '{system.name}' has no damping (decay rate {sigma:.3g} "
                         "1/s): it never settles")
    h, n, every = timestep(sysd, f, qpos_op, steps_per_period)
    oscillating = np.abs(poles.imag[poles.imag > 0])
    f_low = float(oscillating.min()) / (2.0 * math.pi) if oscillating.size else f
    ramp_periods = int(math.ceil(RAMP_CYCLES * f / f_low))
    ramp_s = ramp_periods / f
    window = max(1, int(round(WINDOW_S * f)), int(math.ceil(WINDOW_LOW_PERIODS * f / f_low)))
    basis = transient_basis(poles, w, window / f)
    longest = ramp_s + math.log(1.0 / DECAY_FRACTION) / sigma + 2 * window / f
    ramp_steps, per_window = ramp_periods * n, window * n
    windows = min(max(2, math.ceil((longest - ramp_s) * f / window)),
                  max(2, (int(max_steps) - ramp_steps) // per_window))
    total = ramp_steps + windows * per_window  # the ramp, then whole windows (at least two)
    q = math.exp(-sigma * window / f)
    next_report = time.perf_counter() + PROGRESS_S
    m, d = sysd.model, mujoco.MjData(sysd.model)
    saved = (m.opt.timestep, m.opt.integrator, m.dof_damping.copy())
    pt = sysd.body_ids[0]
    fits, transient, settled, steps = [], math.inf, False, 0
    try:
        m.opt.timestep = h
        m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
        m.dof_damping[:] = 0.0
        d.qpos[:] = qpos_op
        d.qvel[:] = 0.0
        mujoco.mj_kinematics(m, d)
        R_op = d.xmat[pt].reshape(3, 3).copy()
        x_op = d.xpos[pt].copy()
        with _forces(sysd, d, (mean_f, mean_m), (F, w, ramp_s), callback) as (_, sample, after_step):
            samples, times = [], []
            while steps < total:
                mujoco.mj_step(m, d)
                after_step(d)
                steps += 1
                if steps <= ramp_steps or (steps - ramp_steps) % every:
                    continue
                if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):  # a NaN stays
                    raise ModelError(f"harmonic response: unstable at t = {steps * h:.4g} s with dt = {h:.3g} s")
                samples.append(sample(m, d, pt, x_op, R_op))
                times.append(steps * h)
                if (steps - ramp_steps) % per_window == 0:
                    fits.append(fit_harmonic(np.array(times), np.array(samples), w, basis))
                    if progress is not None and time.perf_counter() > next_report:
                        progress(steps * h, total * h)
                        next_report = time.perf_counter() + PROGRESS_S
                    samples, times = [], []
                    if len(fits) >= 2:
                        transient = _transient(fits[-2], fits[-1], sysd, q)
                        if transient < SETTLE_TOL:
                            settled = True
                            break
    finally:
        m.opt.timestep, m.opt.integrator = saved[0], saved[1]
        m.dof_damping[:] = saved[2]
    a = fits[-1]
    nc = len(sysd.connections)
    return HarmonicResponse(f, F, tuple(c.name for c in sysd.connections), a[:3], a[3:6],
                            a[6:6 + 6 * nc].reshape(nc, 6), damping, h, n, steps, steps * h, ramp_s, window, settled,
                            transient, sigma, time.perf_counter() - t0, a[6 + 6 * nc:])


def fluid_links(system: MjSystem) -> list[tuple[int, FluidLink]]:
    """(connection index, fluid path) of every hydraulic fluid body of ``system``, in the
    order of ``HarmonicResponse.fluid``."""
    return [(i, fl) for i, c in enumerate(system.connections) for fl in c.fluid]


@dataclass(frozen=True)
class MountReading:
    """One direction of one mount read off a harmonic run as a rig reads it (``read_mount``).

    Attributes:
        stiffness: the force the mount puts on the ground along the direction per unit
            deflection, complex (N/m or N m/rad): the blocked transfer stiffness a rig measures.
        drive: the force on the powertrain's side per unit deflection (N/m): for a hydraulic
            direction tangent - k1 k2 / (k1 + k2) + i w c_r + k1 (1 - y / e) from the fluid
            body's own displacement y (it differs from ``stiffness`` by the fluid's inertia
            force); ``stiffness`` for every other direction.
        deflection: the deflection amplitude e along the direction, complex (m or rad).
        spread: how many times the run's transient estimate (relative to each quantity's
            largest component) the relative error of ``stiffness`` can be: the transient
            carried to e and to the force.
    """

    stiffness: complex
    drive: complex
    deflection: complex
    spread: float


def operating_tangent(system: MjSystem, connection: int, direction: int) -> float:
    """The slope (N/m or N m/rad, no factor) of MuJoCo's own static curve of ``direction``
    (0-5) of ``connection`` at its deflection in the reference pose, the fluid bodies at rest."""
    e0 = operating_deflections(system, at_rest(system, operating_qpos(system, None)))
    conn = system.connections[connection]
    return float((*conn.translational, *conn.rotational)[direction].tangent(float(e0[connection, direction])))


def read_mount(system: MjSystem, h: HarmonicResponse, connection: int, direction: int) -> MountReading:
    """``direction`` (0-5, the mount's LCS) of ``connection`` (a mount between the powertrain
    and the ground) from the run ``h``, as a rig reads one mount: the deflection amplitude from
    the CG's translation and rotation (dx + theta x r and theta, into the ground site's LCS,
    exact to first order in the amplitude) and the force on the ground along it (the sampled
    force of the connection in that LCS).  Nothing of the analytic frequency response is used."""
    import mujoco

    m, d = system.model, mujoco.MjData(system.model)
    d.qpos[:] = m.qpos0
    mujoco.mj_kinematics(m, d)
    conn = system.connections[connection]
    S = d.site_xmat[conn.site_b].reshape(3, 3)  # the ground site: fixed
    r = d.site_xpos[conn.site_a] - d.xpos[system.body_ids[0]]
    j = int(direction)
    if j < 3:
        motion = h.cg_translation + np.cross(h.cg_rotation, r)
        e = complex((S.T @ motion)[j])
        F = complex((S.T @ h.transmitted[connection, :3])[j])
        left_e = (np.abs(h.cg_translation).max() + np.abs(h.cg_rotation).max() * np.linalg.norm(r)) / abs(e)
        left_F = np.abs(h.transmitted[connection, :3]).max() / abs(F)
    else:
        e = complex((S.T @ h.cg_rotation)[j - 3])
        F = complex((S.T @ h.transmitted[connection, 3:])[j - 3])
        left_e = np.abs(h.cg_rotation).max() / abs(e)
        left_F = np.abs(h.transmitted[connection, 3:]).max() / abs(F)
    drive = F / e
    for k, (c, fl) in enumerate(fluid_links(system)):
        if c == connection and fl.direction == j:
            w = 2.0 * math.pi * h.frequency_Hz
            drive = (operating_tangent(system, connection, j) - fl.static_share + 1j * w * fl.rubber_damping
                     + fl.k1 * (1.0 - complex(h.fluid[k]) / e))
    return MountReading(F / e, complex(drive), e, float(left_e + left_F))


@contextlib.contextmanager
def _forces(system: MjSystem, d, mean, harmonic, callback: str):
    """The mount forces with the staged harmonic load installed for the block, and the
    sampler: (callback state, sample(m, d, pt, x_op, R_op)); compiled or in Python."""
    import mujoco

    if callback not in ("compiled", "python"):
        raise ValueError(f"callback must be 'compiled' or 'python', got {callback!r}")
    if callback == "compiled":
        from pms_mujoco.compiled_forces import compiled_mount_forces, supported

        if supported(system):
            with compiled_mount_forces(system, d, mean, damping=True, harmonic=harmonic) as cb:
                adr = [fl.qpos_adr for _, fl in fluid_links(system)]
                yield cb, functools.partial(_sample_compiled, cb, adr), cb.advance
            return
    if time_domain_laws(system):
        raise ValueError(f"'{system.name}': the time-domain mount laws (hydraulic fluid bodies, Maxwell branches) "
                         "are stepped by the compiled callback only")
    with mount_forces(system, mean, damping=True) as cb:
        mujoco.set_mjcb_passive(_staged(cb, *harmonic, *mean))  # removed by mount_forces
        yield cb, functools.partial(_sample, system, cb), _nothing


def _nothing(d) -> None:
    """No state of the mounts' own to advance after a step."""


def _sample_compiled(cb, fluid_adr: list[int], m, d, pt: int, x_op: np.ndarray, R_op: np.ndarray) -> np.ndarray:
    """``_sample`` with the connections' forces from the compiled kernel (``cb.sample``), then
    the fluid bodies' joint positions (``fluid_adr``: their qpos addresses)."""
    import mujoco

    mujoco.mj_kinematics(m, d)
    R = d.xmat[pt].reshape(3, 3)
    return np.concatenate([d.xpos[pt] - x_op, rotvec_from_matrix((R @ R_op.T).ravel().tolist()),
                           cb.sample(d).reshape(-1), d.qpos[fluid_adr]])


def _staged(cb, F: np.ndarray, w: float, ramp_s: float, mean_f: list[float], mean_m: list[float]):
    """The passive callback that sets the load of ``cb`` (MountForces) at the stage's time
    d.time, F_case + s(t) Re(F e^{i w t}), then adds the mount forces (``cb(m, d)``)."""
    Fr, Fi = F.real.tolist(), F.imag.tolist()

    def staged(m, d) -> None:
        t = d.time
        s = math.sin(0.5 * math.pi * t / ramp_s) ** 2 if t < ramp_s else 1.0
        c, sn = s * math.cos(w * t), s * math.sin(w * t)
        cb.force = [mean_f[k] + c * Fr[k] - sn * Fi[k] for k in range(3)]
        cb.moment = [mean_m[k] + c * Fr[3 + k] - sn * Fi[3 + k] for k in range(3)]
        cb(m, d)

    return staged


def _sample(system: MjSystem, cb, m, d, pt: int, x_op: np.ndarray, R_op: np.ndarray) -> np.ndarray:
    """One sample: CG translation (3), small rotation (3), per connection the force and
    moment on side B with damping (6 nc), SI, at d's state."""
    import mujoco

    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_comVel(m, d)
    xpos, xmat = d.site_xpos.tolist(), d.site_xmat.tolist()
    R = d.xmat[pt].reshape(3, 3)
    out = [*(d.xpos[pt] - x_op), *rotvec_from_matrix((R @ R_op.T).ravel().tolist())]
    for c in system.connections:
        pa, pb, sb = xpos[c.site_a], xpos[c.site_b], xmat[c.site_b]
        _, _, F, M = spring_law(xmat[c.site_a], sb, pa, pb, (*c.translational, *c.rotational), c.preload, True)
        F, M = cb.add_damping(m, d, c.site_a, c.site_b, c.mj_body_b, pa, pb, sb, c.damping, F, M)
        out += [*F, *M]
    return np.array(out, dtype=float)


def fit_harmonic(t: np.ndarray, y: np.ndarray, omega: float, poles: np.ndarray | None = None) -> np.ndarray:
    """Complex amplitudes A (q,) of samples y (S, q) at times t (S,) s: the least-squares fit
    a0 + a cos(w t) + b sin(w t) of each column, A = a - i b (y ~ a0 + Re(A e^{i w t})),
    with, for each of ``poles`` (the free modes' eigenvalues lambda, ``transient_basis``),
    the decaying free oscillation e^{Re lambda tau} (cos, sin)(Im lambda tau), tau = t - t[0]
    (one column for a real lambda), fitted alongside so that a transient that has not died
    out is not taken for the steady response (columns scaled to a largest value 1; singular
    values below FIT_RCOND of the largest dropped)."""
    cols = [np.ones_like(t), np.cos(omega * t), np.sin(omega * t)]
    if poles is not None and poles.size:
        tau = t - t[0]
        for lam in poles:
            env = np.exp(lam.real * tau)
            if lam.imag > 0:
                cols += [env * np.cos(lam.imag * tau), env * np.sin(lam.imag * tau)]
            else:
                cols.append(env)
    basis = np.column_stack(cols)
    scale = np.abs(basis).max(axis=0)
    coef = np.linalg.lstsq(basis / scale, y, rcond=FIT_RCOND)[0] / scale[:, None]
    return coef[1] - 1j * coef[2]


def quantities(names: tuple[str, ...] | list[str]) -> list[tuple[str, str, slice]]:
    """The quantities compared as one, as (label, kind, slice of a vector of 6 + 6 nc): the CG
    translation and rotation (kind 'motion'), then per connection its force ('force') and
    its moment ('moment')."""
    out = [("CG translation", "motion", slice(0, 3)), ("CG rotation", "motion", slice(3, 6))]
    for c, name in enumerate(names):
        out += [(f"{name} force", "force", slice(6 + 6 * c, 9 + 6 * c)),
                (f"{name} moment", "moment", slice(9 + 6 * c, 12 + 6 * c))]
    return out


def field_units(values: np.ndarray) -> np.ndarray:
    """A vector of 6 + 6 nc amplitudes (m, rad, then N and N m per connection) with the CG's
    in mm and deg (so that translation and rotation compare as one kind)."""
    v = np.array(values, dtype=complex)
    v[:3] = units.mm(v[:3])
    v[3:6] = units.deg(v[3:6])
    return v


def relative_differences(reference: np.ndarray, other: np.ndarray, names) -> dict[str, float]:
    """Per quantity (``quantities``), max |other - reference| over its components relative to
    its largest |reference| component; quantities below QUIET of the largest of their kind
    (motion in mm and deg, force N, moment N m) are left out.  Complex amplitudes (6 + 6 nc,)
    SI: compare amplitudes by passing |A|."""
    ref, oth = field_units(reference), field_units(other)
    qs = quantities(names)
    largest = {kind: max(float(np.abs(ref[sl]).max()) for _, k, sl in qs if k == kind) for kind in ("motion", "force", "moment")}
    out = {}
    for label, kind, sl in qs:
        big = float(np.abs(ref[sl]).max())
        if big <= QUIET * largest[kind] or big == 0.0:
            continue
        out[label] = float(np.abs(oth[sl] - ref[sl]).max()) / big
    return out


def _transient(previous: np.ndarray, latest: np.ndarray, system: MjSystem, q: float) -> float:
    """The transient left in the latest window, relative to each quantity's largest
    amplitude (``relative_differences``): q / (1 - q) x the change between two windows."""
    diffs = relative_differences(latest, previous, [c.name for c in system.connections])
    return (max(diffs.values()) if diffs else 0.0) * q / (1.0 - q)
