"""The model chain: model + options -> static step -> each load case solved -> a solved system.

    system = analyse(read_model("models/shangguan2011.toml"), options=Options(strut="generic"))
    system.case("typical1").cg_translation_mm        # the printed results: views
    system.solution("typical1")                      # the SI unknowns of that case
    system.tangent_stiffness("typical1")             # K_T at that equilibrium, SI
    system.mass_matrix()                             # the powertrain's mass matrix, SI

``analyse`` is the statics pipeline of ``batch`` (geometry, static step, kinematics, Newton,
final residual check, stability) for one design, the model as it is, and its selected load
cases; it keeps its working state: the assembled system, the static state, the kinematics
of the solved cases and every case's SI solution, so that modes and design studies go on
from it without reading or solving anything again.
"""

from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Sequence

import numpy as np

from pms_analytic.model import tolerances as tol
from pms_analytic.model.curves import Series
from pms_analytic.statics.assembly import (Assembly, StaticState, assemble, check_static, geometry, series_factors,
                                           static_steps)
from pms_analytic.statics.batch import KINEMATICS, RowSolution, solve_rows, stiffness_at
from pms_analytic.model.design import unedited
from pms_analytic.statics.paper import Kinematics
from pms_analytic.model.model import LoadCase, Model, load_matrix, mass_matrix as body_mass_matrix
from pms_analytic.model.options import KinematicsName, Method, Options, RotationalSet, StrutModel
from pms_analytic.model.results import CaseResult, ModelResult, MountStates, StaticResult, body_poses, cg_result, mount_results
from pms_analytic.model.rotations import expmap
from pms_analytic.statics.newton import Outcome
from pms_analytic.model.units import deg, mm

STATIC = "static"  #: the name of the dead-weight operating point


def case_kinematics(asm: Assembly, cases: Sequence[LoadCase], kinematics: str = "paper") -> Kinematics:
    """The kinematics (``batch.KINEMATICS``) of the load cases ``cases`` of the model of ``asm``
    as it is: one design, no edits, its static step solved (``assembly.static_steps``;
    ModelError when it fails outright), one row per case."""
    eff = unedited(len(asm.conns), len(cases))
    geo = geometry(asm, eff)
    static = static_steps(asm, geo, eff, asm.model.gravity)
    check_static(asm, static)
    loads = load_matrix(cases)
    return KINEMATICS[kinematics](asm, geo, static, eff, loads, np.zeros(len(cases), dtype=int))


@dataclass(frozen=True, eq=False)
class SolvedSystem(ModelResult):
    """A model solved under one set of options, with its working state (SI inside).

    The inherited fields (model, options, static, cases) are the printed results, SI with
    views in the field's units (``results``); the fields below are what they were computed
    from.

    Attributes:
        assembly: the connections of the model under the options, as arrays.
        static_state: the static step (static deflections and forces: the preload).
        kinematics: the kinematics of the solved cases (row i: case i of ``cases``).
        solutions: (ncases, n) unknowns of every solved case (m, rad per body; paper:
            small-angle increments from the static equilibrium; exact: translation and
            rotation vector of each body).
        outcomes: how each case's solve ended (converged, iterations, residual).
    """

    assembly: Assembly
    static_state: StaticState
    kinematics: Kinematics
    solutions: np.ndarray
    outcomes: tuple[Outcome, ...]

    @property
    def n(self) -> int:
        """Unknowns of the system: 6 per moving body (the powertrain, then each strut)."""
        return self.assembly.n

    @property
    def ill_posed(self) -> bool:
        """The dead-weight equilibrium is not unique (exact kinematics with a strut that no
        rotational stiffness holds)."""
        return bool(self.kinematics.ill_posed)

    @property
    def dynamic_factors(self) -> dict[str, tuple[float, ...]]:
        """Each analysed connection's six dynamic factors (u, v, w, then rotational), by name."""
        return {c.name: tuple(c.mount.dynamic_factor) for c in self.assembly.conns}

    def solution(self, case: str | None = None) -> np.ndarray:
        """The SI unknowns (n,) at the equilibrium of ``case`` (None or 'static': the dead
        weight's, all zeros: the reference)."""
        if case is None or case == STATIC:
            return np.zeros(self.assembly.n)
        return self.solutions[self._row(case)].copy()

    def _row(self, case: str) -> int:
        self.case(case)  # UnknownName listing the cases when there is no such case
        return [c.name for c in self.cases].index(case)

    def tangent_stiffness(self, case: str | None = None, *, dynamic: bool = False) -> np.ndarray:
        """K_T (n, n), SI (N/m, N/rad, N m/m, N m/rad): minus the Jacobian of the equilibrium
        residual (reactions + load + weight) at the equilibrium of ``case`` (None or 'static':
        the dead weight's), with the curves' slopes at the operating deflections.  In the
        coordinates of the kinematics: paper, the small-angle increments; exact, translation
        and rotation vector of each body (its rotational columns are mapped to small
        rotations about the current pose, so that the matrix is the stiffness against a
        virtual displacement; in exact kinematics it holds the geometric stiffness of the
        preload and of the load).  ``dynamic``: every spring's slope multiplied by its
        mount's ``dynamic_factor`` (the forces at the operating point, and so the geometric
        stiffness, unchanged)."""
        return self.tangent_stiffnesses([case], dynamic=dynamic)[0]

    def tangent_stiffnesses(self, cases: Sequence[str | None], *, dynamic: bool = False) -> np.ndarray:
        """``tangent_stiffness`` of several operating points at once: (len(cases), n, n)."""
        kin, X = self.operating_kinematics(cases, dynamic=dynamic)
        return stiffness_at(kin, X, np.arange(len(X)))

    def operating_kinematics(self, cases: Sequence[str | None], *,
                             dynamic: bool = False) -> tuple[Kinematics, np.ndarray]:
        """(kinematics with one row per operating point of ``cases`` (None or 'static': the
        dead weight's; else a solved case's), their unknowns X (len(cases), n)): the
        kinematics of the solved system, with every spring's slope multiplied by its mount's
        ``dynamic_factor`` about the operating deflections when ``dynamic`` (the forces at
        the operating points unchanged)."""
        index = {c.name: i for i, c in enumerate(self.cases)}  # one look-up per point, not a search
        X = np.zeros((len(cases), self.assembly.n))  # the dead weight's: the reference, zeros
        loads = np.zeros((len(cases), 6))
        for i, case in enumerate(cases):
            if case is None or case == STATIC:
                continue
            if case not in index:
                self.case(case)  # UnknownName listing the cases
            X[i] = self.solutions[index[case]]
            c = self.model.case(case)
            loads[i] = np.concatenate([c.force, c.moment])
        kin = self.kinematics
        tangent = self.assembly.dynamic_factors if dynamic else None
        make = KINEMATICS[self.options.kinematics]
        design = np.zeros(len(cases), dtype=int)
        if tangent is not None and any(isinstance(law, Series) for law in self.assembly.springs.curves):
            plain = make(kin.asm, kin.geo, kin.static, kin.eff, loads, design)
            tangent = series_factors(self.assembly, plain.states(X, np.arange(len(X)))[0], tangent)
        one = make(kin.asm, kin.geo, kin.static, kin.eff, loads, design, tangent=tangent,
                   operating=X if tangent is not None else None)
        return one, X

    def operating_pose(self, case: str | None = None) -> np.ndarray:
        """R (3, 3): the powertrain's rotation at the operating point (identity in paper
        kinematics, whose small-angle reading keeps the Table 2 axes)."""
        if self.options.kinematics != "exact":
            return np.eye(3)
        return expmap(self.solution(case)[3:6])

    def mass_matrix(self, case: str | None = None, strut_mass: float | None = None) -> np.ndarray:
        """M (n, n), SI (kg, kg m^2): blkdiag(m I3, I) of every moving body at its reference
        point (``model.mass_matrix``: the powertrain at its CG in PCS axes, each [[body]] at
        its CG, each strut with the mass and inertia the file gives it, or a rod of
        ``strut_mass`` kg, else massless: zero blocks), each inertia turned with its body at
        the operating point of ``case`` in exact kinematics (R I R^T).  ModelError naming the
        missing inertia when the model has none."""
        rotations = None
        if self.options.kinematics == "exact":
            rotations = self.solution(case).reshape(-1, 6)[:, 3:]
        return body_mass_matrix(self.model, self.assembly.strut, rotations, strut_mass)


def analyse(model: Model, cases: Sequence[str] | None = None, *, options: Options | None = None,
            kinematics: KinematicsName | None = None, strut: StrutModel | None = None, rotational: RotationalSet | None = None,
            method: Method | None = None) -> SolvedSystem:
    """Solve the load cases of ``model`` (all of them when ``cases`` is None, none for []).

    Args:
        model: the system (SI, from ``reader.read_model``).
        cases: load case names; None for every case in the file.
        options: the analysis options; or give them one by one as keywords (kinematics,
            strut, rotational, method: see ``Options``; defaults there), not both.
    Returns:
        SolvedSystem: the printed results (mm, deg, N, N m) and the SI state.
    """
    options = Options.resolve(options, kinematics=kinematics, strut=strut, rotational=rotational, method=method)
    asm = assemble(model, options.strut, options.rotational_set)
    selected = list(model.load_cases) if cases is None else [model.case(name) for name in cases]
    kin = case_kinematics(asm, selected, options.kinematics)
    static = kin.static.state(0, asm, kin.geo)
    sol = solve_rows(kin, options.method, singular=static.free_modes.shape[1] > 0)
    shared = _SharedResults(asm, sol)
    results = tuple(_case_result(asm, kin, case, sol, i, shared) for i, case in enumerate(selected))
    return SolvedSystem(model, options, _static_result(asm, static), results, asm, static, kin, sol.X,
                        tuple(sol.outcomes))


class _SharedResults:
    """What every case's result needs of the assembly, found once for all the rows of ``sol``:
    the index kinds, whether some direction has an attachment in series, and which rows
    have a deflection beyond its curve's data."""

    def __init__(self, asm: Assembly, sol: RowSolution):
        self.kinds = _index_kinds(asm)
        self.series = any(isinstance(law, Series) for law in asm.springs.curves)
        self.beyond: np.ndarray = np.count_nonzero(asm.springs.beyond_data(sol.e), axis=-1) > 0


def _case_result(asm: Assembly, kin: Kinematics, case: LoadCase, sol: RowSolution, i: int,
                 shared: _SharedResults) -> CaseResult:
    """Row i's printed result (load case ``case``), with its flags and warnings."""
    nc = len(asm.conns)
    out, e, unstable = sol.outcomes[i], sol.e[i], bool(sol.unstable[i])
    ts, rs = slice(0, 3 * nc), slice(3 * nc, 6 * nc)
    states = MountStates(e[ts].reshape(nc, 3), e[rs].reshape(nc, 3), sol.F[i], sol.M[i],
                         sol.index[i, ts].reshape(nc, 3), sol.index[i, rs].reshape(nc, 3))
    warnings = list(kin.warnings)
    small_angle = bool(sol.small_angle_exceeded[i])
    if small_angle:
        warnings.append(f"a body turns {sol.turn_deg[i]:.1f} deg, beyond the small-angle range of the paper "
                        f"kinematics ({tol.SMALL_ANGLE_LIMIT_DEG:g} deg): this root of eq 29 may not be unique or "
                        "physical; use --kinematics exact")
    beyond = extrapolation_warnings(asm, states) if shared.beyond[i] else []
    warnings += beyond
    if shared.series:
        states = split_states(asm, states)
    if unstable:
        warnings.append("UNSTABLE equilibrium: the tangent stiffness at this answer has a negative eigenvalue "
                        "(a buckled strut or a snap-through); a small disturbance leaves it")
    if not out.converged:
        warnings.append(f"NOT CONVERGED: {out.message}; max residual {out.max_residual:.3g} N or N m")
    t, r = cg_result(*kin.cg(out.x))
    return CaseResult(case.name, out.converged, out.iterations, out.max_residual, t, r,
                      mount_results(asm.names, states, shared.kinds), tuple(warnings), out.message,
                      out.strategy, body_poses(asm.bodies, out.x),
                      ill_posed=kin.ill_posed, unstable=unstable,
                      extrapolated=bool(beyond), small_angle_exceeded=small_angle)


def _index_kinds(asm: Assembly) -> list[tuple[str, ...]]:
    """Per connection, the six index kinds ('range' or 'segment') of its directions."""
    return [tuple(cv.index_name for cv in (*c.mount.translational, *c.mount.rotational)) for c in asm.conns]


def split_states(asm: Assembly, states: MountStates) -> MountStates:
    """``states`` (total deflections) with every direction that has an attachment in
    series split into the mount's own deflection (``deflection``, ``rotation``, and its
    range or segment on its own curve) and the attachment's (``attachment_t``,
    ``attachment_r``): the split of ``curves.split``.  ``states`` itself when every body
    side is rigid."""
    series = [i for i, law in enumerate(asm.springs.curves) if isinstance(law, Series)]
    if not series:
        return states
    nc = len(asm.conns)
    e = np.concatenate([states.deflection.reshape(-1), states.rotation.reshape(-1)])
    index = np.concatenate([states.range_t.reshape(-1), states.range_r.reshape(-1)])
    own = e.copy()
    for i in series:
        law = asm.springs.curves[i]
        assert isinstance(law, Series)
        own[i] = law.split(float(e[i]))[0]
        index[i] = law.mount.evaluate(float(own[i]))[2]
    body = e - own
    return MountStates(own[:3 * nc].reshape(nc, 3), own[3 * nc:].reshape(nc, 3), states.force, states.moment,
                       index[:3 * nc].reshape(nc, 3), index[3 * nc:].reshape(nc, 3),
                       body[:3 * nc].reshape(nc, 3), body[3 * nc:].reshape(nc, 3))


def extrapolation_warnings(asm: Assembly, states: MountStates) -> list[str]:
    """One warning per mount direction whose deflection lies beyond its curve's data, naming
    the mount, the direction, the value and the data's end (mm or deg)."""
    nc = len(asm.conns)
    e = np.concatenate([states.deflection.reshape(-1), states.rotation.reshape(-1)])
    out = []
    for i in np.flatnonzero(asm.springs.beyond_data(e)):
        rot = i >= 3 * nc
        c, k = divmod(int(i) % (3 * nc), 3)
        conv, unit = (deg, "deg") if rot else (mm, "mm")
        law = asm.springs.curves[i]
        parts = [("", law, float(e[i]))]
        if isinstance(law, Series):  # the mount's own deflection on its curve, the attachment's on its
            own = law.split(float(e[i]))[0]
            parts = [(" (the mount's own)", law.mount, own), (" of its attachment", law.body, float(e[i]) - own)]
        for said, curve, x in parts:
            if not curve.beyond_data(x):
                continue
            lo, hi = curve.data_range
            end = hi if x > hi else lo
            out.append(f"mount '{asm.conns[c].name}' {'rotational' if rot else 'translational'}.{'uvw'[k]}: "
                       f"deflection{said} {conv(x):.4g} {unit} lies beyond the curve's data (its "
                       f"{'last' if x > hi else 'first'} point is at {conv(end):.4g} {unit}): extrapolated")
    return out


def _static_result(asm: Assembly, static: StaticState) -> StaticResult:
    """The static step in the result's units: each mount's static deflection, force on its
    curve and the range or segment its static deflection lies in; flagged (and warned) when
    the static Newton did not converge or a static deflection lies beyond its curve's data."""
    AT = np.transpose(asm.A, (0, 2, 1))
    nc = len(asm.conns)
    _, _, index = asm.springs.evaluate(np.concatenate([static.e0_t.reshape(-1), static.e0_r.reshape(-1)]))
    index = index.reshape(2, nc, 3)
    states = MountStates(static.e0_t, static.e0_r,
                         -np.einsum("cij,cj->ci", AT, static.f0_t), -np.einsum("cij,cj->ci", AT, static.f0_r),
                         index[0], index[1])
    warnings = []
    if not static.converged:
        warnings.append(f"NOT CONVERGED: the static step (the weight on the mount curves) stopped after "
                        f"{static.iterations} Newton iterations with a residual of {static.max_residual:.3g} N or "
                        "N m: the curves may not carry the weight (a curve that flattens out); every result below "
                        "is measured from a state that is not an equilibrium")
    beyond = extrapolation_warnings(asm, states)
    states = split_states(asm, states)
    t, r = cg_result(static.q[:3], static.q[3:6])
    return StaticResult(t, r, mount_results(asm.names, states, _index_kinds(asm)), tuple(warnings + beyond),
                        bool(beyond), static.converged, static.max_residual, static.iterations,
                        body_poses(asm.bodies, static.q))
