"""What an engineer reads off a mode beside its KED, and the modes with frequency-dependent
mount stiffness (docs/vibration.md section 9).

Strain energy per mount and direction.  For a mode shape x (all unknowns; massless struts
recovered from the powertrain's part by the condensation, x_s = -Z_ss^-1 Z_sp x_p) every
mount direction v deflects by e_v = d_v x (d_v its row of the deflection Jacobian) and stores
U_v = k_v e_v^2 / 2 (k_v its slope at the operating point, dynamic factor included, or the
storage stiffness Re K*(w) of a frequency-dependent direction at the mode's frequency).  The
share of each is 100 U_v / sum_v U_v (it sums to 100 % per mode; the geometric stiffness of
the exact kinematics, which belongs to no mount, is not in the sum).  The mount deflection
amplitudes per mode are the e_v of the shape as printed (largest CG component 1 mm or 1 deg),
mm along and deg about each mount's local axes.

Modes at the stiffness of their own frequency.  With the complex condensed stiffness
K_c(w) (the frequency response's Z(w) + w^2 M: tangent, loss factors, viscous damping at w and
every frequency-dependent law's K*(w), struts condensed at w), each mode j solves

    K_c(w_j) phi_j = lambda_j M phi_j,   w_j = sqrt(Re lambda_j)

iterated from the constant-factor mode's frequency (lambda_j the eigenvalue whose vector the
constant-factor shape j is assigned to, by the one-to-one assignment of largest total MAC at
that frequency; a secant step on w - sqrt(Re lambda_j(w)) once two iterates exist) until w_j
changes by less than ``TOL_HZ``; the modal damping ratio is
zeta_j = Im lambda_j / (2 Re lambda_j) (eta / 2 for a loss factor eta, c / (2 sqrt(k m)) for
a viscous damper, at w_j).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pms_analytic.linear.frf import (
    Linearisation,
    dynamic_stiffness,
    linearise,
    variable_excess,
)
from pms_analytic.linear.modes import (
    COORDINATES,
    NP,
    Modes,
    ked,
    operating_modes,
    shapes_field_units,
)
from pms_analytic.model.tolerances import TOL_HZ, STRUT_PINV_RCOND as PINV_RCOND
from pms_analytic.model.units import DEG, MM

MAX_ITERATIONS = 60  #: iterations per mode before it is reported not converged


@dataclass(frozen=True)
class ModeEnergy:
    """Per mode, the strain energy share and the deflection of every mount direction.

    Attributes:
        mounts: the connection names.
        strain_energy_percent: (6, nc, 6) per mode (ascending), connection and direction
            (u v w translational, u v w rotational), % of the mode's mount strain energy.
        amplitude: (6, nc, 6) the deflection amplitudes of the mode shape as printed
            (largest CG component 1 mm or 1 deg): mm along u v w, deg about u v w.
    """

    mounts: tuple[str, ...]
    strain_energy_percent: np.ndarray
    amplitude: np.ndarray


@dataclass(frozen=True)
class DynamicModes:
    """The six modes at one operating point with each mode at the stiffness of its frequency.

    Attributes:
        name: 'static' or the load case's name.
        frequencies_Hz: (6,) the iterated frequencies, Hz, ascending.
        constant_Hz: (6,) the constant-factor frequency each started from, Hz (the same
            order: a strongly frequency-dependent mount may reorder the modes).
        damping_ratio: (6,) zeta from the complex eigenvalue (dimensionless).
        iterations: (6,) iterations each needed.
        converged: (6,) True where the frequency settled to TOL_HZ.
        shapes: (6, 6) mode shapes at the CG, one per row (mm, deg; largest component +1).
        ked_percent: (6, 6) KED of the shapes, rows x y z rx ry rz, columns the modes, %.
        dominant: per mode, the coordinate of its largest KED entry.
        energy: strain energy shares and mount amplitudes at each mode's own frequency.
    """

    name: str
    frequencies_Hz: tuple[float, ...]
    constant_Hz: tuple[float, ...]
    damping_ratio: tuple[float, ...]
    iterations: tuple[int, ...]
    converged: tuple[bool, ...]
    shapes: np.ndarray
    ked_percent: np.ndarray
    dominant: tuple[str, ...]
    energy: ModeEnergy


def _condensed(lin: Linearisation, omega: float) -> tuple[np.ndarray, np.ndarray]:
    """(K_c (6, 6) complex, Y (ns, 6)) at ``omega``: the complex stiffness Z(w) + w^2 M_pp
    condensed onto the powertrain, and the other bodies' recovery x_s = -Y x_p (their own
    inertia -w^2 M_ss stays in Z_ss: a subframe's or a massive strut's)."""
    Z = dynamic_stiffness(lin, np.array([omega]))[0]
    Z[:NP, :NP] += omega * omega * lin.M[:NP, :NP]
    if lin.n == NP:
        return Z, np.zeros((0, NP))
    Zpp, Zps, Zsp, Zss = Z[:NP, :NP], Z[:NP, NP:], Z[NP:, :NP], Z[NP:, NP:]
    Y = np.linalg.pinv(Zss, rcond=PINV_RCOND) @ Zsp if lin.free_roll else np.linalg.solve(Zss, Zsp)
    return Zpp - Zps @ Y, Y


def _real_shape(v: np.ndarray) -> np.ndarray:
    """A complex eigenvector turned so that its largest component is real, its real part."""
    k = int(np.argmax(np.abs(v)))
    return np.real(v * np.exp(-1j * np.angle(v[k])))


def _si(shape_field: np.ndarray) -> np.ndarray:
    """A CG shape in mm and deg (6,) to SI (m, rad)."""
    return np.concatenate([shape_field[:3] * MM, shape_field[3:] * DEG])


def mount_energy(lin: Linearisation, shapes: np.ndarray, omegas: np.ndarray | None = None,
                 inertia_at: np.ndarray | None = None) -> ModeEnergy:
    """``ModeEnergy`` of the CG mode shapes ``shapes`` (6, 6) (rows, mm and deg) at the
    operating point of ``lin``: the struts recovered at each mode's ``omegas`` (rad/s; None:
    the static condensation of the tangent stiffness, as ``pms modes`` condenses), each
    frequency-dependent direction's storage stiffness Re K*(w) at that frequency (None: the
    slopes of ``lin``).  ``inertia_at`` (rad/s, one per mode): in the static condensation,
    the other bodies' own inertia at that frequency (K_ss - w^2 M_ss: a subframe, a strut
    with a mass; nothing for massless struts)."""
    nm = shapes.shape[0]
    nc = len(lin.names)
    se = np.zeros((nm, nc, 6))
    amp = np.zeros((nm, nc, 6))
    for j in range(nm):
        w = 0.0 if omegas is None else float(omegas[j])
        xp = _si(shapes[j])
        _, Y = _condensed(lin, w) if omegas is not None else _static_condensed(
            lin, 0.0 if inertia_at is None else float(inertia_at[j]))
        x = np.concatenate([xp, np.real(-(Y @ xp))])
        e = np.einsum("cjn,n->cj", lin.D, x)
        k = lin.slopes.copy()
        if omegas is not None and lin.variable:
            excess = variable_excess(lin, np.array([w]))[0]
            for v, dk in zip(lin.variable, excess):
                k[v.connection, v.direction] += dk.real
        u = 0.5 * k * e * e
        total = u.sum()
        se[j] = 100.0 * u / total if total > 0 else np.nan
        amp[j] = np.concatenate([e[:, :3] / MM, e[:, 3:] / DEG], axis=1)
    return ModeEnergy(tuple(lin.names), se, amp)


def _static_condensed(lin: Linearisation, omega: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The static condensation of the real tangent stiffness (``modes.condense``), the other
    bodies' inertia at ``omega`` (rad/s) kept in their block (zero for massless struts)."""
    K = lin.K
    if lin.n == NP:
        return K, np.zeros((0, NP))
    Y = np.linalg.pinv(K[NP:, NP:] - omega * omega * lin.M[NP:, NP:], rcond=1e-12) @ K[NP:, :NP]
    return K[:NP, :NP] - K[:NP, NP:] @ Y, Y


def constant_energy(system: Any, point: str | None, modes: Modes, *, dynamic: bool = True) -> ModeEnergy:
    """``mount_energy`` of the constant-factor ``modes`` of ``system`` at ``point`` (the
    tangent stiffness's slopes, dynamic factor included when ``dynamic``)."""
    lin = linearise(system, point, dynamic=dynamic, frequency_dependent=False)
    return mount_energy(lin, modes.shapes, inertia_at=2.0 * math.pi * np.asarray(modes.frequencies_Hz))


def _assigned(vecs: np.ndarray, reference: np.ndarray, M: np.ndarray) -> np.ndarray:
    """For each reference shape (columns of ``reference``) the index of the eigenvector
    (columns of ``vecs``) it is assigned to: the one-to-one assignment of largest total
    mass-weighted MAC (``scipy.optimize.linear_sum_assignment``)."""
    from scipy.optimize import linear_sum_assignment

    a = reference.astype(complex)
    cross = np.abs(a.conj().T @ M @ vecs) ** 2
    norm = np.outer(np.einsum("ij,ik,kj->j", a.conj(), M, a).real, np.einsum("ij,ik,kj->j", vecs.conj(), M, vecs).real)
    rows, cols = linear_sum_assignment(-(cross / norm))
    out = np.empty(reference.shape[1], dtype=int)
    out[rows] = cols
    return out


def dynamic_modes(system: Any, point: str | None = None) -> DynamicModes:
    """The modes of ``system`` at ``point`` (None or 'static', or a solved case) with every
    mode at the stiffness of its own frequency (see the module docstring): the mounts'
    frequency-dependent laws, dynamic factors, loss factors and damping as ``pms frf`` has
    them, the struts massless (condensed at each frequency)."""
    lin = linearise(system, point, dynamic=True)
    start = operating_modes(system, [point], dynamic=True)[0]
    Mpp = lin.M[:NP, :NP]
    reference = np.array([_si(s) for s in start.shapes]).T  # (6, 6) columns: the constant-factor shapes
    freqs, zetas, its, conv, shapes = [], [], [], [], []
    for j, f0 in enumerate(start.frequencies_Hz):
        f, done, n = max(f0, 1e-3), False, 0
        lam = complex(0.0)
        vec = _si(start.shapes[j]).astype(complex)
        history: list[tuple[float, float]] = []
        while n < MAX_ITERATIONS:
            n += 1
            Kc, _ = _condensed(lin, 2 * math.pi * f)
            vals, vecs = np.linalg.eig(np.linalg.solve(Mpp, Kc))
            k = _assigned(vecs, reference, Mpp)[j]
            lam, vec = complex(vals[k]), vecs[:, k]
            f_new = math.sqrt(max(lam.real, 0.0)) / (2 * math.pi)
            if abs(f_new - f) < TOL_HZ:
                f, done = f_new, True
                break
            history.append((f, f_new - f))
            if len(history) >= 2 and history[-1][1] != history[-2][1]:  # secant on g(f) = F(f) - f
                (fa, ga), (fb, gb) = history[-2], history[-1]
                step = -gb * (fb - fa) / (gb - ga)
                f = min(max(fb + step, 0.5 * fb), 2.0 * fb) if math.isfinite(step) else f_new
            else:
                f = f_new
        freqs.append(f)
        zetas.append(lam.imag / (2 * lam.real) if lam.real > 0 else math.nan)
        its.append(n)
        conv.append(done)
        shapes.append(_real_shape(vec))
    order = np.argsort(freqs, kind="stable")  # ascending, as every mode table
    freqs, zetas, its, conv = ([v[i] for i in order] for v in (freqs, zetas, its, conv))
    constant = [start.frequencies_Hz[i] for i in order]
    phi = np.array([shapes[i] for i in order]).T  # (6, 6) columns, SI
    shapes_f = shapes_field_units(phi[None])[0]
    E = ked(phi[None], Mpp[None])[0]
    dominant = tuple(COORDINATES[i] for i in np.argmax(E, axis=0))
    energy = mount_energy(lin, shapes_f, 2 * math.pi * np.array(freqs))
    return DynamicModes(start.name, tuple(freqs), tuple(constant), tuple(zetas), tuple(its), tuple(conv),
                        shapes_f, E, dominant, energy)


def mode_extras(system: Any, names: Sequence[str | None], points: Sequence[Modes], dynamic: bool,
                massless: bool, frequency_dependent: bool) -> dict[str, Any]:
    """Per operating point name: 'energy' (``constant_energy`` of its modes; massless struts
    only) and 'dynamic' (``dynamic_modes``, when some mount has a frequency-dependent law,
    ``dynamic`` and ``frequency_dependent``)."""
    laws = any(law is not None for c in system.assembly.conns for law in c.mount.frequency_dependent)
    out: dict[str, Any] = {}
    for point, m in zip(names, points):
        out[m.name] = {"energy": constant_energy(system, point, m, dynamic=dynamic) if massless else None,
                       "dynamic": dynamic_modes(system, point) if laws and dynamic and frequency_dependent and massless
                       else None}
    return out
