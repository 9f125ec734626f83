"""The model chain: model + options -> static step -> each load case solved -> a solved system.

    system = analyse(read_model("models/shangguan2011.toml"), options=Options(strut="generic"))
    system.case("typical1").cg_translation_mm        # the printed results: views
    system.solution("typical1")                      # the SI unknowns of that case
    system.tangent_stiffness("typical1")             # K_T at that equilibrium, SI
    system.mass_matrix()                             # the powertrain's mass matrix, SI

``analyse`` keeps its working state: the assembled system, the static state, the kinematics
of the solved cases and every case's SI solution, so that modes and design studies go on
from it without reading or solving anything again.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property
from typing import Sequence

import numpy as np

from . import tolerances as tol
from .assembly import Assembly, StaticState, assemble, static_step
from .curves import TangentScaled
from .exact import ExactKinematics
from .kinematics import Kinematics, PaperKinematics
from .model import LoadCase, Model, ModelError
from .options import Options
from .results import (CaseResult, ModelResult, MountStates, StaticResult, body_poses, cg_result,
                      mount_results)
from .rotations import expmap, left_jacobian
from .solver import Outcome, numerical_jacobian, solve_step
from .units import deg, mm

KINEMATICS: dict[str, type] = {"paper": PaperKinematics, "exact": ExactKinematics}
STATIC = "static"  #: the name of the dead-weight operating point


def _check_finite(asm: Assembly, static: StaticState) -> None:
    """A static state with NaN or inf in it (e.g. from an absurd mass) is refused, naming it."""
    for what, values in (("deflection", static.e0_t), ("rotation", static.e0_r), ("force", static.f0_t)):
        if not np.all(np.isfinite(values)):
            src = asm.model.source or asm.model.name
            raise ModelError(f"{src}: powertrain: the static step gives a non-finite {what} (NaN or inf): "
                             "the mass, gravity or stiffness values are out of any usable range")


@dataclass(frozen=True, eq=False)
class SolvedSystem(ModelResult):
    """A model solved under one set of options, with its working state (SI inside).

    The inherited fields (model, options, static, cases) are the printed results, in the
    field's units; the fields below are what they were computed from.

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
        index = {c.name: i for i, c in enumerate(self.cases)}  # one look-up per point, not a search

        def row(case: str) -> int:
            if case not in index:
                self.case(case)  # UnknownName listing the cases
            return index[case]

        static = [c is None or c == STATIC for c in cases]
        rows = np.array([0 if s else row(c) for c, s in zip(cases, static)], dtype=int)
        X = np.zeros((len(cases), self.assembly.n))  # the dead weight's: the reference, zeros
        moving = ~np.array(static, dtype=bool)
        X[moving] = self.solutions[rows[moving]]
        factors = np.array([f for c in self.assembly.conns for f in c.mount.dynamic_factor[:3]]
                           + [f for c in self.assembly.conns for f in c.mount.dynamic_factor[3:]])
        if dynamic and np.any(factors != 1.0):
            J = np.array([self._dynamic_jacobian(c, x, factors) for c, x in zip(cases, X)])
        else:
            J = np.empty((len(cases), self.assembly.n, self.assembly.n))
            if any(static):
                idx = np.flatnonzero(static)
                J[idx] = jacobian(self._static_kinematics, X[idx], np.zeros(idx.size, dtype=int))
            if not all(static):
                idx = np.flatnonzero(~np.array(static))
                J[idx] = jacobian(self.kinematics, X[idx], rows[idx])
        K = -J
        if self.options.kinematics == "exact":  # d/dtheta -> d/d(virtual rotation): K T^-1
            K = np.array([Ki @ np.linalg.inv(_rotation_map(x)) for Ki, x in zip(K, X)])
        return K

    def _dynamic_jacobian(self, case: str | None, x: np.ndarray, factors: np.ndarray) -> np.ndarray:
        """dr/dx at x with every spring's slope scaled by ``factors`` about its operating
        deflection."""
        kin = self._static_kinematics if case is None or case == STATIC else self.kinematics
        states = kin.mounts(x)
        e = np.concatenate([states.deflection.reshape(-1), states.rotation.reshape(-1)])
        asm = replace(self.assembly, springs=TangentScaled(self.assembly.springs, e, factors))
        load = [LoadCase(STATIC, np.zeros(3), np.zeros(3))] if kin is self._static_kinematics else \
            [self.model.case(case)]
        one = KINEMATICS[self.options.kinematics](asm, self.static_state, load)
        return jacobian(one, x[None], np.array([0]))[0]

    def operating_pose(self, case: str | None = None) -> np.ndarray:
        """R (3, 3): the powertrain's rotation at the operating point (identity in paper
        kinematics, whose small-angle reading keeps the Table 2 axes)."""
        if self.options.kinematics != "exact":
            return np.eye(3)
        return expmap(self.solution(case)[3:6])

    @cached_property
    def _static_kinematics(self) -> Kinematics:
        """The kinematics with one unloaded case: the dead-weight operating point."""
        unloaded = LoadCase(STATIC, np.zeros(3), np.zeros(3))
        return KINEMATICS[self.options.kinematics](self.assembly, self.static_state, [unloaded])

    def mass_matrix(self, case: str | None = None) -> np.ndarray:
        """M (n, n), SI (kg, kg m^2): blkdiag(m I3, I_cg) of the powertrain at its CG in PCS
        axes, the inertia turned with the powertrain at the operating point of ``case`` in
        exact kinematics (R I R^T); the struts are massless (their blocks are zero).
        ModelError naming powertrain.inertia when the model has no inertia."""
        pt = self.model.powertrain
        if pt.inertia is None:
            raise ModelError(f"{self.model.source or self.model.name}: powertrain.inertia: not given; the mass "
                             "matrix (modes, dynamics) needs it")
        R = self.operating_pose(case)
        M = np.zeros((self.assembly.n, self.assembly.n))
        M[:3, :3] = pt.mass * np.eye(3)
        M[3:6, 3:6] = R @ pt.inertia @ R.T
        return M


def jacobian(kin: Kinematics, X: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """dr/dx (B, n, n) of the residual at X (B, n) of the cases ``rows``: the kinematics' own
    (paper: analytic), else central differences."""
    _, J = kin.residual(X, rows, jacobian=True)
    return J if J is not None else numerical_jacobian(kin, X, rows, central=True)


def _rotation_map(x: np.ndarray) -> np.ndarray:
    """T (n, n) with d(virtual rotation) = T d(theta) per body: the left Jacobian of SO(3)
    on each body's rotation vector, identity on the translations."""
    n = x.size
    T = np.eye(n)
    for b in range(n // 6):
        T[6 * b + 3:6 * b + 6, 6 * b + 3:6 * b + 6] = left_jacobian(x[6 * b + 3:6 * b + 6])
    return T


def is_unstable(K: np.ndarray, rcond: float = tol.STABILITY_TOL) -> bool:
    """True when the symmetric part of the stiffness K has an eigenvalue below -rcond, scaled
    to a unit diagonal (so free of units; its sign is that of sym(K)'s by Sylvester's law)."""
    Ks = 0.5 * (K + K.T)
    dg = np.abs(np.diag(Ks))
    dg = np.maximum(dg, 1e-12 * max(float(dg.max()), 1e-300))
    s = 1.0 / np.sqrt(dg)
    return bool(np.linalg.eigvalsh(s[:, None] * Ks * s[None, :]).min() < -rcond)


def analyse(model: Model, cases: Sequence[str] | None = None, *, options: Options | None = None,
            kinematics: str | None = None, strut: str | None = None, rotational: str | None = None,
            method: str | None = None) -> SolvedSystem:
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
    asm = assemble(model, options.strut, options.rotational)
    static = static_step(asm)
    _check_finite(asm, static)
    selected = list(model.load_cases) if cases is None else [model.case(name) for name in cases]
    kin: Kinematics = KINEMATICS[options.kinematics](asm, static, selected)
    x0 = np.zeros((len(selected), asm.n))
    outcomes = solve_step(kin, x0, options.method, singular=static.free_modes.shape[1] > 0) if selected else []
    X = np.array([o.x for o in outcomes]).reshape(len(selected), asm.n)
    unstable = _unstable(kin, X, options.kinematics)
    states = _all_states(kin, X)
    results = tuple(_case_result(asm, kin, case, out, bool(u), options.kinematics, st)
                    for case, out, u, st in zip(selected, outcomes, unstable, states))
    return SolvedSystem(model, options, _static_result(asm, static), results, asm, static, kin, X, tuple(outcomes))


def _unstable(kin: Kinematics, X: np.ndarray, kinematics: str) -> np.ndarray:
    """Per case: the tangent stiffness at the answer has a negative eigenvalue (every case at
    once: ``modes.is_stable`` is ``is_unstable``'s test on a batch)."""
    if not len(X):
        return np.zeros(0, dtype=bool)
    from .modes import is_stable

    K = -jacobian(kin, X, np.arange(len(X)))
    if kinematics != "paper":  # d/dtheta -> d/d(virtual rotation): K T^-1
        K = np.array([Ki @ np.linalg.inv(_rotation_map(x)) for Ki, x in zip(K, X)])
    free = kin.static.free_modes
    if free.shape[1]:  # a mechanism's zero stiffness is not instability
        basis = np.linalg.svd(free, full_matrices=True)[0][:, free.shape[1]:]
        K = basis.T @ K @ basis
    finite = np.isfinite(K).all(axis=(1, 2))
    out = np.zeros(len(X), dtype=bool)
    if finite.any():
        out[finite] = ~is_stable(K[finite])
    return out


def _all_states(kin: Kinematics, X: np.ndarray) -> list:
    """Every case's mount states: in one batched evaluation where the kinematics has one
    (the exact kinematics' ``_batch``), else one by one (``mounts``)."""
    batch = getattr(kin, "_batch", None)
    if batch is None or not len(X):
        return [kin.mounts(x) for x in X]
    nc = len(kin.asm.conns)
    e, F, M, j = batch.states(X, np.arange(len(X)))
    t, r = slice(0, 3 * nc), slice(3 * nc, 6 * nc)
    return [MountStates(e[i, t].reshape(nc, 3), e[i, r].reshape(nc, 3), F[i], M[i], j[i, t].reshape(nc, 3),
                        j[i, r].reshape(nc, 3)) for i in range(len(X))]


def _case_result(asm: Assembly, kin: Kinematics, case: LoadCase, out: Outcome, unstable: bool,
                 kinematics: str, states: MountStates | None = None) -> CaseResult:
    """One case's printed result, with its flags and warnings (``states``: its mount states,
    when already evaluated)."""
    warnings = list(kin.warnings)
    turn = _largest_turn_deg(out.x)
    small_angle = kinematics == "paper" and turn > tol.SMALL_ANGLE_LIMIT_DEG
    if small_angle:
        warnings.append(f"a body turns {turn:.1f} deg, beyond the small-angle range of the paper kinematics "
                        f"({tol.SMALL_ANGLE_LIMIT_DEG:g} deg): this root of eq 29 may not be unique or "
                        "physical; use --kinematics exact")
    states = kin.mounts(out.x) if states is None else states
    beyond = extrapolation_warnings(asm, states)
    warnings += beyond
    if unstable and out.converged:
        warnings.append("UNSTABLE equilibrium: the tangent stiffness at this answer has a negative eigenvalue "
                        "(a buckled strut or a snap-through); a small disturbance leaves it")
    if not out.converged:
        warnings.append(f"NOT CONVERGED: {out.message}; max residual {out.max_residual:.3g} N or N m")
    t, r = cg_result(*kin.cg(out.x))
    return CaseResult(case.name, out.converged, out.iterations, out.max_residual, t, r,
                      mount_results(asm.names, states, _index_kinds(asm)), tuple(warnings), out.message,
                      out.strategy, body_poses(["powertrain"] + asm.strut_names, out.x),
                      ill_posed=kin.ill_posed, unstable=unstable and out.converged,
                      extrapolated=bool(beyond), small_angle_exceeded=small_angle)


def _index_kinds(asm: Assembly) -> list[tuple[str, ...]]:
    """Per connection, the six index kinds ('range' or 'segment') of its directions."""
    return [tuple(cv.index_name for cv in (*c.mount.translational, *c.mount.rotational)) for c in asm.conns]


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
        lo, hi = asm.springs.curves[i].data_range
        end = hi if e[i] > hi else lo
        out.append(f"mount '{asm.conns[c].name}' {'rotational' if rot else 'translational'}.{'uvw'[k]}: "
                   f"deflection {conv(e[i]):.4g} {unit} lies beyond the curve's data (its "
                   f"{'last' if e[i] > hi else 'first'} point is at {conv(end):.4g} {unit}): extrapolated")
    return out


def _largest_turn_deg(x: np.ndarray) -> float:
    """Largest rotation of any body in x (n,), deg."""
    return float(deg(np.linalg.norm(x.reshape(-1, 6)[:, 3:], axis=1).max()))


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
    t, r = cg_result(static.q[:3], static.q[3:6])
    return StaticResult(t, r, mount_results(asm.names, states, _index_kinds(asm)), tuple(warnings + beyond),
                        bool(beyond), static.converged, static.max_residual, static.iterations)
