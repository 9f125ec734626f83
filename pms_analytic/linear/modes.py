"""The six rigid-body modes of the powertrain at an operating point (docs/method.md section 7.2).

At an equilibrium (the dead weight's, or a load case's) the tangent stiffness K_T and the
mass matrix M of the solved system give

    K phi = w^2 M phi,   f = w / (2 pi)                      (six modes, ascending)

with the massless struts condensed statically, K = Kpp - Kps Kss^+ Ksp (a strut mechanism
that nothing resists, the set III roll, drops out through the pseudo-inverse).  Per mode:

    KED_ij = 100 phi_ij (M phi_j)_i / (phi_j^T M phi_j)     kinetic energy distribution, %

over the CG coordinates i = x, y, z, rx, ry, rz (columns sum to 100; an entry may be slightly
negative when the inertia has products); the dominant coordinate is the largest entry and the
decoupling of the mode is that entry.  With the crankshaft axis e (PCS): the torque roll axis
TRA = I^-1 e / |I^-1 e|, the elastic torque axis eTRA = the rotation of K^-1 [0; e],
normalised, the angle between the two axes, and each mode's share of kinetic energy in
rotation about the TRA, (u^T M phi)^2 / ((u^T M u)(phi^T M phi)) with u = [0; TRA].

Everything here is pure maths on SI arrays, batched over operating points: K (B, n, n),
M (B, n, n) or (n, n); the powertrain is unknowns 0..5, the struts follow.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np

from pms_analytic.model import tolerances as tol
from pms_analytic.model.tolerances import SYMMETRY_RTOL
from pms_analytic.model.model import Model, mass_matrix
from pms_analytic.model.options import Options
from pms_analytic.model.units import deg, mm

COORDINATES: tuple[str, ...] = ("x", "y", "z", "rx", "ry", "rz")
NP = 6  #: the powertrain's unknowns come first


@dataclass(frozen=True)
class TorqueRollAxis:
    """The torque roll axis against the elastic one at an operating point.

    Attributes:
        crank_axis: e, unit vector in PCS.
        direction: TRA = I^-1 e, normalised (PCS), oriented with e.
        etra_direction: eTRA, the rotation axis of K^-1 [0; e], normalised, oriented with e.
        angle_deg: the angle between the two axes (as lines, 0-90 deg).
        roll_share_percent: per mode, the share of its kinetic energy in rotation about
            the TRA through the CG, %.
    """

    crank_axis: tuple[float, float, float]
    direction: tuple[float, float, float]
    etra_direction: tuple[float, float, float]
    angle_deg: float
    roll_share_percent: tuple[float, ...]


@dataclass(frozen=True)
class Modes:
    """The six modes of the powertrain at one operating point (the field's units).

    Attributes:
        name: 'static' or the load case's name.
        stable: False when the tangent stiffness has a negative eigenvalue.
        frequencies_Hz: six frequencies, ascending (a negative eigenvalue gives a negative
            'frequency' -sqrt(|w^2|)/2pi, so that it sorts first and cannot be mistaken).
        shapes: (6, 6) mode shapes at the CG, one per row: translation mm and rotation deg,
            each normalised to a largest component of +1.
        ked_percent: (6, 6) rows x y z rx ry rz, columns the modes ascending, %.
        dominant: per mode, the coordinate of its largest KED entry.
        decoupling_percent: per mode, that entry, %.
        tra: the torque roll axis comparison, or None without a crank axis.
        complex_part: largest |imaginary part| of an eigenvalue relative to its modulus
            (a non-symmetric tangent stiffness); 0 for a symmetric one.
    """

    name: str
    stable: bool
    frequencies_Hz: tuple[float, ...]
    shapes: np.ndarray
    ked_percent: np.ndarray
    dominant: tuple[str, ...]
    decoupling_percent: tuple[float, ...]
    tra: TorqueRollAxis | None
    complex_part: float


def condense(K: np.ndarray) -> np.ndarray:
    """Static condensation of the massless struts: (B, n, n) -> (B, 6, 6),
    K = Kpp - Kps Kss^+ Ksp (pseudo-inverse: a free strut roll carries nothing)."""
    K = np.asarray(K, dtype=float)
    if K.shape[-1] == NP:
        return K.copy()
    Kpp, Kps = K[..., :NP, :NP], K[..., :NP, NP:]
    Ksp, Kss = K[..., NP:, :NP], K[..., NP:, NP:]
    return Kpp - Kps @ np.linalg.pinv(Kss, rcond=tol.STRUT_PINV_RCOND) @ Ksp




def eigen(K: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """w^2 (B, 6) ascending, the eigenvectors (B, 6, 6) as columns (real, SI, unit length,
    largest component positive), and the relative imaginary part (B,) of K phi = w^2 M phi
    for (B, 6, 6) K and M (M symmetric positive definite).

    A symmetric K (``SYMMETRY_RTOL``) is the symmetric generalized eigenproblem, solved
    through the Cholesky factor of M (``eigen_symmetric``); any other K, e.g. a paper
    kinematics stiffness under load, by the general one (``eigen_general``)."""
    K = np.asarray(K, dtype=float)
    M = np.broadcast_to(np.asarray(M, dtype=float), K.shape)
    sym = np.max(np.abs(K - np.swapaxes(K, -1, -2)), axis=(-2, -1)) <= SYMMETRY_RTOL * np.max(np.abs(K), axis=(-2, -1))
    if sym.all():
        return eigen_symmetric(K, M)
    if not sym.any():
        return eigen_general(K, M)
    lam, vec = np.empty(K.shape[:-1]), np.empty(K.shape)
    imag = np.zeros(K.shape[:-2])
    lam[sym], vec[sym], imag[sym] = eigen_symmetric(K[sym], M[sym])
    lam[~sym], vec[~sym], imag[~sym] = eigen_general(K[~sym], M[~sym])
    return lam, vec, imag


def _unit_columns(vec: np.ndarray) -> np.ndarray:
    """Each column scaled to unit length with its largest component positive."""
    vec = vec / np.linalg.norm(vec, axis=-2, keepdims=True)
    big = np.take_along_axis(vec, np.argmax(np.abs(vec), axis=-2)[..., None, :], -2)
    return vec * np.where(big < 0, -1.0, 1.0)


def eigen_symmetric(K: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``eigen`` for symmetric K: with M = L L^T, the symmetric L^-1 K L^-T y = w^2 y
    (``eigh``, its symmetric part), phi = L^-T y; the imaginary part is 0."""
    L = np.linalg.cholesky(M)
    Li = np.linalg.inv(L)
    C = Li @ K @ np.swapaxes(Li, -1, -2)
    lam, y = np.linalg.eigh(0.5 * (C + np.swapaxes(C, -1, -2)))
    return lam, _unit_columns(np.swapaxes(Li, -1, -2) @ y), np.zeros(K.shape[:-2])


def eigen_general(K: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``eigen`` for any K: the eigenproblem of M^-1 K (``eig``), sorted by real part; the
    vectors rotated onto the real axis."""
    A = np.linalg.solve(M, K)
    lam, vec = np.linalg.eig(A)
    order = np.argsort(lam.real, axis=-1)
    lam = np.take_along_axis(lam, order, -1)
    vec = np.take_along_axis(vec, order[..., None, :], -1)
    imag = np.abs(lam.imag).max(axis=-1) / np.maximum(np.abs(lam).max(axis=-1), 1e-300)
    # a real eigenvalue's vector is real up to a complex phase: rotate it onto the real axis
    k = np.argmax(np.abs(vec), axis=-2)[..., None, :]
    phase = np.take_along_axis(vec, k, -2)
    vec = (vec * (np.abs(phase) / np.where(phase == 0, 1.0, phase))).real
    return lam.real, _unit_columns(vec), imag


def frequencies_hz(lam: np.ndarray) -> np.ndarray:
    """Frequencies (Hz) of eigenvalues w^2 (rad^2/s^2); negative ones as -sqrt(|w^2|)/2pi."""
    return np.sign(lam) * np.sqrt(np.abs(lam)) / (2.0 * np.pi)


def ked(phi: np.ndarray, M: np.ndarray) -> np.ndarray:
    """KED (B, 6, 6) in %: rows coordinates, columns modes, for shapes phi (B, 6, 6) as columns."""
    Mphi = M @ phi
    total = np.einsum("...ij,...ij->...j", phi, Mphi)
    return 100.0 * phi * Mphi / total[..., None, :]


def shapes_field_units(phi: np.ndarray) -> np.ndarray:
    """Mode shapes (B, 6 modes, 6) in mm and deg, each normalised to a largest component +1."""
    s = np.swapaxes(phi, -1, -2).copy()
    s[..., :3] = mm(s[..., :3])
    s[..., 3:] = deg(s[..., 3:])
    big = np.take_along_axis(s, np.argmax(np.abs(s), axis=-1)[..., None], -1)
    return s / big


def torque_roll_axis(K: np.ndarray, M: np.ndarray, phi: np.ndarray, crank_axis: np.ndarray) -> TorqueRollAxis:
    """TRA, eTRA, their angle and the roll shares for one operating point (K, M (6, 6), phi
    (6, 6) as columns, crank_axis (3,) any length)."""
    return _torque_roll_axes(K[None], M[None], phi[None], np.asarray(crank_axis, dtype=float)[None])[0]


def _torque_roll_axes(K: np.ndarray, M: np.ndarray, phi: np.ndarray, crank_axis: np.ndarray) -> list[TorqueRollAxis]:
    """``torque_roll_axis`` of B operating points at once: K, M, phi (B, 6, 6), crank_axis (B, 3)."""
    e = crank_axis / np.linalg.norm(crank_axis, axis=-1, keepdims=True)
    tra = np.linalg.solve(M[:, 3:, 3:], e[..., None])[..., 0]
    tra /= np.linalg.norm(tra, axis=-1, keepdims=True)
    rhs = np.concatenate([np.zeros_like(e), e], axis=-1)
    etra = np.linalg.solve(K, rhs[..., None])[..., 0][:, 3:]
    etra /= np.linalg.norm(etra, axis=-1, keepdims=True)
    tra, etra = (np.where(np.sum(v * e, axis=-1, keepdims=True) >= 0, v, -v) for v in (tra, etra))
    angle = np.degrees(np.arccos(np.minimum(1.0, np.abs(np.sum(tra * etra, axis=-1)))))
    u = np.concatenate([np.zeros_like(tra), tra], axis=-1)[:, None, :]  # (B, 1, 6)
    uM = u @ M
    share = (uM @ phi)[:, 0] ** 2 / ((uM @ np.swapaxes(u, -1, -2))[:, 0] * np.einsum("bij,bij->bj", phi, M @ phi))
    return [TorqueRollAxis(tuple(e[b].tolist()), tuple(tra[b].tolist()), tuple(etra[b].tolist()), float(angle[b]),
                           tuple((100.0 * share[b]).tolist())) for b in range(len(e))]


def is_stable(K: np.ndarray) -> np.ndarray:
    """(B,) True where the symmetric part of K (B, m, m), scaled to a unit diagonal, has no
    eigenvalue below -tolerances.STABILITY_TOL."""
    Ks = 0.5 * (K + np.swapaxes(K, -1, -2))
    dg = np.abs(np.diagonal(Ks, axis1=-2, axis2=-1))
    dg = np.maximum(dg, 1e-12 * np.maximum(dg.max(axis=-1, keepdims=True), 1e-300))
    s = 1.0 / np.sqrt(dg)
    return np.linalg.eigvalsh(s[..., :, None] * Ks * s[..., None, :]).min(axis=-1) >= -tol.STABILITY_TOL


def modes(names: list[str], K: np.ndarray, M: np.ndarray, crank_axis: np.ndarray | None = None) -> list[Modes]:
    """The modes of B operating points: K (B, n, n) tangent stiffnesses (SI, struts after
    the powertrain), M (B, n, n) or (n, n) mass matrices, names (B,), crank_axis (3,) for
    every point or (B, 3) one per point (PCS, any length), or None.  With massless bodies
    besides the powertrain (the paper's struts) they are condensed statically; where another
    body has a mass (a subframe, a strut with a mass) the powertrain's six modes come from the
    whole eigenproblem (``modes_with_bodies``)."""
    K = np.asarray(K, dtype=float)
    M = np.broadcast_to(np.asarray(M, dtype=float), K.shape)
    if massive_dofs(M)[NP:].any():  # a subframe or a strut with a mass: the whole eigenproblem
        return modes_with_bodies(names, K, M, crank_axis)[0]
    Kc = condense(K)
    Mc = M[..., :NP, :NP]
    lam, phi, imag = eigen(Kc, Mc)
    f = frequencies_hz(lam)
    E = ked(phi, Mc)
    shapes = shapes_field_units(phi)
    stable = is_stable(Kc)
    dom = np.argmax(E, axis=-2)  # (B, 6): per mode, the row of its largest KED entry
    decoupling = np.take_along_axis(E, dom[:, None, :], -2)[:, 0]
    tras: list[TorqueRollAxis | None] = [None] * len(names)
    if crank_axis is not None:
        cranks = np.broadcast_to(np.asarray(crank_axis, dtype=float), (len(names), 3))
        tras = list(_torque_roll_axes(Kc, Mc, phi, cranks))
    return [Modes(name, bool(stable[b]), tuple(f[b].tolist()), shapes[b], E[b],
                  tuple(COORDINATES[i] for i in dom[b]), tuple(decoupling[b].tolist()), tras[b], float(imag[b]))
            for b, name in enumerate(names)]


class OperatingPoints(Protocol):
    """What the modes need of a solved system (``statics.analysis.SolvedSystem``) at its
    operating points (None or 'static': the dead weight; else a solved case's name)."""

    @property
    def model(self) -> Model:
        """The model solved."""
        ...

    @property
    def options(self) -> Options:
        """The options it was solved under."""
        ...

    @property
    def n(self) -> int:
        """Unknowns of the system (6 per body)."""
        ...

    @property
    def dynamic_factors(self) -> dict[str, tuple[float, ...]]:
        """Each analysed connection's six dynamic factors (u, v, w, then rotational), by name."""
        ...

    def mass_matrix(self, case: str | None = None, strut_mass: float | None = None) -> np.ndarray:
        """M (n, n), SI, at the operating point (``strut_mass``: kg for the struts the file
        leaves massless)."""
        ...

    @property
    def assembly(self) -> Any:
        """The assembled system (``statics.assembly.Assembly``: its ``bodies`` names)."""
        ...

    def tangent_stiffnesses(self, cases: Sequence[str | None], *, dynamic: bool = False) -> np.ndarray:
        """K_T (len(cases), n, n), SI."""
        ...

    def operating_pose(self, case: str | None = None) -> np.ndarray:
        """The powertrain's rotation (3, 3) at the operating point."""
        ...

    def solution(self, case: str | None = None) -> np.ndarray:
        """The SI unknowns (n,) at the operating point."""
        ...


def operating_modes(system: OperatingPoints, points: Sequence[str | None], *, dynamic: bool = True) -> list[Modes]:
    """The modes of a ``SolvedSystem`` at each operating point of ``points`` (None or
    'static': the dead weight; else a solved case's name), with its tangent stiffness
    (``dynamic``: scaled by the mounts' dynamic factors) and its mass matrix at that pose.
    ModelError naming powertrain.inertia when the model has none."""
    points = list(points)
    M = np.array([system.mass_matrix(p) for p in points])
    K = system.tangent_stiffnesses(points, dynamic=dynamic)
    crank = system.model.powertrain.crank_axis
    names = ["static" if p is None else p for p in points]
    if crank is not None:  # the crank axis turns with the powertrain (exact kinematics)
        crank = np.array([system.operating_pose(p) @ crank for p in points]).reshape(len(points), 3)
    return modes(names, K, M, crank)


# -- struts with a mass ---------------------------------------------------------------------

@dataclass(frozen=True)
class StrutModes:
    """The struts' own modes at an operating point when the struts have a mass.

    Attributes:
        name: the operating point ('static' or the load case's name).
        strut_mass_kg: the mass of each strut, kg.
        frequencies_Hz: the modes that are not the powertrain's six, ascending, Hz (a strut
            roll that nothing holds shows as a frequency near 0).
        strut_share_percent: per powertrain mode (ascending), the share of its kinetic energy
            in the struts, % (the powertrain's KED entries of that mode sum to 100 minus it).
    """

    name: str
    strut_mass_kg: float
    frequencies_Hz: tuple[float, ...]
    strut_share_percent: tuple[float, ...]


def strut_mass_matrix(system: OperatingPoints, point: str | None, strut_mass: float) -> np.ndarray:
    """M (n, n), SI, of a ``SolvedSystem`` at ``point`` (None or 'static', or a case name)
    with every strut the file leaves massless a rod of ``strut_mass`` kg
    (``model.strut_inertia``, about its centre, the strut's reference point), turned with the
    strut at that point in exact kinematics; the other blocks as ``mass_matrix``.  Without
    strut bodies (the simplified model) it is ``mass_matrix``."""
    return system.mass_matrix(point, strut_mass)


def massive_dofs(M: np.ndarray) -> np.ndarray:
    """(n,) True for the unknowns with a mass or an inertia (a non-zero diagonal of M, (n, n)
    or (B, n, n): the first point's; every point has the same bodies)."""
    M = np.asarray(M, dtype=float)
    return np.diagonal(M.reshape(-1, *M.shape[-2:])[0]) > 0


def condense_dofs(K: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Static condensation of every unknown not in ``keep`` (indices): K (B, n, n) ->
    (B, k, k), K_kk - K_kd K_dd^+ K_dk (pseudo-inverse: a free strut roll carries nothing)."""
    K = np.asarray(K, dtype=float)
    drop = np.setdiff1d(np.arange(K.shape[-1]), keep)
    Kkk = K[..., keep[:, None], keep]
    if not drop.size:
        return Kkk.copy()
    Kkd, Kdk, Kdd = K[..., keep[:, None], drop], K[..., drop[:, None], keep], K[..., drop[:, None], drop]
    return Kkk - Kkd @ np.linalg.pinv(Kdd, rcond=tol.STRUT_PINV_RCOND) @ Kdk


@dataclass(frozen=True)
class BodyModes:
    """Every mode of the bodies with a mass at one operating point (the powertrain, a
    subframe, the struts with a mass; massless struts condensed), and where each lives.

    Attributes:
        name: the operating point ('static' or the load case's name).
        bodies: the bodies' names in the order of the unknowns (massless ones included: they
            take no kinetic energy).
        frequencies_Hz: every mode, ascending, Hz (6 per massive body).
        body: per mode, the body with the largest share of its kinetic energy (the body it
            lives on).
        body_share_percent: (nbodies, nmodes) each body's share of each mode's kinetic
            energy, % (columns sum to 100).
        ked_percent: (6 nbodies, nmodes) the KED per coordinate (x y z rx ry rz of each body
            in turn, at its reference point), % (columns sum to 100).
        powertrain_modes: indices (into the modes) of the six reported as the powertrain's.
    """

    name: str
    bodies: tuple[str, ...]
    frequencies_Hz: tuple[float, ...]
    body: tuple[str, ...]
    body_share_percent: np.ndarray
    ked_percent: np.ndarray
    powertrain_modes: tuple[int, ...]


def modes_with_bodies(names: list[str], K: np.ndarray, M: np.ndarray, crank_axis: np.ndarray | None = None,
                      bodies: Sequence[str] | None = None) -> tuple[list[Modes], list[BodyModes]]:
    """The modes of B operating points with every body that has a mass: the unknowns without
    mass condensed statically (``condense_dofs``), then K phi = w^2 M phi on the rest (K (B,
    n, n), M (B, n, n), SI).  The six modes with the largest share of kinetic energy in the
    powertrain are its modes (reported as ``modes`` reports them: shapes at the CG, KED of the
    powertrain's coordinates as a share of the mode's whole kinetic energy, the TRA from the
    powertrain's part of the shapes and the condensed stiffness); every mode is in the
    ``BodyModes`` (``bodies``: the names of the 6-blocks, default 'body<j>')."""
    K = np.asarray(K, dtype=float)
    M = np.broadcast_to(np.asarray(M, dtype=float), K.shape)
    n = K.shape[-1]
    keep = np.flatnonzero(massive_dofs(M))
    Kk, Mk = condense_dofs(K, keep), M[..., keep[:, None], keep]
    lam, vec, imag = eigen(Kk, Mk)
    full = np.zeros(K.shape[:-2] + (n, len(keep)))
    full[..., keep, :] = vec  # the massless unknowns take no kinetic energy
    Mvec = M @ full
    total = np.einsum("bij,bij->bj", full, Mvec)
    energy = full * Mvec / total[:, None, :]  # (B, n, m) per coordinate, fraction
    per_body = energy.reshape(len(names), n // NP, NP, -1).sum(axis=2)  # (B, nb, m)
    pt_share = per_body[:, 0]
    sel = np.sort(np.argsort(-pt_share, axis=-1, kind="stable")[:, :NP], axis=-1)  # (B, 6)
    phi = np.take_along_axis(full, sel[:, None, :], -1)  # (B, n, 6)
    E = 100.0 * np.take_along_axis(energy, sel[:, None, :], -1)[:, :NP]
    f = frequencies_hz(np.take_along_axis(lam, sel, -1))
    Kc, Mc, phi_pt = condense(K), M[:, :NP, :NP], phi[:, :NP]
    shapes = shapes_field_units(phi_pt)
    stable = is_stable(Kc)
    dom = np.argmax(E, axis=-2)
    decoupling = np.take_along_axis(E, dom[:, None, :], -2)[:, 0]
    tras: list[TorqueRollAxis | None] = [None] * len(names)
    if crank_axis is not None:
        cranks = np.broadcast_to(np.asarray(crank_axis, dtype=float), (len(names), 3))
        tras = list(_torque_roll_axes(Kc, Mc, phi_pt, cranks))
    labels = tuple(bodies) if bodies is not None else tuple(f"body{j}" for j in range(n // NP))
    pts, every = [], []
    for b, name in enumerate(names):
        pts.append(Modes(name, bool(stable[b]), tuple(f[b].tolist()), shapes[b], E[b],
                         tuple(COORDINATES[i] for i in dom[b]), tuple(decoupling[b].tolist()), tras[b],
                         float(imag[b])))
        every.append(BodyModes(name, labels, tuple(frequencies_hz(lam[b]).tolist()),
                               tuple(labels[i] for i in np.argmax(per_body[b], axis=0)), 100.0 * per_body[b],
                               100.0 * energy[b], tuple(int(i) for i in sel[b])))
    return pts, every


def operating_body_modes(system: OperatingPoints, points: Sequence[str | None], *, dynamic: bool = True,
                         strut_mass: float | None = None) -> list[BodyModes]:
    """Every mode of the bodies with a mass of a ``SolvedSystem`` at each operating point
    (``modes_with_bodies``; ``strut_mass``: kg for the struts the file leaves massless)."""
    points = list(points)
    M = np.array([system.mass_matrix(p, strut_mass) for p in points])
    K = system.tangent_stiffnesses(points, dynamic=dynamic)
    names = ["static" if p is None else p for p in points]
    return modes_with_bodies(names, K, M, None, system.assembly.bodies)[1]


def massless_strut_mass_matrix(system: OperatingPoints, point: str | None) -> np.ndarray:
    """``mass_matrix`` of a ``SolvedSystem`` at ``point`` with every strut massless (the
    paper's struts), whatever mass the file gives them."""
    model = system.model
    light = replace(model, struts=tuple(replace(s, mass=None, inertia=None) for s in model.struts))
    rotations = None if system.options.kinematics != "exact" else system.solution(point).reshape(-1, 6)[:, 3:]
    return mass_matrix(light, system.assembly.strut, rotations)


MASSLESS_STRUT_LIMIT = 0.05  #: the massless struts' answer is said to differ beyond this relative difference


def massless_strut_difference(system: OperatingPoints, points: Sequence[str | None], *,
                              dynamic: bool = True) -> list[str]:
    """Where the file gives a strut a mass: one line per operating point whose six powertrain
    frequencies with the struts massless (condensed, the paper's struts) differ from those
    with their mass by more than MASSLESS_STRUT_LIMIT (relative), naming the mode; [] when
    no strut has a mass or none differs so much."""
    model = system.model
    if not any(s.mass is not None for s in model.struts) or system.assembly.strut != "generic":
        return []
    points = list(points)
    K = system.tangent_stiffnesses(points, dynamic=dynamic)
    names = ["static" if p is None else p for p in points]
    heavy = modes(names, K, np.array([system.mass_matrix(p) for p in points]))
    bare = modes(names, K, np.array([massless_strut_mass_matrix(system, p) for p in points]))
    out = []
    for h, b in zip(heavy, bare):
        rel = [abs(x - y) / abs(x) if x else 0.0 for x, y in zip(h.frequencies_Hz, b.frequencies_Hz)]
        j = int(np.argmax(rel))
        if rel[j] > MASSLESS_STRUT_LIMIT:
            out.append(f"{h.name}: with the struts massless (the paper's model) mode {j + 1} would be at "
                       f"{b.frequencies_Hz[j]:.3f} Hz instead of {h.frequencies_Hz[j]:.3f} Hz ({100 * rel[j]:.1f} % off, "
                       f"beyond {100 * MASSLESS_STRUT_LIMIT:g} %): the struts' mass matters here")
    return out


def modes_with_struts(names: list[str], K: np.ndarray, M: np.ndarray, strut_mass: float,
                      crank_axis: np.ndarray | None = None) -> tuple[list[Modes], list[StrutModes]]:
    """The modes of B operating points with massive struts: ``modes_with_bodies`` (K (B, n,
    n) tangent stiffnesses, M (B, n, n) with the struts' mass, SI); the modes that are not the
    powertrain's six are the struts' own (and a subframe's), with the share of every
    powertrain mode's kinetic energy outside the powertrain."""
    pts, every = modes_with_bodies(names, K, M, crank_axis)
    struts = []
    for name, e in zip(names, every):
        sel = list(e.powertrain_modes)
        rest = [i for i in range(len(e.frequencies_Hz)) if i not in sel]
        struts.append(StrutModes(name, float(strut_mass), tuple(e.frequencies_Hz[i] for i in rest),
                                 tuple(float(100.0 - e.body_share_percent[0, i]) for i in sel)))
    return pts, struts


def operating_modes_with_struts(system: OperatingPoints, points: Sequence[str | None], strut_mass: float, *,
                                dynamic: bool = True) -> tuple[list[Modes], list[StrutModes]]:
    """``operating_modes`` with every strut the file leaves massless a rod of ``strut_mass`` kg
    (``strut_mass_matrix``, ``modes_with_struts``): the powertrain's six modes and the others
    (the struts' own, a subframe's), per point."""
    points = list(points)
    M = np.array([strut_mass_matrix(system, p, strut_mass) for p in points])
    K = system.tangent_stiffnesses(points, dynamic=dynamic)
    crank = system.model.powertrain.crank_axis
    names = ["static" if p is None else p for p in points]
    if crank is not None:
        crank = np.array([system.operating_pose(p) @ crank for p in points]).reshape(len(points), 3)
    return modes_with_struts(names, K, M, strut_mass, crank)


def has_dynamic_factor(system: OperatingPoints) -> bool:
    """Whether some connection of ``system`` (a ``SolvedSystem``) has a dynamic_factor other
    than 1 (its modes then differ with and without it)."""
    return any(f != 1.0 for six in system.dynamic_factors.values() for f in six)
