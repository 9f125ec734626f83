"""Result data classes: SI fields, with views in the field's units.

Every result holds SI numbers (m, rad, N, N m), as the solvers computed them.  The units of
the field (mm, deg) are views: properties named with their unit (``deflection_mm``,
``cg_rotation_deg``, ...) that convert on reading, through ``units`` (the one place that
converts), as python-control's time responses are views of their arrays.  The writers of
``output`` read the views; scripts may read either.
"""

from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Iterable, Sequence
from typing import Protocol, TypeVar

import numpy as np

from pms_analytic.model.model import Model
from pms_analytic.model.options import Options
from pms_analytic.model.units import DEG, MM

Vec3 = tuple[float, float, float]


class _HasName(Protocol):
    @property
    def name(self) -> str: ...


Named = TypeVar("Named", bound=_HasName)  #: a result with a ``name``


@dataclass
class MountStates:
    """State of every connection at a solution (SI, PCS axes for forces): what a kinematics
    reports and the results are built from.

    Attributes:
        deflection: (nc, 3) total translational deflection in each LCS (u, v, w), m.
        rotation: (nc, 3) total rotational deflection in each LCS, rad.
        force: (nc, 3) reaction on the body the mount supports (side A), PCS, N.
        moment: (nc, 3) reaction couple of the rotational springs on side A, PCS, N m.
        range_t: (nc, 3) reported range (Table 1) or segment of each translational direction.
        range_r: (nc, 3) reported range or segment of each rotational direction.
        attachment_t: (nc, 3) the attachments' (body side's) translational deflections, m,
            when ``deflection`` is the mounts' own (``statics.analysis.split_states``);
            None: every body side rigid, ``deflection`` is the total.
        attachment_r: (nc, 3) the attachments' rotational deflections, rad (None: rigid).
    """

    deflection: np.ndarray
    rotation: np.ndarray
    force: np.ndarray
    moment: np.ndarray
    range_t: np.ndarray
    range_r: np.ndarray
    attachment_t: np.ndarray | None = None
    attachment_r: np.ndarray | None = None


class UnknownName(KeyError):
    """A case or mount asked for by a name the result does not have; the message lists the
    names it has."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


def find_named(items: Iterable[Named], name: str, what: str) -> Named:
    """The item of ``items`` whose ``name`` is ``name``; UnknownName listing the known ones."""
    items = tuple(items)
    for item in items:
        if item.name == name:
            return item
    known = ", ".join(i.name for i in items) or "none"
    raise UnknownName(f"no {what} '{name}' (known: {known})")


def _vec(a: Iterable[float]) -> Vec3:
    x, y, z = (float(v) for v in a)
    return x, y, z


def _view(si: Vec3, unit: float) -> Vec3:
    """An SI vector in the field's unit (``unit``: SI per field unit, ``units.MM`` or ``units.DEG``)."""
    return si[0] / unit, si[1] / unit, si[2] / unit


@dataclass(frozen=True)
class MountResult:
    """One mount at a solution (analytic or MuJoCo: both report this type), SI; the views
    ``deflection_mm`` and ``rotation_deg`` in the field's units.

    Attributes:
        name: 'engine', '<strut>/mount1', '<strut>/mount2', or '<strut>' (simplified).
        deflection_m: the mount's own deflection (static + load) along u, v, w of its LCS,
            m: what its curves and travel requirements refer to (the total when its body
            side is rigid).
        rotation_rad: the mount's own rotational deflection about u, v, w, rad.
        force_N: reaction on the body it supports (mount 2: on the strut), PCS, N; the dead
            weight's share included.
        moment_Nm: reaction couple of its rotational springs on that body, PCS, N m.
        range_translational: per direction u, v, w: the Table 1 range (1-5) of a five-range
            or linear curve, or the segment number of a tabulated one (see ``index_kind``).
        range_rotational: the same about u, v, w.
        index_kind: per direction (u, v, w translational, then rotational): 'range' or
            'segment', which of the two the numbers above are.
        attachment_deflection_m: the deflection of its attachment (body side, in series)
            along u, v, w, m; zero where the body side is rigid.  The total deflection
            between the two bodies is the sum of the two.
        attachment_rotation_rad: the attachment's rotational deflection about u, v, w, rad.
    """

    name: str
    deflection_m: Vec3
    rotation_rad: Vec3
    force_N: Vec3
    moment_Nm: Vec3
    range_translational: tuple[int, int, int]
    range_rotational: tuple[int, int, int]
    index_kind: tuple[str, ...] = ("range",) * 6
    attachment_deflection_m: Vec3 = (0.0, 0.0, 0.0)
    attachment_rotation_rad: Vec3 = (0.0, 0.0, 0.0)

    @property
    def attachment_deflection_mm(self) -> Vec3:
        """``attachment_deflection_m`` in mm."""
        return _view(self.attachment_deflection_m, MM)

    @property
    def attachment_rotation_deg(self) -> Vec3:
        """``attachment_rotation_rad`` in deg."""
        return _view(self.attachment_rotation_rad, DEG)

    @property
    def deflection_mm(self) -> Vec3:
        """``deflection_m`` in mm."""
        return _view(self.deflection_m, MM)

    @property
    def rotation_deg(self) -> Vec3:
        """``rotation_rad`` in deg."""
        return _view(self.rotation_rad, DEG)


@dataclass(frozen=True)
class BodyPose:
    """The displacement of one moving body from the static equilibrium (reference pose), SI;
    the views ``translation_mm`` and ``rotation_deg`` in the field's units.

    Attributes:
        name: 'powertrain' or the strut's name.
        translation_m: of its reference point (the CG; a strut's centre), PCS, m.
        rotation_rad: (alpha, beta, gamma) small angles (paper) or the rotation vector
            (exact), rad.
    """

    name: str
    translation_m: Vec3
    rotation_rad: Vec3

    @property
    def translation_mm(self) -> Vec3:
        """``translation_m`` in mm."""
        return _view(self.translation_m, MM)

    @property
    def rotation_deg(self) -> Vec3:
        """``rotation_rad`` in deg."""
        return _view(self.rotation_rad, DEG)


@dataclass(frozen=True)
class CaseResult:
    """One load case solved, SI; the views ``cg_translation_mm`` and ``cg_rotation_deg`` in
    the field's units.

    Attributes:
        name: load case name.
        converged: True only if max_residual < tolerances.RESIDUAL_TOL on the final state.
        iterations: load-step Newton iterations (or range updates for range-iteration).
        max_residual: largest equilibrium residual of the final state, N or N m.
        cg_translation_m: CG displacement from the static equilibrium, PCS, m.
        cg_rotation_rad: powertrain rotation (alpha, beta, gamma) about Xp, Yp, Zp, rad; in
            exact kinematics the rotation vector.
        mounts: every mount's state.
        warnings: what the user must know about this result, in words.
        message: why it did not converge ('' when it did).
        strategy: how the answer was reached ('newton', 'load stepping (k increments)',
            'range iteration').
        bodies: the pose of every moving body, the powertrain first, then the struts.
        ill_posed: the equilibrium is not unique (exact kinematics with a strut that no
            rotational stiffness holds): this is one of many answers.
        unstable: the tangent stiffness at the answer has a negative eigenvalue: an unstable
            equilibrium (a buckled strut, a snap-through).
        extrapolated: some deflection lies beyond its curve's data (past the outer tuning
            points, or past a table's first or last point): the answer rests on no data there.
        small_angle_exceeded: paper kinematics only: a body turns further than the
            small-angle range of eq 4.
    """

    name: str
    converged: bool
    iterations: int
    max_residual: float
    cg_translation_m: Vec3
    cg_rotation_rad: Vec3
    mounts: tuple[MountResult, ...]
    warnings: tuple[str, ...] = ()
    message: str = ""
    strategy: str = ""
    bodies: tuple[BodyPose, ...] = ()
    ill_posed: bool = False
    unstable: bool = False
    extrapolated: bool = False
    small_angle_exceeded: bool = False

    @property
    def cg_translation_mm(self) -> Vec3:
        """``cg_translation_m`` in mm."""
        return _view(self.cg_translation_m, MM)

    @property
    def cg_rotation_deg(self) -> Vec3:
        """``cg_rotation_rad`` in deg."""
        return _view(self.cg_rotation_rad, DEG)

    def mount(self, name: str) -> MountResult:
        """The mount called ``name`` (UnknownName listing the mounts otherwise)."""
        return find_mount(self.mounts, name)


@dataclass(frozen=True)
class StaticResult:
    """The dead-weight equilibrium of the static step (small angles, the Table 2 geometry), SI;
    the views ``cg_translation_mm`` and ``cg_rotation_deg`` in the field's units.

    Attributes:
        cg_translation_m: static sag of the CG from the unloaded mounts, m (information: the
            reported CG displacements are measured from the static equilibrium).
        cg_rotation_rad: static rotation, rad.
        mounts: each mount's static deflection, force and range (or segment).
        warnings: what the user must know about the static step.
        extrapolated: a static deflection lies beyond its curve's data.
        converged: the static equilibrium's residual is below tolerances.RESIDUAL_TOL.
        max_residual: that residual, N or N m.
        iterations: Newton iterations on the curves after the linear (k3) solution; 0 when
            every static deflection lies in the linear range (the paper's static step).
        bodies: every moving body's static displacement under the weight (the powertrain,
            the struts, each [[body]]), m and rad.
    """

    cg_translation_m: Vec3
    cg_rotation_rad: Vec3
    mounts: tuple[MountResult, ...]
    warnings: tuple[str, ...] = ()
    extrapolated: bool = False
    converged: bool = True
    max_residual: float = 0.0
    iterations: int = 0
    bodies: tuple[BodyPose, ...] = ()

    @property
    def cg_translation_mm(self) -> Vec3:
        """``cg_translation_m`` in mm."""
        return _view(self.cg_translation_m, MM)

    @property
    def cg_rotation_deg(self) -> Vec3:
        """``cg_rotation_rad`` in deg."""
        return _view(self.cg_rotation_rad, DEG)

    def mount(self, name: str) -> MountResult:
        """The mount called ``name`` (UnknownName listing the mounts otherwise)."""
        return find_mount(self.mounts, name)


@dataclass(frozen=True, eq=False)
class ModelResult:
    """All solved load cases of one model under one set of options.

    Attributes:
        model: the model that was solved (SI data; ``model.name``, ``model.source``).
        options: the analysis options.
        static: the static step.
        cases: the load cases in the order asked for (empty when the model has none).
    """

    model: Model
    options: Options
    static: StaticResult
    cases: tuple[CaseResult, ...]

    @property
    def all_converged(self) -> bool:
        """True when the static step and every case converged."""
        return self.static.converged and all(c.converged for c in self.cases)

    def case(self, name: str) -> CaseResult:
        """The case called ``name`` (UnknownName listing the solved cases otherwise)."""
        return find_named(self.cases, name, "solved load case")


def find_mount(mounts: tuple[MountResult, ...], name: str) -> MountResult:
    """The mount called ``name`` among ``mounts`` (UnknownName listing them otherwise)."""
    return find_named(mounts, name, "mount")


def _vectors(a: np.ndarray, kind: type = float) -> list:
    """The rows of an (m, 3) array as tuples of Python numbers (``kind``: float or int), one
    conversion for the whole array."""
    return [(x, y, z) for x, y, z in np.asarray(a, dtype=kind).tolist()]


def mount_results(names: list[str], states: MountStates,
                  index_kinds: Sequence[Sequence[str]] | None = None) -> tuple[MountResult, ...]:
    """Mount states (SI arrays) as results; ``index_kinds[c]`` the six index kinds ('range'
    or 'segment') of connection c (default: all 'range')."""
    t, r, f, m = (_vectors(a) for a in (states.deflection, states.rotation, states.force, states.moment))
    jt, jr = _vectors(states.range_t, int), _vectors(states.range_r, int)
    kinds = [tuple(k) for k in index_kinds] if index_kinds is not None else [("range",) * 6] * len(names)
    if states.attachment_t is None or states.attachment_r is None:
        return tuple(MountResult(name, t[i], r[i], f[i], m[i], jt[i], jr[i], kinds[i]) for i, name in enumerate(names))
    at, ar = _vectors(states.attachment_t), _vectors(states.attachment_r)
    return tuple(MountResult(name, t[i], r[i], f[i], m[i], jt[i], jr[i], kinds[i], at[i], ar[i])
                 for i, name in enumerate(names))


def cg_result(translation: np.ndarray, rotation: np.ndarray) -> tuple[Vec3, Vec3]:
    """CG translation (m) and rotation (rad) as result vectors (SI)."""
    return _vec(translation), _vec(rotation)


def body_poses(names: list[str], x: np.ndarray) -> tuple[BodyPose, ...]:
    """Body displacements x (6 per body, m and rad) as poses (SI)."""
    q = np.asarray(x, dtype=float).reshape(-1, 6)
    t, r = _vectors(q[:, :3]), _vectors(q[:, 3:])
    return tuple(BodyPose(n, t[i], r[i]) for i, n in enumerate(names))
