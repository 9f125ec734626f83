"""The frequency response of the powertrain on its mounts about an operating point
(docs/vibration.md).

Linearisation (``linearise``).  At an operating point (the dead weight's equilibrium, or a
load case's) the solved system gives K_T, the tangent stiffness (``SolvedSystem.
tangent_stiffness``; the mounts' ``dynamic_factor`` on the slopes unless ``dynamic`` is
False), and M, the mass matrix (the powertrain's; the struts are massless).  Per connection c
the deflection Jacobian D_c (6 x n: u v w translational, then rotational; e = D_c x) is, in
paper kinematics, the assembly's B (the deflections are linear in x) and in exact kinematics
the central difference of the deflections at the operating pose, in the coordinates of the
tangent stiffness (small rotations about the current pose).  With the mount damping

    C = sum_c D_c^T diag(c_c) D_c                  viscous, N s/m and N m s/rad
    H = sum_c D_c^T diag(eta_c k_c) D_c            structural: k_c the slopes at the operating
                                                   point (dynamic factor included)
    Z(w) = K_T + i H + i w C - w^2 M

a harmonic load Re(F e^{i w t}) at the CG (force N and moment N m, PCS axes) moves the system
by Re(X e^{i w t}) with Z(w) X = F (``solve``).  The struts' unknowns are kept; their block
has no mass and is condensed exactly at each frequency,

    Z_c = Z_pp - Z_ps Z_ss^-1 Z_sp,   X_p = Z_c^-1 F_p,   X_s = -Z_ss^-1 Z_sp X_p

(a pseudo-inverse where a strut roll has neither stiffness nor damping, set III), batched over
the frequencies (one ``np.linalg.solve`` of (nf, 6, 6) systems).  Given a strut mass
(``linearise(..., strut_mass=)``, to compare with MuJoCo, whose struts have one) the struts'
block is Z_ss = K_ss + i H_ss + i w C_ss - w^2 M_ss and the same condensation applies.

Transmitted forces.  Per connection, the force and moment it puts on what it is fixed to
(the body, or for a strut's mount 1 the strut), PCS axes, as amplitudes: the linearised
spring reaction G_c X (the kinematics' own reaction differentiated: paper A^T diag(k) B_c,
exact by central differences, the turn of a preloaded strut's frame included) plus the
damping S_c diag(i w c + i eta k) D_c X, S_c the LCS-to-PCS rotation of that side.

Damping (``mount_damping``).  Per mount and direction group (translational, rotational): the
loss factor where the model gives one (structural), otherwise the viscous damping the model
gives, otherwise the default the MJCF writes (``model.default_damping``: the same values).

Frequency-dependent directions (``VariableSpring``).  A mount direction with a dynamic
stiffness table, a hydraulic element or a Maxwell series (``pms_analytic.model.dynamic``)
has the complex stiffness K*(w) of its law instead of slope x dynamic_factor (1 + i eta) or
+ i w c: with d the direction's row of D_c and k the slope K_T holds for it,

    Z(w) = K_T + i H + i w C - w^2 M + sum_v (K*_v(w) - k_v) d_v^T d_v

(H and C leave that direction out), and its transmitted force is the spring's G X plus
S_c e_j (T_v(w) - k_v) d_v X, with T_v the law's force on the body per unit deflection
(``law.transfer``: K* itself for a table or a Maxwell series; for a hydraulic mount the
ground side of the fluid path, which lacks the fluid's inertia force).  A hydraulic or Maxwell law adds to the static tangent (the
curve's slope at the operating point without the dynamic factor); a table is the whole
mount.  Only with ``dynamic`` (``--no-dynamic``: the static tangent alone everywhere).

A mount direction in series with its attachment (``body_side``, ``SeriesSpring``) is one of
these directions whatever its law: K(w) = 1/(1/K_m*(w) + 1/K_b), the mount's complex
stiffness (tangent x dynamic_factor with its damping, or its own law) in series with the
attachment's tangent, always (``--no-dynamic`` and ``--constant-factor`` only change K_m*).

Base excitation (``base_response``): the body moves by u_c at the ground-side point of each
connection fixed to it; the deflection is e_c = D_c x - S_c^T u_c, so Z(w) X = sum_c D_c^T
V_c(w) S_c^T u_c and the force into the body gains -S_c T_c(w) S_c^T u_c (V, T per direction:
``direction_stiffness``).

Everything here is SI; the command line converts at its edge.
"""

from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Collection, Sequence

import numpy as np

from pms_analytic.statics.analysis import STATIC, SolvedSystem
from pms_analytic.model.curves import Series
from pms_analytic.model.dynamic import DIRECTIONS, DynamicLaw, DynamicValue
from pms_analytic.model.results import MountStates
from pms_analytic.model.model import GROUND, STRUT_MASS_FRACTION, ModelError, damping_reference, default_damping
from pms_analytic.linear.modes import NP, strut_mass_matrix
from pms_analytic.model.rotations import expmap, virtual_rotation_columns
from pms_analytic.model.tolerances import FD_STEP, STRUT_PINV_RCOND
from pms_analytic.statics.paper import Kinematics

VISCOUS_GIVEN = "viscous (given)"
VISCOUS_DEFAULT = "viscous (default)"
STRUCTURAL = "structural (loss factor)"


@dataclass(frozen=True)
class MountDamping:
    """How one connection is damped in the frequency domain.

    Attributes:
        name: the connection's name.
        viscous: (6,) c along u v w, N s/m, and about u v w, N m s/rad (0 in a structural group).
        loss_factor: (6,) eta (dimensionless; 0 in a viscous group).
        kinds: (translational, rotational), each VISCOUS_GIVEN, VISCOUS_DEFAULT or STRUCTURAL.
        frequency_dependent: (6,) per direction the kind of its frequency-dependent law
            ('table', 'hydraulic', 'maxwell': its damping is in K*(w), viscous and loss factor
            0 there) or '' (none, or not applied).
    """

    name: str
    viscous: np.ndarray
    loss_factor: np.ndarray
    kinds: tuple[str, str]
    frequency_dependent: tuple[str, ...] = ("",) * 6


@dataclass(frozen=True)
class VariableSpring:
    """One mount direction whose stiffness depends on frequency (see the module docstring).

    Attributes:
        connection: index of the connection.
        direction: 0-5 (u v w translational, u v w rotational).
        name: the connection's name.
        law: the law (``pms_analytic.model.dynamic``), or a ``SeriesSpring``.
        tangent: the curve's slope at the operating point (no dynamic factor), N/m or N m/rad.
        in_K: the slope the tangent stiffness K holds for this direction (dynamic factor
            included), N/m or N m/rad.
    """

    connection: int
    direction: int
    name: str
    law: DynamicLaw | SeriesSpring
    tangent: float
    in_K: float

    @property
    def label(self) -> str:
        """'engine w', 'engine rw'."""
        return f"{self.name} {DIRECTIONS[self.direction]}"

    def value(self, omega: np.ndarray) -> DynamicValue:
        """K*(w) of the law at ``omega`` (rad/s), with its extrapolation flags."""
        return self.law.value(omega, self.tangent)


SERIES = "series"  #: the kind of a mount direction in series with its attachment


@dataclass(frozen=True)
class SeriesSpring:
    """One mount direction in series with its attachment (``body_side``) in the frequency
    domain: K(w) = 1 / (1/K_m*(w) + 1/K_b), the mount's complex stiffness K_m* in series
    with the attachment's tangent K_b (undamped: a bracket).  K_m* is the mount's own law
    where it has one (a table, hydraulic, Maxwell: ``inner``), else its tangent times the
    dynamic factor with its damping, k_m s (1 + i eta) + i w c.  With a hydraulic mount the
    force on the powertrain's side (V) and on the body's (T, without the fluid's inertia)
    differ; the massless node between mount and attachment carries T = K_b e_b, so the pair
    has the stiffness V K_b / (K_b + T) on the powertrain's side (``value``) and
    T K_b / (K_b + T) on the body's (``transfer``); for every other law V = T and both are the
    series formula.

    Attributes:
        mount_tangent: k_m, the mount curve's slope at its own operating deflection (no
            dynamic factor), N/m or N m/rad.
        body_tangent: K_b, the attachment's slope at its operating deflection.
        factor: s, the dynamic factor on k_m (1 when not applied).
        loss_factor: eta of the mount direction (structural damping; 0 if viscous).
        viscous: c of the mount direction, N s/m or N m s/rad (0 if structural).
        inner: the mount's own frequency-dependent law of that direction, or None.
    """

    mount_tangent: float
    body_tangent: float
    factor: float = 1.0
    loss_factor: float = 0.0
    viscous: float = 0.0
    inner: DynamicLaw | None = None
    kind: str = SERIES

    def _mount(self, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w = np.asarray(omega, dtype=float).reshape(-1)
        if self.inner is not None:
            v = self.inner.value(w, self.mount_tangent)
            return v.stiffness, self.inner.transfer(w, self.mount_tangent), v.extrapolated
        k = self.factor * self.mount_tangent * (1.0 + 1j * self.loss_factor) + 1j * w * self.viscous
        return k, k, np.zeros(w.shape, dtype=bool)

    def value(self, omega: np.ndarray, tangent: float = 0.0) -> DynamicValue:
        """K(w) on the powertrain's side at ``omega`` (rad/s) (``tangent`` is not used)."""
        V, T, ext = self._mount(omega)
        kb = self.body_tangent
        return DynamicValue(V * kb / (kb + T), ext)

    def transfer(self, omega: np.ndarray, tangent: float = 0.0) -> np.ndarray:
        """The force on the body per unit total deflection: T K_b / (K_b + T)."""
        _, T, _ = self._mount(omega)
        kb = self.body_tangent
        return T * kb / (kb + T)

    def describe(self) -> str:
        """The pair in words."""
        inner = f"{self.inner.kind} law" if self.inner is not None else "tangent x dynamic_factor with its damping"
        return (f"the mount ({inner}; static tangent {self.mount_tangent:.6g} SI) in series with its attachment "
                f"(tangent {self.body_tangent:.6g} SI): 1/(1/K_m* + 1/K_b)")


@dataclass(frozen=True)
class Linearisation:
    """The linear dynamics about one operating point (SI; unknowns as the solved system's).

    Attributes:
        point: 'static' or the load case's name.
        names: the connection names.
        K: (n, n) tangent stiffness, N/m, N/rad, N m/m, N m/rad.
        M: (n, n) mass matrix, kg, kg m^2 (struts massless: zero blocks; or the struts'
            mass when ``strut_mass`` was given).
        C: (n, n) viscous damping matrix, N s/m, N m s/rad.
        H: (n, n) structural damping matrix (the imaginary part of the stiffness), N/m, ...
        D: (nc, 6, n) deflection Jacobians (m or rad per unit of x).
        G: (nc, 6, n) transmitted spring force (N) and moment (N m), PCS, per unit of x.
        S: (nc, 3, 3) LCS-to-PCS rotation of the side each connection is fixed to.
        slopes: (nc, 6) spring slopes at the operating point (dynamic factor included).
        damping: per connection, its damping.
        dynamic: True when the dynamic factors are in K, G and the slopes.
        free_roll: True when a strut roll has no stiffness (pseudo-inverse of the struts' block).
        strut_mass: kg per strut body, or None for massless struts (the analytic model).
        variable: the frequency-dependent mount directions (empty: none, or not applied),
            and the mount directions in series with an attachment (``SeriesSpring``).
        on_ground: (nc,) per connection: fixed to the body (ground) on its side B.
    """

    point: str
    names: tuple[str, ...]
    K: np.ndarray
    M: np.ndarray
    C: np.ndarray
    H: np.ndarray
    D: np.ndarray
    G: np.ndarray
    S: np.ndarray
    slopes: np.ndarray
    damping: tuple[MountDamping, ...]
    dynamic: bool
    free_roll: bool
    strut_mass: float | None = None
    variable: tuple[VariableSpring, ...] = ()
    on_ground: tuple[bool, ...] = ()

    @property
    def n(self) -> int:
        """Number of unknowns (6 per body)."""
        return self.K.shape[0]


@dataclass(frozen=True)
class Response:
    """The steady harmonic response at each frequency (complex amplitudes: a quantity is
    Re(A e^{i w t}); SI).

    Attributes:
        frequencies_Hz: (nf,) Hz.
        load: (nf, 6) the load at the CG, force N and moment N m, PCS.
        x: (nf, n) the unknowns (m, rad).
        transmitted: (nf, nc, 6) per connection the force (N) and moment (N m) on the side it
            is fixed to, PCS, damping included.
    """

    frequencies_Hz: np.ndarray
    load: np.ndarray
    x: np.ndarray
    transmitted: np.ndarray

    @property
    def cg_translation(self) -> np.ndarray:
        """(nf, 3) CG translation, m."""
        return self.x[:, :3]

    @property
    def cg_rotation(self) -> np.ndarray:
        """(nf, 3) powertrain rotation (small, about the operating pose), rad."""
        return self.x[:, 3:6]


def mount_damping(system: SolvedSystem) -> tuple[MountDamping, ...]:
    """The damping of every connection of ``system`` (see the module docstring); the default
    viscous damping with the strut mass of the options (``Options.strut_mass``, else
    STRUT_MASS_FRACTION of the powertrain's), as the MJCF writes it.  ModelError naming
    powertrain.inertia when the model has none."""
    model = system.model
    inertia = model.powertrain.inertia
    if inertia is None:
        raise ModelError(f"{model.source or model.name}: powertrain.inertia: not given; the frequency response "
                         "needs it")
    strut_mass = system.options.strut_mass or STRUT_MASS_FRACTION * model.powertrain.mass
    out = []
    for conn in system.assembly.conns:
        ct, cr = default_damping(conn, *damping_reference(model, conn, inertia, strut_mass, system.assembly.strut))
        mt = conn.mount
        viscous, eta, kinds = [], [], []
        for c, loss, given in ((ct, mt.loss_factor_translational, mt.damping_translational),
                               (cr, mt.loss_factor_rotational, mt.damping_rotational)):
            if loss is not None:
                viscous += [0.0] * 3
                eta += list(loss)
                kinds.append(STRUCTURAL)
            else:
                viscous += list(c)
                eta += [0.0] * 3
                kinds.append(VISCOUS_GIVEN if given is not None else VISCOUS_DEFAULT)
        out.append(MountDamping(conn.name, np.array(viscous), np.array(eta), (kinds[0], kinds[1])))
    return tuple(out)


def variable_springs(system: SolvedSystem, slopes: np.ndarray, dynamic: bool,
                     kinds: Collection[str] | None = None) -> tuple[VariableSpring, ...]:
    """The frequency-dependent directions of ``system``'s connections, with the slopes
    ``slopes`` (nc, 6) that the tangent stiffness holds for them (dynamic factors included
    when ``dynamic``); ``kinds``: only the laws of those kinds ('table', 'hydraulic',
    'maxwell'; None: every law)."""
    out = []
    for c, conn in enumerate(system.assembly.conns):
        for j, law in enumerate(conn.mount.frequency_dependent):
            if law is None or (kinds is not None and law.kind not in kinds):
                continue
            factor = conn.mount.dynamic_factor[j] if dynamic else 1.0
            k = float(slopes[c, j])
            out.append(VariableSpring(c, j, conn.name, law, k / factor, k))
    return tuple(out)


def series_springs(system: SolvedSystem, states: MountStates, slopes: np.ndarray, damping: Sequence[MountDamping],
                   frequency_dependent: bool, dynamic: bool,
                   kinds: Collection[str] | None = None) -> tuple[VariableSpring, ...]:
    """The mount directions of ``system`` in series with an attachment, as ``SeriesSpring``
    laws at the operating point whose (total) mount states are ``states``: the split of
    each direction's deflection there gives the mount's and the attachment's tangents; the
    mount's dynamic factor (with ``dynamic``), its damping (``damping``) and its own
    frequency-dependent law (with ``frequency_dependent``; ``kinds``: only the laws of those
    kinds, as ``variable_springs``) go with the mount.  ``slopes`` (nc, 6): what the tangent
    stiffness holds for each direction."""
    asm = system.assembly
    nc = len(asm.conns)
    e = np.concatenate([states.deflection, states.rotation], axis=1)
    out = []
    for c, conn in enumerate(asm.conns):
        for j in range(6):
            law = asm.springs.curves[3 * c + j if j < 3 else 3 * nc + 3 * c + j - 3]
            if not isinstance(law, Series):
                continue
            em = law.split(float(e[c, j]))[0]
            inner = conn.mount.frequency_dependent[j] if frequency_dependent else None
            if inner is not None and kinds is not None and inner.kind not in kinds:
                inner = None
            spring = SeriesSpring(law.mount.tangent(em), law.body.tangent(float(e[c, j]) - em),
                                  conn.mount.dynamic_factor[j] if dynamic else 1.0,
                                  float(damping[c].loss_factor[j]), float(damping[c].viscous[j]), inner)
            out.append(VariableSpring(c, j, conn.name, spring, float(slopes[c, j]), float(slopes[c, j])))
    return tuple(out)


def linearise(system: SolvedSystem, point: str | None = None, *, dynamic: bool = True,
              strut_mass: float | None = None,
              frequency_dependent: bool | Collection[str] = True) -> Linearisation:
    """The linear dynamics of ``system`` about ``point`` (None or 'static': the dead weight's
    equilibrium; else a solved load case's), see the module docstring.  ``dynamic``: the
    mounts' dynamic factors on the slopes (as ``pms modes``) and, with
    ``frequency_dependent``, the mounts' frequency-dependent laws (tables, hydraulic, Maxwell)
    in their directions (or, a collection of kinds such as ``('hydraulic', 'maxwell')``: the laws
    of those kinds only, the others as tangent x dynamic_factor).  ``strut_mass``: None for the analytic model's massless struts; kg to
    give every strut body a mass (a rod, ``modes.strut_mass_matrix``), as MuJoCo's struts
    have, for comparing with MuJoCo.  ModelError when the model has no inertia."""
    name = STATIC if point is None else point
    damping = mount_damping(system)
    M = system.mass_matrix(point) if strut_mass is None else strut_mass_matrix(system, point, strut_mass)
    K = system.tangent_stiffness(point, dynamic=dynamic)
    kin, X = system.operating_kinematics([point], dynamic=dynamic)
    x = X[0]
    asm = system.assembly
    nc, n = len(asm.conns), asm.n
    slopes = kin.slopes(X, np.array([0]))[0].reshape(2, nc, 3).transpose(1, 0, 2).reshape(nc, 6)
    AT = np.transpose(asm.A, (0, 2, 1))
    if system.options.kinematics == "paper":
        D = np.concatenate([asm.Bt, asm.Br], axis=1)  # (nc, 6, n): e = e0 + B x
        S = AT.copy()
        G = np.concatenate([AT @ (slopes[:, :3, None] * asm.Bt), AT @ (slopes[:, 3:, None] * asm.Br)], axis=1)
    else:
        D, G = _exact_maps(kin, x, nc, n)
        S = np.array([AT[c] if asm.body_b[c] == GROUND else expmap(x[6 * asm.body_b[c] + 3:6 * asm.body_b[c] + 6]) @ AT[c]
                      for c in range(nc)]).reshape(nc, 3, 3)
    applied = None if isinstance(frequency_dependent, bool) else frozenset(frequency_dependent)
    with_laws = dynamic and bool(frequency_dependent)
    variable = variable_springs(system, slopes, dynamic, applied) if with_laws else ()
    series = series_springs(system, kin.mounts(x), slopes, damping, with_laws, dynamic, applied)
    if series:
        taken = {(v.connection, v.direction) for v in series}
        variable = tuple(v for v in variable if (v.connection, v.direction) not in taken) + series
    if variable:
        kinds = [[""] * 6 for _ in range(nc)]
        for v in variable:
            kinds[v.connection][v.direction] = v.law.kind
        damping = tuple(d if not any(kinds[i]) else MountDamping(
            d.name, np.where([bool(k) for k in kinds[i]], 0.0, d.viscous),
            np.where([bool(k) for k in kinds[i]], 0.0, d.loss_factor), d.kinds, tuple(kinds[i]))
            for i, d in enumerate(damping))
    c = np.array([d.viscous for d in damping]).reshape(nc, 6)
    eta = np.array([d.loss_factor for d in damping]).reshape(nc, 6)
    C = np.einsum("cin,ci,cim->nm", D, c, D)
    H = np.einsum("cin,ci,cim->nm", D, eta * slopes, D)
    free = system.static_state.free_modes.shape[1] > 0
    factors = any(f != 1.0 for conn in asm.conns for f in conn.mount.dynamic_factor)
    return Linearisation(name, tuple(asm.names), K, M, C, H, D, G, S, slopes, damping, dynamic and factors, free,
                         strut_mass, variable, tuple(bool(b == GROUND) for b in asm.body_b))


def _exact_maps(kin: Kinematics, x: np.ndarray, nc: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Exact kinematics: (D, G) (nc, 6, n) by central differences of the deflections and of
    the force and moment on side B (-reaction on A) at x, mapped to small rotations about the
    current pose (the tangent stiffness's coordinates: d/dtheta T^-1)."""
    h = FD_STEP * np.maximum(1.0, np.abs(x))
    D = np.zeros((nc, 6, n))
    G = np.zeros((nc, 6, n))
    for j in range(n):
        sides = []
        for sign in (1.0, -1.0):
            xj = x.copy()
            xj[j] += sign * h[j]
            s = kin.mounts(xj)
            sides.append((np.concatenate([s.deflection, s.rotation], axis=1), -np.concatenate([s.force, s.moment], axis=1)))
        D[:, :, j] = (sides[0][0] - sides[1][0]) / (2 * h[j])
        G[:, :, j] = (sides[0][1] - sides[1][1]) / (2 * h[j])
    return virtual_rotation_columns(D, x), virtual_rotation_columns(G, x)


def dynamic_stiffness(lin: Linearisation, omega: np.ndarray) -> np.ndarray:
    """Z(w) = K + i H + i w C - w^2 M, (nf, n, n) complex, at the angular frequencies
    ``omega`` (nf,) rad/s."""
    w = np.asarray(omega, dtype=float).reshape(-1, 1, 1)
    Z = (lin.K + 1j * lin.H)[None] + 1j * w * lin.C[None] - (w * w) * lin.M[None]
    for v, excess in zip(lin.variable, variable_excess(lin, omega).T):
        d = lin.D[v.connection, v.direction]
        Z = Z + excess[:, None, None] * np.outer(d, d)[None]
    return Z


def variable_excess(lin: Linearisation, omega: np.ndarray) -> np.ndarray:
    """(nf, nv) K*_v(w) - k_v of every frequency-dependent direction (complex, N/m or
    N m/rad) at ``omega`` (rad/s): what Z(w) adds to the tangent stiffness there."""
    w = np.asarray(omega, dtype=float).reshape(-1)
    out = np.zeros((w.size, len(lin.variable)), dtype=complex)
    for i, v in enumerate(lin.variable):
        out[:, i] = v.value(w).stiffness - v.in_K
    return out


@dataclass(frozen=True)
class VariableSummary:
    """What the output says about one frequency-dependent mount direction.

    Attributes:
        mount: the connection's name.
        direction: 'u', 'v', 'w', 'ru', 'rv' or 'rw'.
        kind: 'table', 'hydraulic' or 'maxwell'.
        description: the law in words (a table's file and band, a hydraulic notch and peak).
        extrapolated_Hz: the frequencies of the run outside a table's band (its end values
            held there); empty for the closed-form laws.
    """

    mount: str
    direction: str
    kind: str
    description: str
    extrapolated_Hz: tuple[float, ...]


def variable_summary(lin: Linearisation, frequencies_hz: Sequence[float] | np.ndarray) -> list[VariableSummary]:
    """One ``VariableSummary`` per frequency-dependent direction of ``lin`` for a run at
    ``frequencies_hz``."""
    f = np.asarray(frequencies_hz, dtype=float).reshape(-1)
    flags = extrapolated(lin, f)
    return [VariableSummary(v.name, DIRECTIONS[v.direction], v.law.kind, v.law.describe(),
                            tuple(float(x) for x in f[flags[:, i]])) for i, v in enumerate(lin.variable)]


def extrapolated(lin: Linearisation, frequencies_hz: Sequence[float] | np.ndarray) -> np.ndarray:
    """(nf, nv) True where a frequency lies outside a frequency-dependent direction's table
    (its end values held there)."""
    w = 2.0 * np.pi * np.asarray(frequencies_hz, dtype=float).reshape(-1)
    out = np.zeros((w.size, len(lin.variable)), dtype=bool)
    for i, v in enumerate(lin.variable):
        out[:, i] = v.value(w).extrapolated
    return out


def solve(lin: Linearisation, frequencies_hz: Sequence[float] | np.ndarray, load: np.ndarray) -> Response:
    """The steady response to the harmonic load ``load`` at the CG: (6,) force N and moment
    N m (PCS; complex for phases), the same at every frequency, or (nf, 6) one per frequency,
    at ``frequencies_hz`` (nf,) >= 0 Hz.  Batched over the frequencies."""
    f = np.asarray(frequencies_hz, dtype=float).reshape(-1)
    F = np.broadcast_to(np.asarray(load, dtype=complex), (f.size, 6))
    w = 2.0 * np.pi * f
    full = np.zeros((f.size, lin.n), dtype=complex)
    full[:, :NP] = F
    X = solve_loads(lin, w, full)
    return Response(f, np.array(F), X, transmitted(lin, w, X))


def solve_loads(lin: Linearisation, omega: np.ndarray, load: np.ndarray) -> np.ndarray:
    """X (nf, n): Z(w) X = load, the generalised loads ``load`` (nf, n) on every unknown at
    ``omega`` (nf,) rad/s, the struts' block condensed exactly (see the module docstring;
    a strut row's load goes through the condensation: X_s = Z_ss^-1 (F_s - Z_sp X_p))."""
    w = np.asarray(omega, dtype=float).reshape(-1)
    F = np.asarray(load, dtype=complex).reshape(w.size, lin.n)
    Z = dynamic_stiffness(lin, w)
    if lin.n == NP:
        return np.linalg.solve(Z, F[..., None])[..., 0]
    X = np.zeros((w.size, lin.n), dtype=complex)
    Zpp, Zps, Zsp, Zss = Z[:, :NP, :NP], Z[:, :NP, NP:], Z[:, NP:, :NP], Z[:, NP:, NP:]
    Fs = F[:, NP:, None]
    if lin.free_roll:
        inv = np.linalg.pinv(Zss, rcond=STRUT_PINV_RCOND)
        Y, Ys = inv @ Zsp, inv @ Fs
    else:
        Y = np.linalg.solve(Zss, Zsp)
        Ys = np.linalg.solve(Zss, Fs) if np.any(Fs != 0) else np.zeros_like(Fs)
    Xp = np.linalg.solve(Zpp - Zps @ Y, F[:, :NP, None] - Zps @ Ys)
    X[:, :NP] = Xp[..., 0]
    X[:, NP:] = (Ys - Y @ Xp)[..., 0]
    return X


def direction_stiffness(lin: Linearisation, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(V, T), each (nf, nc, 6) complex: every connection direction's complex stiffness at
    ``omega`` (rad/s) as Z(w) holds it, slope (1 + i eta) + i w c or the frequency-dependent
    law's K*(w) (a series pair's 1/(1/K_m* + 1/K_b)): V on the supported side, T (the law's
    ``transfer``) on the side it is fixed to."""
    w = np.asarray(omega, dtype=float).reshape(-1, 1, 1)
    c = np.array([d.viscous for d in lin.damping]).reshape(len(lin.names), 6)
    eta = np.array([d.loss_factor for d in lin.damping]).reshape(len(lin.names), 6)
    V = np.broadcast_to(lin.slopes * (1.0 + 1j * eta), (w.shape[0], *lin.slopes.shape)) + 1j * w * c[None]
    T = V.copy()
    for v in lin.variable:
        V[:, v.connection, v.direction] = v.value(w.reshape(-1)).stiffness
        T[:, v.connection, v.direction] = v.law.transfer(w.reshape(-1), v.tangent)
    return V, T


def ground_attachments(lin: Linearisation) -> np.ndarray:
    """(nc,) True where a connection is fixed to the body (ground): where base motion enters."""
    return np.array([bool(g) for g in lin.on_ground], dtype=bool)


def base_response(lin: Linearisation, frequencies_hz: Sequence[float] | np.ndarray, ground: np.ndarray) -> Response:
    """The steady response to a harmonic motion of the body (ground) at the connections'
    ground-side points: ``ground`` (nf, nc, 3) complex displacement amplitudes, m, PCS (zero
    for a connection not fixed to the ground), at ``frequencies_hz`` (nf,).  A connection's
    deflection is e_c = D_c x - S_c^T u_c (translational rows), so the motion enters as the
    load sum_c D_c^T V_c(w) S_c^T u_c (V: its complex stiffness per direction,
    ``direction_stiffness``) and the force on the body gains -S_c T_c(w) S_c^T u_c.
    ``Response.load`` is zero (no load at the CG)."""
    f = np.asarray(frequencies_hz, dtype=float).reshape(-1)
    w = 2.0 * np.pi * f
    u = np.asarray(ground, dtype=complex).reshape(f.size, len(lin.names), 3)
    if np.any(u[:, ~ground_attachments(lin)] != 0):
        raise ValueError("base motion given at a connection that is not fixed to the body")
    V, T = direction_stiffness(lin, w)
    local = np.einsum("cji,fcj->fci", lin.S, u)  # S_c^T u_c: LCS (nf, nc, 3)
    load = np.einsum("cjn,fcj->fn", lin.D[:, :3], V[:, :, :3] * local)
    X = solve_loads(lin, w, load)
    out = transmitted(lin, w, X)
    out[:, :, :3] -= np.einsum("cij,fcj->fci", lin.S, T[:, :, :3] * local)
    return Response(f, np.zeros((f.size, 6), dtype=complex), X, out)


def transmitted(lin: Linearisation, omega: np.ndarray, X: np.ndarray) -> np.ndarray:
    """(nf, nc, 6) force (N) and moment (N m) of every connection on the side it is fixed to,
    PCS, at the responses X (nf, n) at ``omega`` (nf,) rad/s: G X + S diag(i w c + i eta k) D X,
    a frequency-dependent direction's force on the body (``law.transfer``) in place of its spring's."""
    e = np.einsum("cjn,fn->fcj", lin.D, X)  # deflection amplitudes (nf, nc, 6)
    c = np.array([d.viscous for d in lin.damping]).reshape(len(lin.names), 6)
    eta = np.array([d.loss_factor for d in lin.damping]).reshape(len(lin.names), 6)
    w = np.asarray(omega, dtype=float)[:, None, None]
    f_damp = 1j * (w * c[None] + (eta * lin.slopes)[None]) * e  # LCS
    for v in lin.variable:  # the force on the body: a hydraulic mount's ground side (``law.transfer``)
        excess = v.law.transfer(np.asarray(omega, dtype=float).reshape(-1), v.tangent) - v.in_K
        f_damp[:, v.connection, v.direction] += excess * e[:, v.connection, v.direction]
    out = np.einsum("cjn,fn->fcj", lin.G, X)
    out[:, :, :3] += np.einsum("cij,fcj->fci", lin.S, f_damp[:, :, :3])
    out[:, :, 3:] += np.einsum("cij,fcj->fci", lin.S, f_damp[:, :, 3:])
    return out


def frequency_response(system: SolvedSystem, frequencies_hz: Sequence[float] | np.ndarray, load: np.ndarray,
                       point: str | None = None, *, dynamic: bool = True,
                       frequency_dependent: bool = True) -> Response:
    """``solve(linearise(system, point, dynamic=dynamic, frequency_dependent=...), frequencies_hz, load)``."""
    return solve(linearise(system, point, dynamic=dynamic, frequency_dependent=frequency_dependent), frequencies_hz,
                 load)


def amplitude_phase(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(|A|, phase in deg) of complex amplitudes: the quantity is |A| cos(w t + phase)."""
    return np.abs(values), np.degrees(np.angle(values))
