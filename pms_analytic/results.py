"""Result data classes, in the field's units (the output edge converts from SI here)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .kinematics import MountStates
from .units import deg, mm

Vec3 = tuple[float, float, float]


def _vec(a) -> Vec3:
    return tuple(float(v) for v in a)  # type: ignore[return-value]


@dataclass(frozen=True)
class Options:
    """Analysis options: kinematics 'paper' | 'exact', strut 'generic' | 'simplified',
    rotational 'all' | 'strut-mount1' | 'none', method 'newton' | 'range-iteration'."""

    kinematics: str = "paper"
    strut: str = "generic"
    rotational: str = "all"
    method: str = "newton"


@dataclass(frozen=True)
class MountResult:
    """One mount at the solution of a load case.

    Attributes:
        name: 'engine', '<strut>/mount1', '<strut>/mount2', or '<strut>' (simplified).
        deflection_mm: total deflection (static + load) along u, v, w of its LCS, mm.
        rotation_deg: total rotational deflection about u, v, w, deg.
        force_N: reaction on the body it supports (mount 2: on the strut), PCS, N; the dead
            weight's share included.
        moment_Nm: reaction couple of its rotational springs on that body, PCS, N m.
        range_translational: Table 1 range (1-5) of u, v, w.
        range_rotational: Table 1 range (1-5) about u, v, w.
    """

    name: str
    deflection_mm: Vec3
    rotation_deg: Vec3
    force_N: Vec3
    moment_Nm: Vec3
    range_translational: tuple[int, int, int]
    range_rotational: tuple[int, int, int]


@dataclass(frozen=True)
class BodyPose:
    """The displacement of one moving body from the static equilibrium (reference pose).

    Attributes:
        name: 'powertrain' or the strut's name.
        translation_mm: of its reference point (the CG; a strut's centre), PCS, mm.
        rotation_deg: (alpha, beta, gamma) small angles (paper) or the rotation vector
            (exact), deg.
    """

    name: str
    translation_mm: Vec3
    rotation_deg: Vec3


@dataclass(frozen=True)
class CaseResult:
    """One load case solved.

    Attributes:
        name: load case name.
        converged: True only if max_residual < tolerances.RESIDUAL_TOL on the final state.
        iterations: load-step Newton iterations (or range updates for range-iteration).
        max_residual: largest equilibrium residual of the final state, N or N m.
        cg_translation_mm: CG displacement from the static equilibrium, PCS, mm.
        cg_rotation_deg: powertrain rotation (alpha, beta, gamma) about Xp, Yp, Zp, deg; in
            exact kinematics the rotation vector.
        mounts: every mount's state.
        warnings: what the user must know about this result.
        message: why it did not converge ('' when it did).
        strategy: how the answer was reached ('newton', 'load stepping (k increments)',
            'range iteration').
        bodies: the pose of every moving body, the powertrain first, then the struts.
    """

    name: str
    converged: bool
    iterations: int
    max_residual: float
    cg_translation_mm: Vec3
    cg_rotation_deg: Vec3
    mounts: tuple[MountResult, ...]
    warnings: tuple[str, ...] = ()
    message: str = ""
    strategy: str = ""
    bodies: tuple[BodyPose, ...] = ()

    def mount(self, name: str) -> MountResult:
        """The mount called ``name``."""
        return find_mount(self.mounts, name)


@dataclass(frozen=True)
class StaticResult:
    """The dead-weight equilibrium of the static step (linear springs, small angles).

    Attributes:
        cg_translation_mm: static sag of the CG from the unloaded mounts, mm (information: the
            reported CG displacements are measured from the static equilibrium).
        cg_rotation_deg: static rotation, deg.
        mounts: each mount's static deflection and force (ranges: the linear range).
    """

    cg_translation_mm: Vec3
    cg_rotation_deg: Vec3
    mounts: tuple[MountResult, ...]

    def mount(self, name: str) -> MountResult:
        """The mount called ``name``."""
        return find_mount(self.mounts, name)


@dataclass(frozen=True)
class ModelResult:
    """All solved load cases of one model under one set of options.

    Attributes:
        model: the model's name.
        source: the model file.
        options: the analysis options.
        static: the static step.
        cases: the load cases in the order asked for.
    """

    model: str
    source: str
    options: Options
    static: StaticResult
    cases: tuple[CaseResult, ...] = field(default=())

    @property
    def all_converged(self) -> bool:
        """True when every case converged."""
        return all(c.converged for c in self.cases)

    def case(self, name: str) -> CaseResult:
        """The case called ``name``."""
        for c in self.cases:
            if c.name == name:
                return c
        raise KeyError(name)


def find_mount(mounts: tuple[MountResult, ...], name: str) -> MountResult:
    """The mount called ``name`` among ``mounts`` (KeyError if none)."""
    for m in mounts:
        if m.name == name:
            return m
    raise KeyError(name)


def mount_results(names: list[str], states: MountStates) -> tuple[MountResult, ...]:
    """Mount states (SI) to results in mm, deg, N, N m."""
    return tuple(
        MountResult(
            name,
            _vec(mm(states.deflection[i])),
            _vec(deg(states.rotation[i])),
            _vec(states.force[i]),
            _vec(states.moment[i]),
            tuple(int(v) for v in states.range_t[i]),  # type: ignore[arg-type]
            tuple(int(v) for v in states.range_r[i]),  # type: ignore[arg-type]
        )
        for i, name in enumerate(names)
    )


def cg_result(translation: np.ndarray, rotation: np.ndarray) -> tuple[Vec3, Vec3]:
    """CG translation (m) and rotation (rad) to mm and deg."""
    return _vec(mm(translation)), _vec(deg(rotation))


def body_poses(names: list[str], x: np.ndarray) -> tuple[BodyPose, ...]:
    """Body displacements x (6 per body, m and rad) to poses in mm and deg."""
    q = x.reshape(-1, 6)
    return tuple(BodyPose(n, _vec(mm(q[i, :3])), _vec(deg(q[i, 3:]))) for i, n in enumerate(names))
