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
from pms_analytic.model.rotations import expmap

STRUT_MODELS = CHOICES["strut"]  #: the strut models (defined in options)
ROTATIONAL_SETS = CHOICES["rotational"]  #: the rotational sets (defined in options)


GROUND = -1  #: body index of the vehicle body / cradle (fixed)
POWERTRAIN = 0  #: body index of the powertrain; strut j is body j + 1, then the [[body]] bodies
RESERVED_BODIES = ("powertrain", "ground")  #: names a [[body]] may not take (a mount's `between`)
DEFAULT_BETWEEN = ("powertrain", "ground")  #: what a mount joins when its file gives no `between`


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
        between: the names of the two bodies it joins, side A (whose motion relative to side
            B is the deflection) then side B (whose frame carries the LCS): 'powertrain',
            'ground' or a [[body]]'s name (ordinary mounts; a strut's mounts ignore it).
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
    between: tuple[str, str] = DEFAULT_BETWEEN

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
    """A torque strut: a link with mount 1 to the powertrain, mount 2 to the body.

    Attributes:
        name: the strut's name.
        mount1: the mount between strut and powertrain (at P1).
        mount2: the mount between strut and vehicle body (at P2).
        simplified: the single mount of the conventional model (docs/method.md section 6), or
            None when the file gives none.
        mass: kg, or None (massless: the paper's strut, condensed in the dynamics).
        inertia: 3x3 about its centre (the midpoint of P1 P2), PCS axes, kg m^2, or None (with
            a mass: the rod of ``strut_inertia``).
        between: the bodies mount1 and mount2 join besides the strut ('powertrain', 'ground'
            or a [[body]]'s name): by default the powertrain and the ground.
    """

    name: str
    mount1: Mount
    mount2: Mount
    simplified: Mount | None
    mass: float | None = None
    inertia: np.ndarray | None = None
    between: tuple[str, str] = DEFAULT_BETWEEN

    @property
    def inertia_tensor(self) -> np.ndarray | None:
        """The strut body's inertia about its centre (3x3, kg m^2): the given one, the rod of
        ``strut_inertia`` for a given mass without one, None when massless."""
        if self.mass is None:
            return None
        return self.inertia if self.inertia is not None else strut_inertia(self.mass, self.mount1.position,
                                                                          self.mount2.position)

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
class Body:
    """An intermediate rigid body (a subframe, an engine cradle): joined to the powertrain,
    the ground or other bodies only by the mounts that name it in their ``between``; its
    weight acts at its CG; no load case acts on it.

    Attributes:
        name: the body's name (not 'powertrain' or 'ground').
        mass: kg.
        cg: centre of gravity at static equilibrium, VCS, m (the body's reference point).
        inertia: 3x3 inertia tensor about its CG, PCS axes, kg m^2, or None (statics only).
        inertia_assumed: True when the file marks the inertia as an assumed value.
    """

    name: str
    mass: float
    cg: np.ndarray
    inertia: np.ndarray | None = None
    inertia_assumed: bool = False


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


def load_matrix(cases: Sequence[LoadCase]) -> np.ndarray:
    """(K, 6) the cases' loads, one row each: force (N) then moment (N m), PCS axes."""
    return np.array([np.concatenate([c.force, c.moment]) for c in cases], dtype=float).reshape(len(cases), 6)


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
        bodies: the intermediate rigid bodies ([[body]]: subframes), in the file's order.
    """

    name: str
    source: str
    gravity: float
    powertrain: Powertrain
    mounts: tuple[Mount, ...]
    struts: tuple[Strut, ...] = ()
    load_cases: tuple[LoadCase, ...] = field(default=())
    requirements: tuple[Requirement, ...] = field(default=())
    bodies: tuple[Body, ...] = field(default=())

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


def body_index(model: Model, strut: str = "generic") -> dict[str, int]:
    """Body index of every name a mount's ``between`` may give: 'powertrain' 0, 'ground'
    GROUND, and the [[body]] bodies after the strut bodies (generic: 1 + len(struts) + i;
    simplified, which has no strut body: 1 + i)."""
    first = 1 + (len(model.struts) if strut == "generic" else 0)
    out = {"powertrain": POWERTRAIN, "ground": GROUND}
    out.update({b.name: first + i for i, b in enumerate(model.bodies)})
    return out


def connections(model: Model, strut: str = "generic", rotational: str = "all") -> list[Connection]:
    """The spring connections of ``model`` under the analysis options.

    Args:
        model: the system.
        strut: 'generic' (each strut a body with two mounts) or 'simplified' (the whole
            conventional model of docs/method.md section 6: each strut one mount fixed to the body,
            no rotational stiffness anywhere, fixed moment arms).
        rotational: for 'generic' only: 'all' (set I), 'strut-mount1' (set II: only each
            strut's mount 1 keeps its rotational stiffness) or 'none' (set III).

    Each mount joins the two bodies of its ``between`` (``body_index``); a strut's mount1 its
    ``between[0]`` and the strut, mount2 the strut and its ``between[1]``.
    """
    for key, value in (("strut", strut), ("rotational", rotational)):
        if value not in CHOICES[key]:
            raise ModelError(f"option {key}: must be one of {', '.join(CHOICES[key])}, got {value!r}")
    cg = model.powertrain.cg
    index = body_index(model, strut)
    out: list[Connection] = []
    if strut == "simplified":
        for m in model.mounts:
            out.append(Connection(m.name, index[m.between[0]], index[m.between[1]], m.position - cg,
                                  m.without_rotational(), True))
        for s in model.struts:
            if s.simplified is None:
                raise ModelError(
                    f"{model.source or model.name}: strut '{s.name}': simplified: the strut model "
                    "'simplified' needs the strut's `simplified` table"
                )
            sm = s.simplified.without_rotational()
            out.append(Connection(s.name, index[s.between[0]], index[s.between[1]], sm.position - cg, sm, True))
        return out
    keep_ordinary = rotational == "all"
    for m in model.mounts:
        out.append(Connection(m.name, index[m.between[0]], index[m.between[1]], m.position - cg,
                              m if keep_ordinary else m.without_rotational()))
    for j, s in enumerate(model.struts):
        m1 = s.mount1 if rotational in ("all", "strut-mount1") else s.mount1.without_rotational()
        m2 = s.mount2 if keep_ordinary else s.mount2.without_rotational()
        out.append(Connection(f"{s.name}/mount1", index[s.between[0]], j + 1, m1.position - cg, m1))
        out.append(Connection(f"{s.name}/mount2", j + 1, index[s.between[1]], m2.position - cg, m2))
    return out


def body_origins(model: Model, strut: str = "generic") -> np.ndarray:
    """Reference points of the moving bodies in PCS, m: row 0 the powertrain CG (the origin),
    row j + 1 strut j's centre (generic only; the simplified model has no strut body), then
    each [[body]]'s CG."""
    rows = [np.zeros(3)]
    if strut == "generic":
        rows += [s.centre - model.powertrain.cg for s in model.struts]
    rows += [b.cg - model.powertrain.cg for b in model.bodies]
    return np.array(rows)


def body_names(model: Model, strut: str = "generic") -> list[str]:
    """The moving bodies' names in the order of the unknowns (``body_origins``)."""
    return ["powertrain"] + ([s.name for s in model.struts] if strut == "generic" else []) + \
        [b.name for b in model.bodies]


def body_masses(model: Model, strut: str = "generic") -> np.ndarray:
    """(nb,) mass of every moving body, kg, in the order of the unknowns: the powertrain, each
    strut (0 when massless), each [[body]]."""
    struts = [s.mass or 0.0 for s in model.struts] if strut == "generic" else []
    return np.array([model.powertrain.mass, *struts, *(b.mass for b in model.bodies)], dtype=float)


def gravity_load(model: Model, strut: str = "generic", gravity: float | None = None,
                 powertrain_mass: float | None = None) -> np.ndarray:
    """(6 nb,) the weight of every body as generalized forces (N along -Z at each body's
    reference point, which is its CG: no moment), with ``gravity`` (default the model's) and
    the powertrain's mass ``powertrain_mass`` (default the model's; a design may scale it).
    The powertrain and every [[body]] carry their weight; a strut carries none (its mass,
    where given, enters the dynamics only: the paper's strut is massless in the statics, and
    MuJoCo's strut bodies are gravity-compensated)."""
    m = np.array([model.powertrain.mass if powertrain_mass is None else powertrain_mass,
                  *([0.0] * (len(model.struts) if strut == "generic" else 0)), *(b.mass for b in model.bodies)])
    w = np.zeros((len(m), 6))
    w[:, 2] = -m * (model.gravity if gravity is None else gravity)
    return w.reshape(-1)


def on_rigid_ground(model: Model) -> Model:
    """The same powertrain with every [[body]] (a subframe) taken out and the ground in its
    place: each mount or strut end that joins a [[body]] is re-attached to the ground at the
    same point in the same frame (its ``between`` names 'ground' instead), every mount or
    strut then joining the ground to itself (a subframe's bushings) is removed, and the
    bodies go.  The load cases (which act at the powertrain only) are kept; the requirements
    are not (they may name what is removed).  A model without a [[body]] is returned as it
    is.  For comparing a powertrain on a subframe with the same powertrain on rigid ground
    (``pms.report.subframe``)."""
    if not model.bodies:
        return model
    moved = {b.name for b in model.bodies}

    def grounded(between: tuple[str, str]) -> tuple[str, str]:
        a, b = between
        return ("ground" if a in moved else a, "ground" if b in moved else b)

    mounts = tuple(replace(m, between=grounded(m.between)) for m in model.mounts
                   if grounded(m.between) != ("ground", "ground"))
    struts = tuple(replace(s, between=grounded(s.between)) for s in model.struts
                   if grounded(s.between) != ("ground", "ground"))
    removed = [m.name for m in model.mounts if grounded(m.between) == ("ground", "ground")]
    return replace(model, name=f"{model.name}, on rigid ground (without {', '.join(sorted(moved))}"
                   + (f" and {', '.join(removed)}" if removed else "") + ")",
                   mounts=mounts, struts=struts, bodies=(), requirements=())


def mass_matrix(model: Model, strut: str = "generic", rotations: np.ndarray | None = None,
                strut_mass: float | None = None, powertrain_mass: float | None = None,
                powertrain_inertia: np.ndarray | None = None) -> np.ndarray:
    """M (n, n), SI (kg, kg m^2): per moving body blkdiag(m I3, R I R^T) at its reference
    point (its CG; a strut's centre), in the order of the unknowns: the powertrain, each strut
    (generic; its own mass and inertia where the file gives them, else a rod of
    ``strut_mass`` kg, else massless: zero blocks), each [[body]].  ``rotations`` (nb, 3):
    each body's rotation vector at the operating point (exact kinematics), or None (the
    reference axes).  ``powertrain_mass`` / ``powertrain_inertia``: a design's (default the
    model's).  ModelError naming the missing inertia (the powertrain's or a body's)."""
    src = model.source or model.name
    pt = model.powertrain
    inertia = pt.inertia if powertrain_inertia is None else powertrain_inertia
    if inertia is None:
        raise ModelError(f"{src}: powertrain.inertia: not given; the mass matrix (modes, dynamics) needs it")
    blocks: list[tuple[float, np.ndarray]] = [(pt.mass if powertrain_mass is None else powertrain_mass,
                                               np.asarray(inertia, dtype=float))]
    if strut == "generic":
        for s in model.struts:
            if s.mass is not None:
                blocks.append((s.mass, s.inertia_tensor))  # type: ignore[arg-type]
            elif strut_mass is not None:
                blocks.append((strut_mass, strut_inertia(strut_mass, s.mount1.position, s.mount2.position)))
            else:
                blocks.append((0.0, np.zeros((3, 3))))
    for b in model.bodies:
        if b.inertia is None:
            raise ModelError(f"{src}: body '{b.name}' inertia: not given; the mass matrix (modes, dynamics) needs "
                             "every body's inertia")
        blocks.append((b.mass, np.asarray(b.inertia, dtype=float)))
    n = 6 * len(blocks)
    M = np.zeros((n, n))
    for j, (m, I) in enumerate(blocks):
        R = expmap(np.asarray(rotations[j], dtype=float)) if rotations is not None else np.eye(3)
        M[6 * j:6 * j + 3, 6 * j:6 * j + 3] = m * np.eye(3)
        M[6 * j + 3:6 * j + 6, 6 * j + 3:6 * j + 6] = R @ I @ R.T
    return M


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


def damping_reference(model: Model, conn: Connection, inertia: np.ndarray, strut_mass: float,
                      strut: str = "generic") -> tuple[float, float]:
    """(m_ref kg, i_ref kg m^2) for ``default_damping``: the lightest moving body of ``conn``
    (a strut body with the model's mass and inertia where it gives them, else of
    ``strut_mass`` kg shaped as ``strut_inertia``; a [[body]] with its own
    mass and inertia, or the powertrain with the inertia ``inertia``, 3x3 kg m^2), body
    indices as under the strut model ``strut``."""
    ns = len(model.struts) if strut == "generic" else 0
    refs = []
    for b in (conn.body_a, conn.body_b):
        if b == GROUND:
            continue
        if 1 <= b <= ns:
            s = model.struts[b - 1]
            ms, i = (s.mass, s.inertia_tensor) if s.mass is not None and s.inertia_tensor is not None else \
                (strut_mass, strut_inertia(strut_mass, s.mount1.position, s.mount2.position))
            refs.append((ms, float(np.linalg.eigvalsh(i).min())))
        elif b > ns:
            body = model.bodies[b - 1 - ns]
            ib = body.inertia if body.inertia is not None else inertia * (body.mass / model.powertrain.mass)
            refs.append((body.mass, float(np.linalg.eigvalsh(ib).min())))
        else:
            refs.append((model.powertrain.mass, float(np.linalg.eigvalsh(inertia).min())))
    return min(refs)


def damping_rows(model: Model, conns: Sequence[Connection], inertia: np.ndarray, strut_mass: float) -> np.ndarray:
    """(nc, 6) mount damping (N s/m along u v w, N m s/rad about u v w) of ``conns``:
    ``default_damping`` with ``damping_reference`` (what the MJCF carries; the strut model is
    the generic one when a connection is a strut's mount, '<strut>/mount1')."""
    strut = "generic" if any("/" in c.name for c in conns) else "simplified"
    rows = [np.concatenate(default_damping(c, *damping_reference(model, c, inertia, strut_mass, strut)))
            for c in conns]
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
