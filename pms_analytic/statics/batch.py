"""The statics pipeline over designs x load cases, with the results as arrays.

A design edits a model (``design.effects``): curve force scales, mount positions and
orientations, the CG, the mass and inertia, the loads.  Here D designs and K load cases are
R = D K rows of one batch (row d K + k: design d, case k); one model as it is is D = 1
design (``design.unedited``), and ``analysis.analyse`` is this pipeline for it:

- the geometry (each connection's LCS matrix A and its arms on both sides) is per design,
  stacked (D, nc, ...), or one array for all when no design moves or turns anything
  (``assembly.geometry``);
- the curves are the model's, with a per-design factor on each spring's force;
- the static step is solved for every design at once (``assembly.static_steps``);
- the load step goes through ``solver.solve_step`` (``solve_rows``): the batched Newton with
  its safeguards, the convergence check on every row's own residual and the load-stepping
  fallback for a row that fails;
- on the final states: the mount states, the flags (extrapolated, small angle, ill-posed),
  the tangent stiffness (``stiffness_at``) and the stability test (``unstable_rows``);
- the results (CG, mount deflections, reactions, ranges, flags) are arrays: no per-case
  objects are built;
- with ``Options.engine == "compiled"`` (paper kinematics), the static step and the load step
  run as numba kernels (``compiled_static``, ``compiled_paper``: the same equations and the
  same Newton), and only the designs and rows they leave go through the numpy path here.

The kinematics are ``kinematics.PaperKinematics`` and ``exact.ExactKinematics`` (``KINEMATICS``).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from collections.abc import Sequence

import numpy as np

from pms_analytic.model import tolerances as tol
from pms_analytic.statics.assembly import (Assembly, BatchStatic, Geometry, assemble, design_weights, geometry,
                                           series_factors, static_steps)
from pms_analytic.model.curves import Series
from pms_analytic.model.design import Effects, apply_design, effects, per_design
from pms_analytic.statics.exact import ExactKinematics
from pms_analytic.statics.paper import Kinematics, PaperKinematics
from pms_analytic.model.model import Model, load_matrix
from pms_analytic.linear.modes import condense, eigen, frequencies_hz, is_stable, ked
from pms_analytic.model.options import Options
from pms_analytic.model.rotations import virtual_rotation_columns
from pms_analytic.statics.newton import Outcome, solve_step
from pms_analytic.model.study import Parameter
from pms_analytic.model.units import deg, mm

__all__ = ["BatchStatic", "DesignResults", "Geometry", "KINEMATICS", "RowSolution", "design_modes", "geometry",
           "solve_designs", "solve_rows", "static_steps", "static_steps_compiled", "stiffness_at", "unstable_rows",
           "warm_up"]

KINEMATICS: dict[str, type[PaperKinematics] | type[ExactKinematics]] = {"paper": PaperKinematics,
                                                                        "exact": ExactKinematics}


def stiffness_at(kin: Kinematics, X: np.ndarray, rows: np.ndarray, kinematics: str | None = None) -> np.ndarray:
    """K_T (R, n, n) at X (R, n) of ``rows``: minus the Jacobian of the equilibrium residual
    (reactions + load + weight), with the curves' slopes there; in exact kinematics its
    rotational columns are mapped to small rotations about the current pose, so that it is
    the stiffness against a virtual displacement (``rotations.virtual_rotation_columns``).
    ``kinematics``: the kinematics' name (default ``kin.name``)."""
    _, J = kin.residual(X, rows, jacobian=True)
    assert J is not None  # asked for
    K = -J
    if (kinematics or kin.name) == "exact":
        K = virtual_rotation_columns(K, X)
    return K


def unstable_rows(K: np.ndarray, design: np.ndarray, static: BatchStatic) -> np.ndarray:
    """Per row: the tangent stiffness K (R, n, n) has a negative eigenvalue (``modes.is_stable``),
    the mechanism modes of the row's design (``static.free_basis``, a free strut roll) projected
    out first (their zero stiffness is not instability); False for a non-finite K."""
    out = np.zeros(K.shape[0], dtype=bool)
    finite = np.isfinite(K).all(axis=(1, 2))
    free = static.free[design]
    plain = finite & (free == 0)
    if plain.any():
        out[plain] = ~is_stable(K[plain])
    rest = finite & (free > 0)
    for d in np.unique(design[rest]):
        idx = np.flatnonzero(rest & (design == d))
        null = static.free_basis[d]
        basis = np.linalg.svd(null, full_matrices=True)[0][:, null.shape[1]:]
        out[idx] = ~is_stable(basis.T @ K[idx] @ basis)
    return out


@dataclass
class RowSolution:
    """The R rows of one kinematics solved (SI).

    Attributes:
        outcomes: per row, how the solve ended (``solver.Outcome``).
        X: (R, n) the final unknowns.
        e: (R, 6 nc) mount deflections (translational, then rotational), m and rad.
        F, M: (R, nc, 3) reactions on the supported body, N and N m.
        index: (R, 6 nc) the reported range or segment of every spring.
        turn_deg: (R,) the largest rotation of any body, deg.
        extrapolated: (R,) some deflection lies beyond its curve's data.
        small_angle_exceeded: (R,) paper kinematics past the small-angle range.
        unstable: (R,) converged at an equilibrium whose tangent stiffness has a negative
            eigenvalue.
    """

    outcomes: list[Outcome]
    X: np.ndarray
    e: np.ndarray
    F: np.ndarray
    M: np.ndarray
    index: np.ndarray
    turn_deg: np.ndarray
    extrapolated: np.ndarray
    small_angle_exceeded: np.ndarray
    unstable: np.ndarray

    @property
    def converged(self) -> np.ndarray:
        """(R,) every row's own final residual is below RESIDUAL_TOL."""
        return np.array([o.converged for o in self.outcomes], dtype=bool)


def solve_rows(kin: Kinematics, method: str = "newton", *, singular: bool = False) -> RowSolution:
    """Solve every row of ``kin`` from its static equilibrium (``solver.solve_step`` by
    ``method``; ``singular``: minimum-norm steps, a strut mechanism), then evaluate the final
    states: mount states, flags, tangent stiffness and stability."""
    R, n, nb = len(kin.design), kin.n, kin.n // 6
    rows = np.arange(R)
    outs = solve_step(kin, np.zeros((R, n)), method, singular=singular) if R else []
    X = np.array([o.x for o in outs]).reshape(R, n)
    e, F, M, j = kin.states(X, rows)
    turn = deg(np.linalg.norm(X.reshape(R, nb, 6)[:, :, 3:], axis=2).max(axis=1)) if R else np.zeros(0)
    converged = np.array([o.converged for o in outs], dtype=bool)
    unstable = unstable_rows(stiffness_at(kin, X, rows), kin.design, kin.static) if R else np.zeros(0, dtype=bool)
    return RowSolution(outs, X, e, F, M, j, turn, np.asarray(kin.asm.springs.beyond_data(e).any(axis=1)),
                       (turn > tol.SMALL_ANGLE_LIMIT_DEG) if kin.name == "paper" else np.zeros(R, dtype=bool),
                       unstable & converged)


@dataclass
class DesignResults:
    """Every design solved for every load case, as arrays (D designs, K cases, nc mounts),
    SI; the views ``cg_mm``, ``cg_deg``, ``deflection_mm`` and ``rotation_deg`` in the units
    ``pms solve`` prints.

    Attributes:
        cases: the K load case names.
        mounts: the nc reported mount names.
        converged: (D, K) the case's residual is below RESIDUAL_TOL (false for every case of
            a design whose static step failed).
        iterations: (D, K) Newton iterations (with the load stepping's, as ``pms solve``).
        max_residual: (D, K) largest equilibrium residual of the final state, N or N m.
        cg_m, cg_rad: (D, K, 3) CG translation (m) and rotation (rad) from the static
            equilibrium.
        deflection_m, rotation_rad: (D, K, nc, 3) mount deflections in each LCS (total), m
            and rad.
        force_N, moment_Nm: (D, K, nc, 3) reactions on the supported body (PCS).
        range_t, range_r: (D, K, nc, 3) the Table 1 range (or segment) of each direction.
        ill_posed, unstable, extrapolated, small_angle_exceeded: (D, K) the flags of
            ``pms solve`` (output.FLAGS).
        static_converged: (D,) the static step converged.
        messages: {(d, k): why} for the cases that did not converge.
        frequencies_Hz: (D, 6) the modes at the dead-weight point (dynamic factors applied),
            or None when not asked for.
        dominant: (D, 6) index (0..5: x y z rx ry rz) of each mode's largest KED entry.
        decoupling_percent: (D, 6) that entry, %.
        dynamic_Hz: (D, 6) the modes at the stiffness of their own frequency, on a model with
            frequency-dependent laws (tables, hydraulic, Maxwell), ascending, NaN where the
            iteration did not converge: filled in by the studies
            (``pms.studies.sweep.solve_study_designs``, with ``modal_energy.dynamic_modes``
            as ``pms modes`` prints them); None from ``solve_designs``.
        damping_ratio: (D, 6) their modal damping ratios (None with ``dynamic_Hz``).
    """

    cases: tuple[str, ...]
    mounts: tuple[str, ...]
    converged: np.ndarray
    iterations: np.ndarray
    max_residual: np.ndarray
    cg_m: np.ndarray
    cg_rad: np.ndarray
    deflection_m: np.ndarray
    rotation_rad: np.ndarray
    force_N: np.ndarray
    moment_Nm: np.ndarray
    range_t: np.ndarray
    range_r: np.ndarray
    ill_posed: np.ndarray
    unstable: np.ndarray
    extrapolated: np.ndarray
    small_angle_exceeded: np.ndarray
    static_converged: np.ndarray
    messages: dict
    frequencies_Hz: np.ndarray | None = None
    dominant: np.ndarray | None = None
    decoupling_percent: np.ndarray | None = None
    dynamic_Hz: np.ndarray | None = None
    damping_ratio: np.ndarray | None = None

    @property
    def cg_mm(self) -> np.ndarray:
        """``cg_m`` in mm."""
        return mm(self.cg_m)

    @property
    def cg_deg(self) -> np.ndarray:
        """``cg_rad`` in deg."""
        return deg(self.cg_rad)

    @property
    def deflection_mm(self) -> np.ndarray:
        """``deflection_m`` in mm."""
        return mm(self.deflection_m)

    @property
    def rotation_deg(self) -> np.ndarray:
        """``rotation_rad`` in deg."""
        return deg(self.rotation_rad)


def static_steps_compiled(asm: Assembly, geo: Geometry, eff: Effects, gravity: float) -> BatchStatic:
    """``assembly.static_steps`` with the compiled kernel (``compiled_static``) for every
    design it takes (no mechanism, a finite state) and ``static_steps`` itself for the
    others, at once."""
    from pms_analytic.statics.compiled import static as compiled_static  # numba is imported only where its kernel runs

    D, n = eff.spring_scale.shape[0], asm.n
    G = geo.B.shape[0]
    weight = design_weights(asm, eff.mass_scale, gravity)
    geometry_of = np.arange(D) if G > 1 else np.zeros(D, dtype=int)
    q, e0, f0, k0, worst, iterations, done = compiled_static.solve(geo.B, geometry_of, asm.springs,
                                                                   eff.spring_scale, weight)
    no_modes = np.zeros((n, 0))  # one empty basis shared by every design without mechanism modes (it holds no number)
    bases = [no_modes] * D
    out = BatchStatic(q, e0, f0, k0, weight, np.zeros(D, dtype=int), done & (worst < tol.RESIDUAL_TOL), worst,
                      iterations, done.copy(), bases, np.zeros(D, dtype=bool))
    rest = np.flatnonzero(~done)
    if rest.size:  # the numpy path, for those designs at once
        sub = Effects(eff.spring_scale[rest], eff.position[rest], eff.rotation[rest], eff.mass_scale[rest],
                      eff.inertia_scale[rest], eff.cg[rest], eff.load_scale[rest], eff.geometry)
        sub_geo = geo if G == 1 else Geometry(*(getattr(geo, f)[rest] for f in
                                                ("A", "arm_a", "arm_b", "origins", "Bt", "Br", "B", "Ga", "Gb")))
        s = static_steps(asm, sub_geo, sub, gravity)
        for name in ("q", "e0", "f0", "k0", "weight", "free", "converged", "max_residual", "iterations", "valid",
                     "mechanism"):
            getattr(out, name)[rest] = getattr(s, name)
        for i, d in enumerate(rest):
            bases[d] = s.free_basis[i]
    return out


def _numpy_rows(asm: Assembly, geo: Geometry, static: BatchStatic, eff: Effects, loads: np.ndarray,
                design: np.ndarray, kinematics: str, singular: bool) -> dict:
    """Rows (``loads`` (R, 6), ``design`` (R,)) solved by the numpy path (``solve_rows``), as
    the arrays the compiled kernels return: X, converged, iterations, max_residual, e, F, M,
    j (reported ranges), the flags (output.FLAGS) and ``messages`` {row: why} of the rows
    that did not converge."""
    kin = KINEMATICS[kinematics](asm, geo, static, eff, loads, design)
    sol = solve_rows(kin, "newton", singular=singular)
    c = sol.converged
    return dict(X=sol.X, converged=c, iterations=np.array([o.iterations for o in sol.outcomes], dtype=int),
                max_residual=np.array([o.max_residual for o in sol.outcomes]), e=sol.e, F=sol.F, M=sol.M,
                j=sol.index, extrapolated=sol.extrapolated, small_angle_exceeded=sol.small_angle_exceeded,
                ill_posed=(static.free[design] > 0) if kinematics == "exact" else np.zeros(design.size, dtype=bool),
                unstable=sol.unstable, messages={int(i): sol.outcomes[i].message for i in np.flatnonzero(~c)})


def _compiled_rows(asm: Assembly, geo: Geometry, static: BatchStatic, eff: Effects, loads: np.ndarray,
                   design: np.ndarray, kinematics: str) -> dict:
    """Rows of designs without a mechanism solved by the compiled kernel of ``kinematics``;
    the rows it leaves (``fallback``: not converged, a minimum-norm or Levenberg-Marquardt
    step) are solved by the numpy path, all of them at once.  The same arrays as
    ``_numpy_rows``."""
    if kinematics == "paper":
        from pms_analytic.statics.compiled.paper import solve_batch as kernel_rows  # numba is imported only where its kernel runs
    else:
        from pms_analytic.statics.compiled.exact import solve_batch as kernel_rows
    out = kernel_rows(asm, geo, static, eff, loads, design)
    back = np.flatnonzero(out.pop("fallback"))
    if back.size:
        rest = _numpy_rows(asm, geo, static, eff, loads[back], design[back], kinematics, False)
        for key, value in rest.items():
            if key != "messages":
                out[key][back] = value
        out["messages"] = {int(back[i]): why for i, why in rest["messages"].items()}
    return out


def _stacked(parts: Sequence[DesignResults]) -> DesignResults:
    """The results of designs solved apart, as one (design d of part d)."""
    first = parts[0]
    out: dict = {"cases": first.cases, "mounts": first.mounts,
                 "messages": {(d, k): why for d, r in enumerate(parts) for (_, k), why in r.messages.items()}}
    for f in fields(DesignResults):
        if f.name not in out:
            values = [getattr(r, f.name) for r in parts]
            out[f.name] = None if values[0] is None else np.concatenate(values)
    return DesignResults(**out)


def _own_deflections(asm: Assembly, e: np.ndarray, j: np.ndarray) -> None:
    """In place, the total deflections ``e`` (..., 6 nc) of every spring that is a mount in
    series with its attachment replaced by the mount's own (``curves.split``), and its
    reported index ``j`` by the mount's on its own curve: what ``pms solve`` reports
    (``analysis.split_states``); NaN rows (not solved) stay."""
    for i, law in enumerate(asm.springs.curves):
        if not isinstance(law, Series):
            continue
        flat_e, flat_j = e[..., i].reshape(-1), j[..., i].reshape(-1)
        for r in np.flatnonzero(np.isfinite(flat_e)):
            own = law.split(float(flat_e[r]))[0]
            flat_e[r], flat_j[r] = own, law.mount.evaluate(own)[2]
        e[..., i], j[..., i] = flat_e.reshape(e.shape[:-1]), flat_j.reshape(j.shape[:-1])


def _unsolved(names: Sequence[str], shapes: dict, D: int, K: int) -> dict[str, np.ndarray]:
    """The rows of ``solve_designs`` before any is solved: NaN states, zero iterations and
    segments, every flag False (the (D, K) shape unless ``shapes`` gives another)."""
    out = {}
    for key in names:
        shape = shapes.get(key, (D, K))
        if key in ("iterations", "j"):
            out[key] = np.zeros(shape, dtype=int)
        elif key in ("X", "max_residual", "e", "F", "M"):
            out[key] = np.full(shape, np.nan)
        else:
            out[key] = np.zeros(shape, dtype=bool)
    return out


def solve_designs(model: Model, options: Options, parameters: Sequence[Parameter], values: np.ndarray,
                  with_modes: bool = False) -> DesignResults:
    """Solve every design (``values`` (D, P) of ``parameters``) for every load case of
    ``model`` under ``options`` (kinematics, strut, rotational; Newton with load stepping),
    in one batch; with ``with_modes``, also the six modes of each design at its dead-weight
    point (the modes at their own frequency, ``dynamic_Hz``, are the studies' to add:
    ``pms.studies.sweep.solve_study_designs``).  Row (d, k) is what ``analyse(apply_design(model, parameters,
    values[d]))`` gives for case k, to round-off; a mount in series with its attachment
    reports its own deflection, as ``pms solve``.  Designs that change a law the batch
    cannot express as a force factor (``design.per_design``: an attachment's curve) are
    solved one by one, each as the model edited by hand."""
    if parameters and per_design(parameters, model):
        values = np.asarray(values, dtype=float).reshape(-1, len(parameters))
        return _stacked([solve_designs(apply_design(model, parameters, v), options, (), np.zeros((1, 0)), with_modes)
                         for v in values])
    asm = assemble(model, options.strut, options.rotational_set)
    cases = list(model.load_cases)
    K, nc, n = len(cases), len(asm.conns), asm.n
    eff = effects(parameters, values, asm.conns, [s.name for s in model.struts], [c.name for c in cases])
    D = eff.spring_scale.shape[0]
    geo = geometry(asm, eff)
    static = (static_steps_compiled if options.engine == "compiled" else static_steps)(asm, geo, eff, model.gravity)
    base = load_matrix(cases)
    loads_all = (eff.load_scale[:, :, None] * base[None]).reshape(D * K, 6)
    names = ("X", "converged", "iterations", "max_residual", "e", "F", "M", "j", "ill_posed", "unstable",
             "extrapolated", "small_angle_exceeded")
    shapes = {"X": (D, K, n), "e": (D, K, 6 * nc), "F": (D, K, nc, 3), "M": (D, K, nc, 3), "j": (D, K, 6 * nc)}
    rows: dict[str, np.ndarray] = {}  # each of ``names`` per (design, case): NaN, 0 or False where not solved
    messages: dict = {}
    for singular in (False, True):
        dsg = np.flatnonzero(static.valid & ((static.free > 0) == singular))
        if not dsg.size or not K:
            continue
        design = np.repeat(dsg, K)
        kk = np.tile(np.arange(K), dsg.size)
        loads = loads_all[design * K + kk]
        if options.engine == "compiled" and not singular:
            out = _compiled_rows(asm, geo, static, eff, loads, design, options.kinematics)
        else:
            out = _numpy_rows(asm, geo, static, eff, loads, design, options.kinematics, singular)
        for i, why in out["messages"].items():
            messages[(int(design[i]), int(kk[i]))] = why
        if dsg.size == D:  # every design: the rows are every (d, k) in order, taken as they are
            rows = {key: out[key].reshape(shapes.get(key, (D, K))) for key in names}
            continue
        if not rows:
            rows = _unsolved(names, shapes, D, K)
        for key in names:
            rows[key][design, kk] = out[key]
    if not rows:
        rows = _unsolved(names, shapes, D, K)
    X, conv, iters, maxres, e, F, M, j = (rows[key] for key in names[:8])
    flags = {f: rows[f] for f in names[8:]}
    _own_deflections(asm, e, j)
    et, er = e[..., :3 * nc].reshape(D, K, nc, 3), e[..., 3 * nc:].reshape(D, K, nc, 3)
    res = DesignResults(tuple(c.name for c in cases), tuple(asm.names), conv, iters, maxres,
                        X[..., :3], X[..., 3:6], et, er, F, M,
                        j[..., :3 * nc].reshape(D, K, nc, 3), j[..., 3 * nc:].reshape(D, K, nc, 3),
                        flags["ill_posed"], flags["unstable"], flags["extrapolated"], flags["small_angle_exceeded"],
                        static.converged.copy(), messages)
    if with_modes:
        freq, dom, dec = design_modes(model, asm, geo, static, eff, options.kinematics)
        res = replace(res, frequencies_Hz=freq, dominant=dom, decoupling_percent=dec)
    return res


def design_modes(model: Model, asm: Assembly, geo: Geometry, static: BatchStatic, eff: Effects,
                 kinematics: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The six modes of every design at its dead-weight point, with the mounts' dynamic
    factors on the slopes (as ``pms modes``): frequencies (D, 6) Hz, the dominant coordinate
    (D, 6) (0..5) and its KED share (D, 6) %; NaN (and -1) for a design without a valid
    static step."""
    D, n = eff.spring_scale.shape[0], asm.n
    f = np.full((D, 6), np.nan)
    dom = np.full((D, 6), -1, dtype=int)
    dec = np.full((D, 6), np.nan)
    dsg = np.flatnonzero(static.valid)
    if not dsg.size:
        return f, dom, dec
    make, loads, tangent = KINEMATICS[kinematics], np.zeros((dsg.size, 6)), asm.dynamic_factors
    if tangent is not None and any(isinstance(law, Series) for law in asm.springs.curves):
        plain = make(asm, geo, static, eff, loads, dsg)  # the dynamic factor on the mount alone, as pms modes
        tangent = series_factors(asm, plain.states(np.zeros((dsg.size, n)), np.arange(dsg.size))[0], tangent)
    kin = make(asm, geo, static, eff, loads, dsg, tangent=tangent)
    Kt = stiffness_at(kin, np.zeros((dsg.size, n)), np.arange(dsg.size))
    pt = model.powertrain
    Mm = np.zeros((dsg.size, 6, 6))
    Mm[:, :3, :3] = (pt.mass * eff.mass_scale[dsg])[:, None, None] * np.eye(3)
    Mm[:, 3:, 3:] = eff.inertia_scale[dsg, None, None] * pt.inertia
    lam, phi, _ = eigen(condense(Kt), Mm)
    E = ked(phi, Mm)
    d = np.argmax(E, axis=-2)
    f[dsg] = frequencies_hz(lam)
    dom[dsg] = d
    dec[dsg] = np.take_along_axis(E, d[:, None, :], -2)[:, 0]
    return f, dom, dec


def warm_up(model: Model, options: Options, parameters: Sequence[Parameter], values: np.ndarray) -> None:
    """Compile (or load from the disk cache) the compiled engine's kernels in this process by
    solving the first design, so that worker processes started afterwards load them from the
    cache instead of each compiling them (and only this process says it is compiling).
    Nothing for the numpy engine."""
    if options.engine == "compiled" and len(values):
        solve_designs(model, options, parameters, np.asarray(values, dtype=float)[:1])
