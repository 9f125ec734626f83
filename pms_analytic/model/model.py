"""The model: a powertrain, its mounts and torque struts, and the load cases (SI inside).

These data classes are what every solver and the MuJoCo generator share.  They hold SI
values (m, rad, N, N m, kg, kg m^2); the reader (``pms_analytic.model.reader``) converts the
file's engineering units on the way in.  ``connections`` turns a model and the analysis
options (strut model, rotational set) into the list of spring connections that the
kinematics work on: the same list for the paper kinematics, the exact kinematics and MuJoCo.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from collections.abc import Sequence

import numpy as np

from pms_analytic.model.curves import ZERO, SpringLaw, in_series
from pms_analytic.model.dynamic import DynamicLaw
from pms_analytic.model.errors import ModelError  # noqa: F401  (re-exported: the error of every user mistake)
from pms_analytic.model.options import CHOICES
from pms_analytic.model.requirements import Requirement

STRUT_MODELS = CHOICES["strut"]  #: the strut models (defined in options)
ROTATIONAL_SETS = CHOICES["rotational"]  #: the rotational sets (defined in options)


GROUND = -1  #: body index of the vehicle body / cradle (fixed)
POWERTRAIN = 0  #: body index of the powertrain; strut j is body j + 1


@dataclass(frozen=True)
class Mount:
    """One elastic mount (six springs in its local frame).

    Attributes:
        name: the mount's name.
        position: elastic centre in VCS, m (3,).
        orientation: A, rows are the local axes u, v, w in PCS components (maps PCS to LCS).
        translational: curves along u, v, w (m -> N).
        rotational: curves about u, v, w (rad -> N m).
        damping_translational: viscous damping along u, v, w, N s/m (dynamics only; None:
            not given).
        damping_rotational: viscous damping about u, v, w, N m s/rad (None: not given).
        dynamic_factor: (u, v, w translational, u, v, w rotational) factors on the tangent
            stiffness for modes only (rubber is stiffer dynamically); the statics ignore it.
        loss_factor_translational: structural damping along u, v, w (dimensionless eta:
            stiffness k (1 + i eta) in the frequency domain, ``pms frf``); None: not given.
        loss_factor_rotational: the same about u, v, w (None: not given).
        frequency_dependent: per direction (u, v, w translational, u, v, w rotational) its
            frequency-dependent stiffness (``pms_analytic.model.dynamic``: a table, a
            hydraulic element or a Maxwell series) or None; where given it replaces the tangent
            x dynamic_factor and the damping of that direction in ``pms modes`` and ``pms frf``.
        body_side: per direction (u, v, w translational, u, v, w rotational) the attachment's
            own stiffness in series with the mount (a bracket, a rail; m -> N, rad -> N m),
            or None: a rigid body side (the default).
    """

    name: str
    position: np.ndarray
    orientation: np.ndarray
    translational: tuple[SpringLaw, ...]
    rotational: tuple[SpringLaw, ...]
    damping_translational: tuple[float, ...] | None = None
    damping_rotational: tuple[float, ...] | None = None
    dynamic_factor: tuple[float, ...] = (1.0,) * 6
    loss_factor_translational: tuple[float, ...] | None = None
    loss_factor_rotational: tuple[float, ...] | None = None
    frequency_dependent: tuple[DynamicLaw | None, ...] = (None,) * 6
    body_side: tuple[SpringLaw | None, ...] = (None,) * 6

    @property
    def laws(self) -> tuple[SpringLaw, ...]:
        """The six laws of the total deflections (u, v, w, then about u, v, w): each
        direction's own law in series with its attachment where it has one
        (``curves.in_series``), else its own law."""
        return tuple(in_series(law, body) for law, body in zip((*self.translational, *self.rotational), self.body_side))

    @property
    def has_body_side(self) -> bool:
        """True when some direction has an attachment stiffness in series."""
        return any(b is not None for b in self.body_side)

    def without_rotational(self) -> Mount:
        """The same mount with no rotational stiffness (and no frequency-dependent law or
        attachment about its axes)."""
        return replace(self, rotational=(ZERO, ZERO, ZERO),
                       frequency_dependent=tuple(self.frequency_dependent[:3]) + (None,) * 3,
                       body_side=tuple(self.body_side[:3]) + (None,) * 3)


@dataclass(frozen=True)
class Strut:
    """A torque strut: a massless link with mount 1 to the powertrain, mount 2 to the body.

    Attributes:
        name: the strut's name.
        mount1: the mount between strut and powertrain (at P1).
        mount2: the mount between strut and vehicle body (at P2).
        simplified: the single mount of the conventional model (docs/method.md section 6), or
            None when the file gives none.
    """

    name: str
    mount1: Mount
    mount2: Mount
    simplified: Mount | None

    @property
    def centre(self) -> np.ndarray:
        """Strut reference point (SCS origin): midpoint of P1 P2, VCS, m."""
        return 0.5 * (self.mount1.position + self.mount2.position)


@dataclass(frozen=True)
class Powertrain:
    """The rigid powertrain.

    Attributes:
        mass: kg.
        cg: centre of gravity at static equilibrium, VCS, m (the PCS origin).
        inertia: 3x3 inertia tensor about the CG in PCS axes, kg m^2, or None.
        inertia_assumed: True when the file marks the inertia as an assumed value.
        crank_axis: the crankshaft direction, unit vector in PCS axes, or None (then no
            torque roll axis is reported).
    """

    mass: float
    cg: np.ndarray
    inertia: np.ndarray | None = None
    inertia_assumed: bool = False
    crank_axis: np.ndarray | None = None


@dataclass(frozen=True)
class LoadCase:
    """A quasi-static load at the powertrain CG, PCS axes, in addition to the weight.

    Attributes:
        name: the case's name.
        force: N (3,).
        moment: N m (3,).
        description: free text from the file.
    """

    name: str
    force: np.ndarray
    moment: np.ndarray
    description: str = ""


@dataclass(frozen=True)
class Model:
    """A powertrain mounting system and its load cases.

    Attributes:
        name: model name.
        source: the file it was read from ('' for a model built in code).
        gravity: m/s^2, acting along -Z.
        powertrain: the powertrain.
        mounts: the ordinary mounts (powertrain to body).
        struts: the torque struts.
        load_cases: the load cases.
        requirements: the design requirements of the file's [requirements] table
            (``pms_analytic.model.requirements``); empty when it has none.
    """

    name: str
    source: str
    gravity: float
    powertrain: Powertrain
    mounts: tuple[Mount, ...]
    struts: tuple[Strut, ...] = ()
    load_cases: tuple[LoadCase, ...] = field(default=())
    requirements: tuple[Requirement, ...] = field(default=())

    def case(self, name: str) -> LoadCase:
        """The load case called ``name``; ModelError naming the known cases otherwise."""
        return find_case(self.load_cases, name, self.source or self.name)


def find_case(cases: Sequence[LoadCase], name: str, where: str) -> LoadCase:
    """The case called ``name`` among ``cases``; otherwise ModelError naming ``where`` (the
    file) and the known cases."""
    for c in cases:
        if c.name == name:
            return c
    known = ", ".join(c.name for c in cases) or "none"
    raise ModelError(f"{where}: no load case '{name}' (known: {known})")


@dataclass(frozen=True)
class Connection:
    """One spring connection as the kinematics see it: a mount joining a moving side A to a
    base side B (docs/method.md section 5, "exact" kinematics).

    Attributes:
        name: reported name ('engine', 'torque_strut/mount1', ...).
        body_a: index of side A (POWERTRAIN or a strut j + 1).
        body_b: index of side B (a strut, or GROUND).
        position: mount point in PCS, m (relative to the powertrain CG).
        mount: the mount data (curves already reduced to the rotational set).
        fixed_arm: True for the conventional (simplified) model: moments use the Table 2 arm.
    """

    name: str
    body_a: int
    body_b: int
    position: np.ndarray
    mount: Mount
    fixed_arm: bool = False


def connections(model: Model, strut: str = "generic", rotational: str = "all") -> list[Connection]:
    """The spring connections of ``model`` under the analysis options.

    Args:
        model: the system.
        strut: 'generic' (each strut a body with two mounts) or 'simplified' (the whole
            conventional model of docs/method.md section 6: each strut one mount fixed to the body,
            no rotational stiffness anywhere, fixed moment arms).
        rotational: for 'generic' only: 'all' (set I), 'strut-mount1' (set II: only each
            strut's mount 1 keeps its rotational stiffness) or 'none' (set III).
    """
    for key, value in (("strut", strut), ("rotational", rotational)):
        if value not in CHOICES[key]:
            raise ModelError(f"option {key}: must be one of {', '.join(CHOICES[key])}, got {value!r}")
    cg = model.powertrain.cg
    out: list[Connection] = []
    if strut == "simplified":
        for m in model.mounts:
            out.append(Connection(m.name, POWERTRAIN, GROUND, m.position - cg, m.without_rotational(), True))
        for s in model.struts:
            if s.simplified is None:
                raise ModelError(
                    f"{model.source or model.name}: strut '{s.name}': simplified: the strut model "
                    "'simplified' needs the strut's `simplified` table"
                )
            sm = s.simplified.without_rotational()
            out.append(Connection(s.name, POWERTRAIN, GROUND, sm.position - cg, sm, True))
        return out
    keep_ordinary = rotational == "all"
    for m in model.mounts:
        out.append(Connection(m.name, POWERTRAIN, GROUND, m.position - cg, m if keep_ordinary else m.without_rotational()))
    for j, s in enumerate(model.struts):
        m1 = s.mount1 if rotational in ("all", "strut-mount1") else s.mount1.without_rotational()
        m2 = s.mount2 if keep_ordinary else s.mount2.without_rotational()
        out.append(Connection(f"{s.name}/mount1", POWERTRAIN, j + 1, m1.position - cg, m1))
        out.append(Connection(f"{s.name}/mount2", j + 1, GROUND, m2.position - cg, m2))
    return out


def body_origins(model: Model, strut: str = "generic") -> np.ndarray:
    """Reference points of the moving bodies in PCS, m: row 0 the powertrain CG (the origin),
    row j + 1 strut j's centre (generic only; the simplified model has no strut body)."""
    rows = [np.zeros(3)]
    if strut == "generic":
        rows += [s.centre - model.powertrain.cg for s in model.struts]
    return np.array(rows)


def strut_inertia(mass: float, p1: np.ndarray, p2: np.ndarray) -> np.ndarray:
    """Inertia (3x3, kg m^2, the axes of p1 and p2) about its centre of a solid rod P1P2 of
    radius L/8 and mass ``mass`` (kg): the strut body's inertia, in MuJoCo and in the analytic
    modes with a strut mass.  A rod of zero length is taken as 0.1 m along x."""
    axis = np.asarray(p2, float) - np.asarray(p1, float)
    length = float(np.linalg.norm(axis)) or 0.1
    a = axis / length if np.linalg.norm(axis) > 0 else np.array([1.0, 0.0, 0.0])
    r = length / 8
    i_axial = 0.5 * mass * r * r
    i_trans = mass * (3 * r * r + length * length) / 12
    return i_trans * np.eye(3) + (i_axial - i_trans) * np.outer(a, a)


# -- the default mount damping (the MJCF writes it; pms frf uses the same values) -----------

STRUT_MASS_FRACTION = 1e-3  #: default strut mass as a fraction of the powertrain mass
DAMPING_RATIO = 0.05  #: default mount damping: this ratio for the lightest body alone on the spring


def default_damping(conn: Connection, m_ref: float, i_ref: float) -> tuple[list[float], list[float]]:
    """Mount damping (N s/m, N m s/rad): the model's values, or where not given
    c = 2 * DAMPING_RATIO * sqrt(k_origin * m_ref) translational and
    2 * DAMPING_RATIO * sqrt(k_origin * i_ref) rotational, with m_ref / i_ref the mass /
    smallest principal moment of inertia of the lightest moving body the mount joins (the
    powertrain for an ordinary mount, the strut body for a strut mount): a damping ratio of
    DAMPING_RATIO for that body alone on that spring."""
    mt = conn.mount
    ct = list(mt.damping_translational) if mt.damping_translational is not None else [
        2 * DAMPING_RATIO * float(np.sqrt(max(c.origin_slope, 0.0) * m_ref)) for c in mt.translational]
    cr = list(mt.damping_rotational) if mt.damping_rotational is not None else [
        2 * DAMPING_RATIO * float(np.sqrt(max(c.origin_slope, 0.0) * i_ref)) for c in mt.rotational]
    return ct, cr


def damping_reference(model: Model, conn: Connection, inertia: np.ndarray, strut_mass: float) -> tuple[float, float]:
    """(m_ref kg, i_ref kg m^2) for ``default_damping``: the lightest moving body of ``conn``
    (a strut body of ``strut_mass`` kg shaped as ``strut_inertia``, or the powertrain with
    the inertia ``inertia``, 3x3 kg m^2)."""
    bodies = [b for b in (conn.body_a, conn.body_b) if b != GROUND]
    if any(b > 0 for b in bodies):
        s = model.struts[max(bodies) - 1]
        i = strut_inertia(strut_mass, s.mount1.position, s.mount2.position)
        return strut_mass, float(np.linalg.eigvalsh(i).min())
    return model.powertrain.mass, float(np.linalg.eigvalsh(inertia).min())


def damping_rows(model: Model, conns: Sequence[Connection], inertia: np.ndarray, strut_mass: float) -> np.ndarray:
    """(nc, 6) mount damping (N s/m along u v w, N m s/rad about u v w) of ``conns``:
    ``default_damping`` with ``damping_reference`` (what the MJCF carries)."""
    rows = [np.concatenate(default_damping(c, *damping_reference(model, c, inertia, strut_mass))) for c in conns]
    return np.array(rows, dtype=float).reshape(len(conns), 6)


# -- the physical range of the inputs -------------------------------------------------------

@dataclass(frozen=True)
class Range:
    """The magnitudes a quantity of a model file may have, in the file's unit: at most
    ``largest``; a nonzero magnitude below ``smallest`` is refused too (0 itself only where
    the key allows it).  Far beyond any powertrain, and narrow enough that the squares and
    products the solvers form stay finite in double precision (docs/model-format.md,
    "Physical range").

    Attributes:
        unit: the file's unit ('' for a ratio).
        largest: the largest magnitude accepted.
        smallest: the smallest nonzero magnitude accepted (0: no lower bound).
    """

    unit: str
    largest: float
    smallest: float = 0.0

    def problem(self, value: float, zero_allowed: bool = True) -> str | None:
        """Why ``value`` lies outside the range (one phrase), or None when it is inside
        (``zero_allowed``: the phrase offers 0 as well)."""
        unit = f" {self.unit}" if self.unit else ""
        if abs(value) > self.largest:
            return f"must be at most {self.largest:g}{unit} in magnitude, got {value:g}"
        if value != 0 and abs(value) < self.smallest:
            return f"must be {'0 or ' if zero_allowed else ''}at least {self.smallest:g}{unit} in magnitude, got {value:g}"
        return None


#: the physical range of each quantity a model file (or a command line) gives
LIMITS: dict[str, Range] = {
    "mass": Range("kg", 1e6, 1e-3),
    "strut mass": Range("kg", 1e6, 1e-6),
    "inertia": Range("kg m^2", 1e6, 1e-9),  # components; the principal moments at least `smallest`
    "gravity": Range("m/s^2", 1e3, 1e-3),
    "length": Range("mm", 1e5),  # positions, tuning points, measured deflections
    "angle": Range("deg", 1e4),  # rotational tuning points and deflections, direction angles
    "force": Range("N", 1e9),  # loads, measured forces
    "moment": Range("N m", 1e9),
    "stiffness": Range("N/mm", 1e9, 1e-9),  # also every slope of a measured curve
    "rotational stiffness": Range("N m/deg", 1e9, 1e-9),
    "damping": Range("N s/mm", 1e9, 1e-12),
    "rotational damping": Range("N m s/deg", 1e9, 1e-12),
    "loss factor": Range("", 10.0, 1e-9),
    "dynamic factor": Range("", 1e3, 1e-3),
    "frequency": Range("Hz", 1e6, 1e-6),  # a dynamic stiffness table's frequencies
    "time constant": Range("s", 1e6, 1e-9),  # a Maxwell branch's tau
}
