"""Many designs x load cases in one vectorised solve, with the results as arrays.

A design edits a model (``design.effects``): curve force scales, mount positions and
orientations, the CG, the mass and inertia, the loads.  Here D designs and K load cases are
R = D K rows of one batch (row d K + k: design d, case k):

- the geometry (each connection's LCS matrix A and its arms on both sides) is per design,
  stacked (D, nc, ...), or one array for all when no design moves or turns anything;
- the curves are the model's, with a per-design factor on each spring's force;
- the static step is solved for every design at once (the paper's k3 system, then, for a
  design whose static deflections leave the linear range, the same Newton on the curves as
  ``assembly.static_step``);
- the load step goes through ``solver.solve_step``: the same batched Newton, the same
  convergence check on every row's own residual and the same load-stepping fallback for a
  row that fails, as ``pms solve`` (``analysis.analyse``);
- the results (CG, mount deflections, reactions, ranges, flags) are arrays: no per-case
  objects are built;
- with ``Options.engine == "compiled"`` (paper kinematics), the static step and the load step
  run as numba kernels (``compiled_static``, ``compiled_paper``: the same equations and the
  same Newton), and only the designs and rows they leave go through the numpy path here.

``BatchPaperKinematics`` and ``BatchExactKinematics`` implement the ``Kinematics`` interface
(kinematics.py) with the residual written per connection (3 x 3 blocks) rather than as the
dense maps of ``PaperKinematics``; the paper one has its analytic Jacobian, the exact one
too (``exact_jacobian``).  Row d K + k of a batch gives what ``analyse`` gives for design
d's model (``design.apply_design``) and case k, to round-off.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from . import tolerances as tol
from .assembly import MECHANISM_RCOND, Assembly, assemble, carry_on_curves, skew
from .curves import CurveSet
from .design import Effects, effects
from .kinematics import cross
from .model import GROUND, Model
from .modes import condense, eigen, frequencies_hz, ked
from .options import Options
from .rotations import expmap, logmap
from .solver import solve_step
from .study import Parameter
from .units import deg, mm


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (..., 3), broadcast, component by component."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _matvec(A: np.ndarray, v: np.ndarray) -> np.ndarray:
    """A v over the last axes: A (..., 3, 3), v (..., 3), broadcast, column by column."""
    return A[..., 0] * v[..., 0, None] + A[..., 1] * v[..., 1, None] + A[..., 2] * v[..., 2, None]


def _tmatvec(A: np.ndarray, v: np.ndarray) -> np.ndarray:
    """A^T v over the last axes, broadcast, row by row."""
    return A[..., 0, :] * v[..., 0, None] + A[..., 1, :] * v[..., 1, None] + A[..., 2, :] * v[..., 2, None]


def _skew_times(a: np.ndarray, m: np.ndarray) -> np.ndarray:
    """[a~] m for a (..., 3) and m (..., 3, 3): a crossed into every column of m."""
    a0, a1, a2 = a[..., 0, None], a[..., 1, None], a[..., 2, None]
    out = np.empty(np.broadcast_shapes(m.shape, a.shape[:-1] + (3, 3)))
    out[..., 0, :] = a1 * m[..., 2, :] - a2 * m[..., 1, :]
    out[..., 1, :] = a2 * m[..., 0, :] - a0 * m[..., 2, :]
    out[..., 2, :] = a0 * m[..., 1, :] - a1 * m[..., 0, :]
    return out


def _times_skew(m: np.ndarray, a: np.ndarray) -> np.ndarray:
    """m [a~] for m (..., 3, 3) and a (..., 3): every row of m crossed with a."""
    a0, a1, a2 = a[..., 0, None], a[..., 1, None], a[..., 2, None]
    out = np.empty(np.broadcast_shapes(m.shape, a.shape[:-1] + (3, 3)))
    out[..., :, 0] = m[..., :, 1] * a2 - m[..., :, 2] * a1
    out[..., :, 1] = m[..., :, 2] * a0 - m[..., :, 0] * a2
    out[..., :, 2] = m[..., :, 0] * a1 - m[..., :, 1] * a0
    return out


def _congruence(A: np.ndarray, k: np.ndarray, outer: np.ndarray | None = None) -> np.ndarray:
    """A^T diag(k) A (..., 3, 3) for A (..., 3, 3) and slopes k (..., 3): the sum of the
    three rank-one terms k_i a_i a_i^T (a_i the rows of A; ``outer`` (..., 3, 3, 3) holds
    them when already at hand)."""
    if outer is None:
        outer = A[..., :, :, None] * A[..., :, None, :]  # (..., i, 3, 3): a_i a_i^T
    return (k[..., 0, None, None] * outer[..., 0, :, :] + k[..., 1, None, None] * outer[..., 1, :, :]
            + k[..., 2, None, None] * outer[..., 2, :, :])


class ScaledSprings:
    """A ``CurveSet`` with every force (and slope) times a factor: what scaling each curve's
    forces in the file does.  ``factors`` (6 nc,) for one design, or per row (R, 6 nc)."""

    def __init__(self, base: CurveSet, factors: np.ndarray):
        self.base = base
        self.curves = base.curves
        self.range_base = base.range_base
        self.factors = np.asarray(factors, dtype=float)
        self.origin_slopes = base.origin_slopes * self.factors

    def segments(self, x: np.ndarray) -> np.ndarray:
        """As ``CurveSet.segments`` (the breakpoints do not move)."""
        return self.base.segments(x)

    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Forces (N, N m), slopes and reported indices at x (..., 6 nc), scaled."""
        f, k, j = self.base.evaluate(x)
        return f * self.factors, k * self.factors, j

    def evaluate_in(self, x: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """As ``CurveSet.evaluate_in``, scaled."""
        f, k = self.base.evaluate_in(x, j)
        return f * self.factors, k * self.factors

    def beyond_data(self, x: np.ndarray) -> np.ndarray:
        """As ``CurveSet.beyond_data``."""
        return self.base.beyond_data(x)


@dataclass
class Geometry:
    """The connections of G designs (G = D, or 1 when they all share the model's), SI.

    Attributes:
        A: (G, nc, 3, 3) PCS to LCS of every connection.
        arm_a, arm_b: (G, nc, 3) the mount point relative to side A's / side B's reference
            point (the ground's is the PCS origin), m.
        origins: (G, nb, 3) body reference points in PCS (the CG, strut centres), m.
        Bt, Br: (G, nc, 3, n) small-angle deflection maps (eq 7, 14-15, 25).
        B: (G, 6 nc, n) both, flat (the assembly's order).
    """

    A: np.ndarray
    arm_a: np.ndarray
    arm_b: np.ndarray
    origins: np.ndarray
    Bt: np.ndarray
    Br: np.ndarray
    B: np.ndarray


def geometry(asm: Assembly, eff: Effects) -> Geometry:
    """The stacked geometry of the designs of ``eff`` (one shared geometry when no design
    moves or turns a mount or the CG)."""
    nc, n, nb = len(asm.conns), asm.n, asm.n // 6
    p0 = np.array([c.position for c in asm.conns]).reshape(1, nc, 3)
    A0 = asm.A[None]
    if not eff.geometry:
        A, pos, cg = A0, p0, np.zeros((1, 3))
        G = 1
    else:
        A = eff.rotation @ A0
        pos = p0 + eff.position - eff.cg[:, None, :]
        cg = eff.cg
        G = A.shape[0]
    origins = np.broadcast_to(asm.origins[None], (G, nb, 3)).copy()
    if eff.geometry:
        for j in range(1, nb):  # a strut's centre: the midpoint of its two mounts
            m1 = int(np.flatnonzero(asm.body_b == j)[0])
            m2 = int(np.flatnonzero(asm.body_a == j)[0])
            origins[:, j] += 0.5 * (eff.position[:, m1] + eff.position[:, m2]) - cg
    pad = np.concatenate([origins, np.zeros((G, 1, 3))], axis=1)  # the ground: the PCS origin
    ia = np.where(asm.body_a == GROUND, nb, asm.body_a)
    ib = np.where(asm.body_b == GROUND, nb, asm.body_b)
    arm_a = pos - pad[:, ia]
    arm_b = pos - pad[:, ib]
    Bt = np.zeros((G, nc, 3, n))
    Br = np.zeros((G, nc, 3, n))
    for c in range(nc):
        for body, arm, sign in ((asm.body_a[c], arm_a[:, c], 1.0), (asm.body_b[c], arm_b[:, c], -1.0)):
            if body == GROUND:
                continue
            o = 6 * body
            Bt[:, c, :, o:o + 3] += sign * A[:, c]
            Bt[:, c, :, o + 3:o + 6] -= sign * A[:, c] @ skew(arm)
            Br[:, c, :, o + 3:o + 6] += sign * A[:, c]
    B = np.concatenate([Bt.reshape(G, 3 * nc, n), Br.reshape(G, 3 * nc, n)], axis=1)
    return Geometry(A, arm_a, arm_b, origins, Bt, Br, B)


@dataclass
class BatchStatic:
    """The static step of D designs (what ``assembly.StaticState`` holds for one).

    Attributes:
        q: (D, n) body displacements under the weight alone, SI.
        e0: (D, 6 nc) static deflections (translational, then rotational), m and rad.
        f0: (D, 6 nc) static spring forces on the (scaled) curves, N and N m.
        k0: (D, 6 nc) the curves' slopes there.
        weight: (D, 3) the powertrain weight, N.
        free: (D,) number of mechanism modes (a set III strut roll: min-norm steps).
        converged: (D,) the static residual is below RESIDUAL_TOL.
        max_residual: (D,) that residual, N or N m.
        iterations: (D,) Newton iterations on the curves after the k3 solution.
        valid: (D,) False where the static step failed outright (a powertrain mechanism, a
            non-finite state): that design's cases are not solved (converged false).
        free_basis: per design, (n, k) orthonormal mechanism modes (k = free[d]).
    """

    q: np.ndarray
    e0: np.ndarray
    f0: np.ndarray
    k0: np.ndarray
    weight: np.ndarray
    free: np.ndarray
    converged: np.ndarray
    max_residual: np.ndarray
    iterations: np.ndarray
    valid: np.ndarray
    free_basis: list


def _design_assembly(asm: Assembly, geo: Geometry, g: int, factors: np.ndarray, weight: np.ndarray) -> Assembly:
    """An ``Assembly`` of one design (for the static Newton on the curves)."""
    return replace(asm, A=geo.A[g], Bt=geo.Bt[g], Br=geo.Br[g], B=geo.B[g], arm_a=geo.arm_a[g],
                   arm_b=geo.arm_b[g], springs=ScaledSprings(asm.springs, factors), weight=weight)


def static_steps(asm: Assembly, geo: Geometry, eff: Effects, gravity: float) -> BatchStatic:
    """The static step of every design at once: K q = W with every spring at its slope at
    zero (k3; minimum norm, as ``static_step``), then, for a design whose k3 solution is not
    an equilibrium on its curves (a static deflection outside the linear range), the same
    Newton on the curves (``assembly.carry_on_curves``)."""
    D = eff.spring_scale.shape[0]
    n = asm.n
    G = geo.B.shape[0]
    gi = np.arange(D) if G > 1 else np.zeros(D, dtype=int)
    k3 = asm.springs.origin_slopes * eff.spring_scale  # (D, 6 nc)
    B = geo.B[gi] if G > 1 else np.broadcast_to(geo.B, (D,) + geo.B.shape[1:])
    K = np.einsum("dim,di,din->dmn", B, k3, B)
    weight = np.zeros((D, 3))
    weight[:, 2] = -asm.model.powertrain.mass * eff.mass_scale * gravity
    w = np.zeros((D, n))
    w[:, :3] = weight
    u, s, vt = np.linalg.svd(K)
    cut = MECHANISM_RCOND * s[:, :1]
    nullmask = s < cut
    free = nullmask.sum(axis=1)
    valid = np.isfinite(s).all(axis=1) & (s[:, 0] > 0)
    bases = []
    for d in range(D):
        null = vt[d][nullmask[d]].T if free[d] else np.zeros((n, 0))
        if null.shape[1] and np.linalg.norm(null[:6]) > 1e-6:
            valid[d] = False  # the powertrain itself is a mechanism
        bases.append(null)
    inv_s = np.where(nullmask, 0.0, 1.0 / np.where(s == 0, 1.0, s))
    q = np.einsum("dji,dj,dkj,dk->di", vt, inv_s, u, w)  # the minimum-norm solution
    f, k, _ = asm.springs.evaluate(np.einsum("dim,dm->di", B, q))
    f, k = f * eff.spring_scale, k * eff.spring_scale
    r = w - np.einsum("dim,di->dm", B, f)
    worst = np.max(np.abs(r), axis=1)
    iterations = np.zeros(D, dtype=int)
    from .assembly import STATIC_TARGET

    for d in np.flatnonzero(valid & ~(worst <= STATIC_TARGET)):
        one = _design_assembly(asm, geo, int(gi[d]), eff.spring_scale[d], weight[d])
        q[d], iterations[d], worst[d] = carry_on_curves(one, q[d], w[d])
    e0 = np.einsum("dim,dm->di", B, q)
    f0, k0, _ = asm.springs.evaluate(e0)
    f0, k0 = f0 * eff.spring_scale, k0 * eff.spring_scale
    valid &= np.isfinite(e0).all(axis=1) & np.isfinite(f0).all(axis=1)
    converged = valid & (worst < tol.RESIDUAL_TOL)
    return BatchStatic(q, e0, f0, k0, weight, free, converged, worst, iterations, valid, bases)


def static_steps_compiled(asm: Assembly, geo: Geometry, eff: Effects, gravity: float) -> BatchStatic:
    """``static_steps`` with the compiled kernel (``compiled_static``) for every design it
    takes (no mechanism, a finite state) and ``static_steps`` itself for the others."""
    from . import compiled_static  # numba is imported only where its kernel runs

    D, n = eff.spring_scale.shape[0], asm.n
    G = geo.B.shape[0]
    weight = np.zeros((D, 3))
    weight[:, 2] = -asm.model.powertrain.mass * eff.mass_scale * gravity
    geometry_of = np.arange(D) if G > 1 else np.zeros(D, dtype=int)
    q, e0, f0, k0, worst, iterations, done = compiled_static.solve(geo.B, geometry_of, asm.springs,
                                                                   eff.spring_scale, weight)
    valid = done.copy()
    bases = [np.zeros((n, 0)) for _ in range(D)]
    out = BatchStatic(q, e0, f0, k0, weight, np.zeros(D, dtype=int), done & (worst < tol.RESIDUAL_TOL), worst,
                      iterations, valid, bases)
    rest = np.flatnonzero(~done)
    if rest.size:  # the numpy path, for those designs at once
        sub = Effects(*(getattr(eff, f)[rest] for f in ("spring_scale", "position", "rotation", "mass_scale",
                                                        "inertia_scale", "cg", "load_scale")), eff.geometry)
        sub_geo = geo if G == 1 else Geometry(*(a[rest] for a in (geo.A, geo.arm_a, geo.arm_b, geo.origins, geo.Bt,
                                                                  geo.Br, geo.B)))
        s = static_steps(asm, sub_geo, sub, gravity)
        for name in ("q", "e0", "f0", "k0", "weight", "free", "converged", "max_residual", "iterations", "valid"):
            getattr(out, name)[rest] = getattr(s, name)
        for i, d in enumerate(rest):
            bases[d] = s.free_basis[i]
    return out


class ExternalRows:
    """The loads of R rows (``kinematics.ExternalLoads`` for a batch of designs): the weight
    of each row's design, always on, plus its case's load times ``scale`` (the load
    stepping lowers it)."""

    def __init__(self, weight: np.ndarray, load: np.ndarray, n: int):
        self.base = np.zeros((len(load), n))
        self.base[:, :3] = weight
        self.load = np.zeros((len(load), n))
        self.load[:, :6] = load
        self.scale = np.ones(len(load))

    def __call__(self, rows: np.ndarray) -> np.ndarray:
        """Loads (len(rows), n), N and N m."""
        return self.base[rows] + self.scale[rows, None] * self.load[rows]


class _BatchBase:
    """What both batched kinematics share: per-row data gathered by ``rows``."""

    name = "batch"
    ill_posed = False

    def __init__(self, asm: Assembly, geo: Geometry, static: BatchStatic, eff: Effects, loads: np.ndarray,
                 design: np.ndarray):
        self.asm = asm
        self.geo = geo
        self.static = static
        self.n = asm.n
        self.nb = asm.n // 6
        self.nc = nc = len(asm.conns)
        self.design = np.asarray(design, dtype=int)  # (R,) the design of each row
        self.shared = geo.A.shape[0] == 1
        self.scale = eff.spring_scale
        self.e0 = static.e0
        self.F0 = np.einsum("dcji,dcj->dci", geo.A, static.f0[:, :3 * nc].reshape(-1, nc, 3))
        self.ext = ExternalRows(static.weight[self.design], loads, asm.n)
        self.ia = np.where(asm.body_a == GROUND, self.nb, asm.body_a)
        self.ib = np.where(asm.body_b == GROUND, self.nb, asm.body_b)
        self.moving = (1.0 - asm.fixed_arm)[None, :, None]
        self.warnings: list[str] = []
        self.slope_factor: np.ndarray | None = None  #: (6 nc,) on the slopes only (dynamic stiffness)
        # the body pairs each connection's 6 x 6 blocks land on (the ground dropped)
        self._pairs = {}
        for c in range(nc):
            for blk, (p, q) in enumerate(((self.ia[c], self.ia[c]), (self.ia[c], self.ib[c]),
                                          (self.ib[c], self.ia[c]), (self.ib[c], self.ib[c]))):
                if p < self.nb and q < self.nb:
                    self._pairs.setdefault((int(p), int(q)), []).append((blk, c))
        self.b_moving = np.flatnonzero(self.ib < self.nb)  #: connections whose side B is a body (a strut)
        # the same pairs for the sparse layout of the paper Jacobian: (aa of every connection,
        # ab, ba, bb of the b_moving ones only)
        where = {int(c): i for i, c in enumerate(self.b_moving)}
        self._sparse_pairs = {}
        for (p, q), items in self._pairs.items():
            self._sparse_pairs[(p, q)] = [(blk, c if blk == 0 else where[c]) for blk, c in items]

    def _geo(self, d: np.ndarray):
        g = self.geo
        if self.shared:
            return g.A, g.arm_a, g.arm_b, g.origins
        return g.A[d], g.arm_a[d], g.arm_b[d], g.origins[d]

    def _springs(self, e: np.ndarray, d: np.ndarray, segments: np.ndarray | None):
        springs = self.asm.springs
        if segments is None:
            f, k, _ = springs.evaluate(e)
        else:
            f, k = springs.evaluate_in(e, segments)
        s = self.scale[d]
        f, k = f * s, k * s
        if self.slope_factor is not None:  # F(e0) + s (F(e) - F(e0)): the slopes scaled about the static point
            f0 = self.static.f0[d]
            f, k = f0 + self.slope_factor * (f - f0), k * self.slope_factor
        return f, k

    def _scatter(self, ca: np.ndarray, cb: np.ndarray) -> np.ndarray:
        """Per-connection generalized forces on side A and side B (R, nc, 6) -> (R, n)."""
        R = ca.shape[0]
        out = np.zeros((R, self.nb + 1, 6))
        for c in range(self.nc):
            out[:, self.ia[c]] += ca[:, c]
            out[:, self.ib[c]] += cb[:, c]
        return out[:, :self.nb].reshape(R, self.n)

    def _assemble_jacobian(self, blocks: np.ndarray) -> np.ndarray:
        """(R, 4, nc, 6, 6) blocks (aa, ab, ba, bb) -> J (R, n, n)."""
        R = blocks.shape[0]
        J = np.zeros((R, self.nb, 6, self.nb, 6))
        for (p, q), items in self._pairs.items():
            acc = blocks[:, items[0][0], items[0][1]].copy()
            for blk, c in items[1:]:
                acc += blocks[:, blk, c]
            J[:, p, :, q, :] = acc
        return J.reshape(R, self.n, self.n)

    def _assemble_sparse(self, aa: np.ndarray, rest: tuple[np.ndarray, np.ndarray, np.ndarray]) -> np.ndarray:
        """J (R, n, n) from the aa blocks (R, nc, 6, 6) of every connection and the ab, ba, bb
        blocks (R, len(b_moving), 6, 6) of those whose side B moves."""
        R = aa.shape[0]
        arrays = (aa, *rest)
        J = np.zeros((R, self.nb, 6, self.nb, 6))
        for (p, q), items in self._sparse_pairs.items():
            acc = arrays[items[0][0]][:, items[0][1]].copy()
            for blk, c in items[1:]:
                acc += arrays[blk][:, c]
            J[:, p, :, q, :] = acc
        return J.reshape(R, self.n, self.n)

    def cg(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Powertrain CG translation (m) and rotation (rad) at x (n,)."""
        return x[:3].copy(), x[3:6].copy()


class BatchPaperKinematics(_BatchBase):
    """The paper's kinematics (``PaperKinematics``) for R rows of per-design geometry:
    unknowns are the small-angle increments from each design's static equilibrium.

    Per connection, with U_A, U_B the small-angle motions of the mount point on each side
    (eq 4), e = e0 + A (U_A - U_B) and the rotations likewise (eq 7, 14-15, 25), F = A^T f(e),
    M = A^T m(phi) (eq 8-11): side A takes -F and -(R_A x F) - U_A x (F - F0) - M, side B
    +F and (R_B x F) + U_B x (F - F0) + M, with R the Table 2 arm and U x (F - F0) the arm
    update R* = R + U acting on the increment of the reaction (eq 12-13, 19-24); the
    conventional model keeps the Table 2 arm (no U term)."""

    name = "paper"
    analytic_jacobian = True

    def _state(self, x: np.ndarray, rows: np.ndarray, segments: np.ndarray | None):
        R, nc = x.shape[0], self.nc
        d = self.design[rows]
        A, arm_a, arm_b, _ = self._geo(d)
        qp = np.concatenate([x.reshape(R, self.nb, 6), np.zeros((R, 1, 6))], axis=1)
        ta, tha, tb, thb = qp[:, self.ia, :3], qp[:, self.ia, 3:], qp[:, self.ib, :3], qp[:, self.ib, 3:]
        Ua = ta + _cross(tha, arm_a)
        Ub = tb + _cross(thb, arm_b)
        e0 = self.e0[d]
        et = e0[:, :3 * nc].reshape(R, nc, 3) + _matvec(A, Ua - Ub)
        er = e0[:, 3 * nc:].reshape(R, nc, 3) + _matvec(A, tha - thb)
        e = np.concatenate([et.reshape(R, 3 * nc), er.reshape(R, 3 * nc)], axis=1)
        f, k = self._springs(e, d, segments)
        F = _tmatvec(A, f[:, :3 * nc].reshape(R, nc, 3))
        M = _tmatvec(A, f[:, 3 * nc:].reshape(R, nc, 3))
        return d, A, arm_a, arm_b, Ua, Ub, e, F, M, k

    def segments(self, x: np.ndarray) -> np.ndarray:
        """Curve segment (0-based) of every spring at x (R, n) of rows 0..R-1."""
        return self.asm.springs.segments(self._state(x, np.arange(x.shape[0]), None)[6])

    def residual(self, x, rows, segments=None, jacobian=True):
        """Equilibrium residual (R, n), N and N m, and its analytic Jacobian (R, n, n)."""
        R, nc = x.shape[0], self.nc
        d, A, arm_a, arm_b, Ua, Ub, e, F, M, k = self._state(x, rows, segments)
        dF = F - self.F0[d]
        Uam, Ubm = self.moving * Ua, self.moving * Ub
        ca = np.concatenate([-F, -_cross(arm_a + Uam, F) + _cross(Uam, self.F0[d]) - M], axis=-1)
        cb = np.concatenate([F, _cross(arm_b + Ubm, F) - _cross(Ubm, self.F0[d]) + M], axis=-1)
        r = self._scatter(ca, cb) + self.ext(rows)
        if not jacobian:
            return r, None
        outer = A[..., :, :, None] * A[..., :, None, :]  # a_i a_i^T of the rows of A
        Kt = _congruence(A, k[:, :3 * nc].reshape(R, nc, 3), outer)  # A^T diag(k) A: dF / d(relative motion)
        Kr = _congruence(A, k[:, 3 * nc:].reshape(R, nc, 3), outer)
        arm_a = np.broadcast_to(arm_a, Ua.shape)
        KSa = _times_skew(Kt, arm_a)  # Kt [a~]
        Ra = arm_a + Uam  # the updated arm R* = R + U
        SRaKt, SRaKSa = _skew_times(Ra, Kt), _skew_times(Ra, KSa)
        SdF = skew(self.moving * dF)
        # dF/dx_A = [Kt, -Kt Sa], dF/dx_B = [-Kt, Kt Sb]; side A takes -F, -R*_A x F - M + U_A x F0
        aa = np.empty((R, nc, 6, 6))
        np.negative(Kt, out=aa[..., :3, :3])
        aa[..., :3, 3:] = KSa
        np.subtract(SdF, SRaKt, out=aa[..., 3:, :3])
        np.subtract(SRaKSa, _times_skew(SdF, arm_a), out=aa[..., 3:, 3:])
        aa[..., 3:, 3:] -= Kr
        cb = self.b_moving  # only these connections have blocks on a second body
        if not cb.size:
            return r, self._assemble_sparse(aa, ())
        Ktb, Krb, SdFb = Kt[:, cb], Kr[:, cb], SdF[:, cb]
        armb = np.broadcast_to(arm_b, Ub.shape)[:, cb]
        KSb = _times_skew(Ktb, armb)
        Rb = armb + Ubm[:, cb]
        SRbKt, SRbKSa, SRbKSb = _skew_times(Rb, Ktb), _skew_times(Rb, KSa[:, cb]), _skew_times(Rb, KSb)
        m = len(cb)
        ab, ba, bb = (np.empty((R, m, 6, 6)) for _ in range(3))
        ab[..., :3, :3] = Ktb
        np.negative(KSb, out=ab[..., :3, 3:])
        ab[..., 3:, :3] = SRaKt[:, cb]
        np.subtract(Krb, _skew_times(Ra[:, cb], KSb), out=ab[..., 3:, 3:])
        ba[..., :3, :3] = Ktb
        np.negative(KSa[:, cb], out=ba[..., :3, 3:])
        ba[..., 3:, :3] = SRbKt
        np.subtract(Krb, SRbKSa, out=ba[..., 3:, 3:])
        np.negative(Ktb, out=bb[..., :3, :3])
        bb[..., :3, 3:] = KSb
        np.negative(SRbKt, out=bb[..., 3:, :3])
        bb[..., 3:, :3] -= SdFb
        np.add(SRbKSb, _times_skew(SdFb, armb), out=bb[..., 3:, 3:])
        bb[..., 3:, 3:] -= Krb
        return r, self._assemble_sparse(aa, (ab, ba, bb))

    def states(self, X: np.ndarray, rows: np.ndarray):
        """Deflections e (R, 6 nc), reactions on the supported body F, M (R, nc, 3) (PCS, N
        and N m) and the reported range or segment (R, 6 nc) at X (R, n) of ``rows``."""
        d, A, arm_a, arm_b, Ua, Ub, e, F, M, k = self._state(X, rows, None)
        j = self.asm.springs.segments(e) + self.asm.springs.range_base
        return e, -F, -M, j


class BatchExactKinematics(_BatchBase):
    """The exact kinematics (``ExactKinematics``: finite rotations, equilibrium in the
    current configuration) for R rows of per-design geometry, with its analytic Jacobian
    (``exact_jacobian``)."""

    name = "exact"
    analytic_jacobian = True

    def __init__(self, asm: Assembly, geo: Geometry, static: BatchStatic, eff: Effects, loads: np.ndarray,
                 design: np.ndarray):
        super().__init__(asm, geo, static, eff, loads, design)
        self.ill_posed = False  # set per design by the caller (a free strut in exact kinematics)

    def _state(self, x: np.ndarray, rows: np.ndarray, segments: np.ndarray | None):
        R, nc, nb = x.shape[0], self.nc, self.nb
        d = self.design[rows]
        A, arm_a, arm_b, origins = self._geo(d)
        q = x.reshape(R, nb, 6)
        c = np.concatenate([origins + q[:, :, :3], np.zeros((R, 1, 3))], axis=1)
        Rm = np.concatenate([expmap(q[:, :, 3:]), np.broadcast_to(np.eye(3), (R, 1, 3, 3))], axis=1)
        cA, RA, cB, RB = c[:, self.ia], Rm[:, self.ia], c[:, self.ib], Rm[:, self.ib]
        la = np.einsum("rcij,rcj->rci", RA, arm_a)  # p_A - c_A
        pA = cA + la
        pB = cB + np.einsum("rcij,rcj->rci", RB, arm_b)
        RBT = np.swapaxes(RB, -1, -2)
        Q = RBT @ RA
        w = pA - pB
        e0 = self.e0[d]
        U = np.einsum("rcij,rcjk,rck->rci", A, RBT, w) + e0[:, :3 * nc].reshape(R, nc, 3)
        th = logmap(Q)
        phi = np.einsum("rcij,rcj->rci", A, th) + e0[:, 3 * nc:].reshape(R, nc, 3)
        e = np.concatenate([U.reshape(R, 3 * nc), phi.reshape(R, 3 * nc)], axis=1)
        f, k = self._springs(e, d, segments)
        RBAT = RB @ np.swapaxes(A, -1, -2)
        ft, fr = f[:, :3 * nc].reshape(R, nc, 3), f[:, 3 * nc:].reshape(R, nc, 3)
        F = np.einsum("rcij,rcj->rci", RBAT, ft)
        M = np.einsum("rcij,rcj->rci", RBAT, fr)
        return dict(d=d, A=A, arm_a=arm_a, arm_b=arm_b, q=q, RA=RA, RB=RB, RBT=RBT, la=la, pA=pA, cB=cB, w=w,
                    th=th, e=e, k=k, ft=ft, fr=fr, F=F, M=M, RBAT=RBAT)

    def segments(self, x: np.ndarray) -> np.ndarray:
        """Curve segment (0-based) of every spring at x (R, n) of rows 0..R-1."""
        return self.asm.springs.segments(self._state(x, np.arange(x.shape[0]), None)["e"])

    def residual(self, x, rows, segments=None, jacobian=True):
        """Equilibrium residual (R, n) and its analytic Jacobian (R, n, n)."""
        s = self._state(x, rows, segments)
        F, M, la, pA, cB = s["F"], s["M"], s["la"], s["pA"], s["cB"]
        lb = pA - cB
        ca = np.concatenate([-F, -cross(la, F) - M], axis=-1)
        cb = np.concatenate([F, cross(lb, F) + M], axis=-1)
        r = self._scatter(ca, cb) + self.ext(rows)
        if not jacobian:
            return r, None
        return r, self._assemble_jacobian(exact_blocks(s, self.nc, self.ia, self.ib))

    def states(self, X: np.ndarray, rows: np.ndarray):
        """Deflections, reactions (world axes) and ranges at X (R, n) of ``rows``."""
        s = self._state(X, rows, None)
        j = self.asm.springs.segments(s["e"]) + self.asm.springs.range_base
        return s["e"], -s["F"], -s["M"], j


def _left_jacobians(theta: np.ndarray) -> np.ndarray:
    """Vectorised ``rotations.left_jacobian`` for (m, 3) rotation vectors."""
    a2 = np.einsum("mi,mi->m", theta, theta)
    a = np.sqrt(a2)
    small = a < 1e-4
    safe = np.where(small, 1.0, a)
    c1 = np.where(small, 0.5 - a2 / 24.0, (1.0 - np.cos(safe)) / (safe * safe))
    c2 = np.where(small, 1.0 / 6.0 - a2 / 120.0, (safe - np.sin(safe)) / (safe ** 3))
    K = skew(theta)
    return np.eye(3) + c1[:, None, None] * K + c2[:, None, None] * (K @ K)


def _dlog_inverse(th: np.ndarray) -> np.ndarray:
    """J_l^-1 (..., 3, 3) at rotation vectors th: d(log Q) = J_l(log Q)^-1 (dQ Q^T)^v."""
    flat = th.reshape(-1, 3)
    a2 = np.einsum("mi,mi->m", flat, flat)
    a = np.sqrt(a2)
    small = a < 1e-4
    safe = np.where(small, 1.0, a)
    # J_l^-1 = I - K/2 + (1/a^2 - (1 + cos a) / (2 a sin a)) K^2
    coef = np.where(small, 1.0 / 12.0 + a2 / 720.0,
                    1.0 / (safe * safe) - (1.0 + np.cos(safe)) / (2.0 * safe * np.sin(safe)))
    K = skew(flat)
    out = np.eye(3) - 0.5 * K + coef[:, None, None] * (K @ K)
    return out.reshape(th.shape + (3,))


def exact_blocks(s: dict, nc: int, ia: np.ndarray, ib: np.ndarray) -> np.ndarray:
    """The 6 x 6 Jacobian blocks (R, 4, nc, 6, 6) (aa, ab, ba, bb) of the exact residual at
    the state ``s`` of ``BatchExactKinematics._state``.

    Variations are written as small world rotations omega = J_l(theta) dtheta of each body
    (d/dtheta = d/domega J_l).  With l_A = p_A - c_A, l_B = p_A - c_B, w = p_A - p_B and
    th = log(R_B^T R_A): dp_A = dt_A - [l_A~] omega_A, dU = A R_B^T (dt_A - [l_A~] omega_A
    - dt_B + [l_B~] omega_B), d th = J_l(th)^-1 R_B^T (omega_A - omega_B), and
    dF = R_B A^T diag(k) dU - [F~] omega_B, dM = R_B A^T diag(k_r) A d th - [M~] omega_B.
    Side A takes -F and -l_A x F - M, side B +F and l_B x F + M."""
    A, RBT, la, th, k = s["A"], s["RBT"], s["la"], s["th"], s["k"]
    F, M, RBAT, q = s["F"], s["M"], s["RBAT"], s["q"]
    R = F.shape[0]
    kt = k[:, :3 * nc].reshape(R, nc, 3)
    kr = k[:, 3 * nc:].reshape(R, nc, 3)
    lb = s["pA"] - s["cB"]
    Jl = np.concatenate([_left_jacobians(q[:, :, 3:].reshape(-1, 3)).reshape(R, -1, 3, 3),
                         np.broadcast_to(np.eye(3), (R, 1, 3, 3))], axis=1)
    JA, JB = Jl[:, ia], Jl[:, ib]
    Sla, Slb, SF, SM = skew(la), skew(lb), skew(F), skew(M)
    Tt = (RBAT * kt[..., None, :]) @ A @ RBT  # dF/d(dp)
    dF_tA, dF_wA, dF_tB, dF_wB = Tt, -Tt @ Sla, -Tt, Tt @ Slb - SF
    Tr = (RBAT * kr[..., None, :]) @ A @ _dlog_inverse(th) @ RBT
    dM_wA, dM_wB = Tr, -Tr - SM
    eye = np.broadcast_to(np.eye(3), Tt.shape)
    dmA = (-Sla @ dF_tA, -SF @ Sla - Sla @ dF_wA - dM_wA, -Sla @ dF_tB, -Sla @ dF_wB - dM_wB)
    dmB = (-SF + Slb @ dF_tA, SF @ Sla + Slb @ dF_wA + dM_wA, SF @ eye + Slb @ dF_tB, Slb @ dF_wB + dM_wB)
    blocks = np.empty((R, 4, nc, 6, 6))
    for blk, (force_sign, dm, col) in enumerate(((-1.0, dmA, 0), (-1.0, dmA, 1), (1.0, dmB, 0), (1.0, dmB, 1))):
        dFt, dFw = (dF_tA, dF_wA) if col == 0 else (dF_tB, dF_wB)
        Jc = JA if col == 0 else JB
        blocks[:, blk, :, :3, :3] = force_sign * dFt
        blocks[:, blk, :, :3, 3:] = force_sign * dFw @ Jc
        blocks[:, blk, :, 3:, :3] = dm[2 * col]
        blocks[:, blk, :, 3:, 3:] = dm[2 * col + 1] @ Jc
    return blocks


@dataclass
class DesignResults:
    """Every design solved for every load case, as arrays (D designs, K cases, nc mounts),
    in the units ``pms solve`` prints (mm, deg, N, N m).

    Attributes:
        cases: the K load case names.
        mounts: the nc reported mount names.
        converged: (D, K) the case's residual is below RESIDUAL_TOL (false for every case of
            a design whose static step failed).
        iterations: (D, K) Newton iterations (with the load stepping's, as ``pms solve``).
        max_residual: (D, K) largest equilibrium residual of the final state, N or N m.
        cg_mm, cg_deg: (D, K, 3) CG translation and rotation from the static equilibrium.
        deflection_mm, rotation_deg: (D, K, nc, 3) mount deflections in each LCS (total).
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
    """

    cases: tuple[str, ...]
    mounts: tuple[str, ...]
    converged: np.ndarray
    iterations: np.ndarray
    max_residual: np.ndarray
    cg_mm: np.ndarray
    cg_deg: np.ndarray
    deflection_mm: np.ndarray
    rotation_deg: np.ndarray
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


KINEMATICS = {"paper": BatchPaperKinematics, "exact": BatchExactKinematics}


def _rotation_maps_inverse(X: np.ndarray, nb: int) -> np.ndarray:
    """(R, nb, 3, 3): J_l(theta_b)^-1 of every body (exact kinematics' rotation map)."""
    th = X.reshape(X.shape[0], nb, 6)[:, :, 3:]
    return np.linalg.inv(_left_jacobians(th.reshape(-1, 3))).reshape(X.shape[0], nb, 3, 3)


def stiffness_at(kin: _BatchBase, X: np.ndarray, rows: np.ndarray, kinematics: str) -> np.ndarray:
    """K_T (R, n, n) at X (R, n): minus the Jacobian, its rotational columns mapped to small
    rotations about the current pose in exact kinematics (as ``SolvedSystem.tangent_stiffness``)."""
    _, J = kin.residual(X, rows, jacobian=True)
    K = -J
    if kinematics == "exact":
        nb = kin.nb
        Ti = _rotation_maps_inverse(X, nb)
        K = K.reshape(K.shape[0], kin.n, nb, 6).copy()
        K[..., 3:] = np.einsum("rmbi,rbij->rmbj", K[..., 3:], Ti)
        K = K.reshape(-1, kin.n, kin.n)
    return K


def _unstable(K: np.ndarray, bases: list, design: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Per row: the tangent stiffness has a negative eigenvalue (mechanism modes projected
    out), as ``analysis._unstable``."""
    out = np.zeros(K.shape[0], dtype=bool)
    finite = np.isfinite(K).all(axis=(1, 2))
    plain = finite & (free[design] == 0)
    if plain.any():
        from .modes import is_stable

        out[plain] = ~is_stable(K[plain])
    for i in np.flatnonzero(finite & (free[design] > 0)):
        null = bases[design[i]]
        basis = np.linalg.svd(null, full_matrices=True)[0][:, null.shape[1]:]
        from .analysis import is_unstable

        out[i] = is_unstable(basis.T @ K[i] @ basis)
    return out


def solve_designs(model: Model, options: Options, parameters: Sequence[Parameter], values: np.ndarray,
                  with_modes: bool = False) -> DesignResults:
    """Solve every design (``values`` (D, P) of ``parameters``) for every load case of
    ``model`` under ``options`` (kinematics, strut, rotational; Newton with load stepping),
    in one batch; with ``with_modes``, also the six modes of each design at its dead-weight
    point.  Row (d, k) is what ``analyse(apply_design(model, parameters, values[d]))`` gives
    for case k, to round-off."""
    asm = assemble(model, options.strut, options.rotational)
    cases = list(model.load_cases)
    K, nc, n, nb = len(cases), len(asm.conns), asm.n, asm.n // 6
    eff = effects(parameters, values, asm.conns, [s.name for s in model.struts], [c.name for c in cases])
    D = eff.spring_scale.shape[0]
    geo = geometry(asm, eff)
    static = (static_steps_compiled if options.engine == "compiled" else static_steps)(asm, geo, eff, model.gravity)
    base = np.array([np.concatenate([c.force, c.moment]) for c in cases]).reshape(K, 6)
    loads_all = (eff.load_scale[:, :, None] * base[None]).reshape(D * K, 6)
    cls = KINEMATICS[options.kinematics]
    conv = np.zeros((D, K), dtype=bool)
    iters = np.zeros((D, K), dtype=int)
    maxres = np.full((D, K), np.nan)
    X = np.full((D, K, n), np.nan)
    messages: dict = {}
    states = [np.full((D, K, 6 * nc), np.nan), np.full((D, K, nc, 3), np.nan), np.full((D, K, nc, 3), np.nan),
              np.zeros((D, K, 6 * nc), dtype=int)]
    flags = {f: np.zeros((D, K), dtype=bool) for f in ("ill_posed", "unstable", "extrapolated", "small_angle_exceeded")}
    def solve_rows(design: np.ndarray, kk: np.ndarray, rowsel: np.ndarray, singular: bool) -> None:
        """The numpy path (``solver.solve_step``, its fallbacks included) for these rows."""
        kin = cls(asm, geo, static, eff, loads_all[rowsel], design)
        R = design.size
        outs = solve_step(kin, np.zeros((R, n)), "newton", singular=singular)
        Xs = np.array([o.x for o in outs]).reshape(R, n)
        c = np.array([o.converged for o in outs], dtype=bool)
        X[design, kk] = Xs
        conv[design, kk] = c
        iters[design, kk] = [o.iterations for o in outs]
        maxres[design, kk] = [o.max_residual for o in outs]
        for i in np.flatnonzero(~c):
            messages[(int(design[i]), int(kk[i]))] = outs[i].message
        rows = np.arange(R)
        e, F, M, j = kin.states(Xs, rows)
        states[0][design, kk], states[1][design, kk], states[2][design, kk], states[3][design, kk] = e, F, M, j
        flags["extrapolated"][design, kk] = asm.springs.beyond_data(e).any(axis=1)
        turn = deg(np.linalg.norm(Xs.reshape(R, nb, 6)[:, :, 3:], axis=2).max(axis=1))
        if options.kinematics == "paper":
            flags["small_angle_exceeded"][design, kk] = turn > tol.SMALL_ANGLE_LIMIT_DEG
        else:
            flags["ill_posed"][design, kk] = static.free[design] > 0
        Kt = stiffness_at(kin, Xs, rows, options.kinematics)
        flags["unstable"][design, kk] = _unstable(Kt, static.free_basis, design, static.free) & c

    for singular in (False, True):
        dsg = np.flatnonzero(static.valid & ((static.free > 0) == singular))
        if not dsg.size or not K:
            continue
        design = np.repeat(dsg, K)
        rowsel = (design * K + np.tile(np.arange(K), dsg.size))
        kk = np.tile(np.arange(K), dsg.size)
        if options.engine == "compiled" and options.kinematics == "paper" and not singular:
            from . import compiled_paper  # numba is imported only where its kernel runs

            out = compiled_paper.solve(cls(asm, geo, static, eff, loads_all[rowsel], design))
            f = out.finished
            d, k = design[f], kk[f]
            X[d, k], conv[d, k], iters[d, k], maxres[d, k] = out.x[f], True, out.iterations[f], out.max_residual[f]
            states[0][d, k], states[1][d, k], states[2][d, k] = out.e[f], out.F[f], out.M[f]
            states[3][d, k] = out.segments[f] + asm.springs.range_base
            flags["extrapolated"][d, k], flags["unstable"][d, k] = out.extrapolated[f], out.unstable[f]
            flags["small_angle_exceeded"][d, k] = out.small_angle_exceeded[f]
            if not f.all():  # the rows the kernel leaves: the numpy path, all of them at once
                solve_rows(design[~f], kk[~f], rowsel[~f], singular)
            continue
        solve_rows(design, kk, rowsel, singular)
    e, F, M, j = states
    et, er = e[..., :3 * nc].reshape(D, K, nc, 3), e[..., 3 * nc:].reshape(D, K, nc, 3)
    res = DesignResults(tuple(c.name for c in cases), tuple(asm.names), conv, iters, maxres,
                        mm(X[..., :3]), deg(X[..., 3:6]), mm(et), deg(er), F, M,
                        j[..., :3 * nc].reshape(D, K, nc, 3), j[..., 3 * nc:].reshape(D, K, nc, 3),
                        flags["ill_posed"], flags["unstable"], flags["extrapolated"], flags["small_angle_exceeded"],
                        static.converged.copy(), messages)
    if with_modes:
        f, dom, dec = design_modes(model, asm, geo, static, eff, options.kinematics)
        res = replace(res, frequencies_Hz=f, dominant=dom, decoupling_percent=dec)
    return res


def warm_up(model: Model, options: Options, parameters: Sequence[Parameter], values: np.ndarray) -> None:
    """Compile (or load from the disk cache) the compiled engine's kernels in this process by
    solving the first design, so that worker processes started afterwards load them from the
    cache instead of each compiling them (and only this process says it is compiling).
    Nothing for the numpy engine."""
    if options.engine == "compiled" and len(values):
        solve_designs(model, options, parameters, np.asarray(values, dtype=float)[:1])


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
    kin = KINEMATICS[kinematics](asm, geo, static, eff, np.zeros((dsg.size, 6)), dsg)
    factors = np.array([x for c in asm.conns for x in c.mount.dynamic_factor[:3]]
                       + [x for c in asm.conns for x in c.mount.dynamic_factor[3:]])
    if np.any(factors != 1.0):
        kin.slope_factor = factors
    Kt = stiffness_at(kin, np.zeros((dsg.size, n)), np.arange(dsg.size), kinematics)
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


def single(asm: Assembly, static, cases: Sequence, ext) -> BatchExactKinematics:
    """``BatchExactKinematics`` of one model as it is (the static state ``static`` of
    ``assembly.static_step``, the load cases ``cases``, their loads ``ext``): what
    ``ExactKinematics`` evaluates its residual and Jacobian with."""
    nc, K = len(asm.conns), len(cases)
    eff = Effects(np.ones((1, 6 * nc)), np.zeros((1, nc, 3)), np.broadcast_to(np.eye(3), (1, nc, 3, 3)).copy(),
                  np.ones(1), np.ones(1), np.zeros((1, 3)), np.ones((1, K)), False)
    geo = geometry(asm, eff)
    e0 = np.concatenate([static.e0_t.reshape(-1), static.e0_r.reshape(-1)])[None]
    f0 = np.concatenate([static.f0_t.reshape(-1), static.f0_r.reshape(-1)])[None]
    bs = BatchStatic(static.q[None], e0, f0, np.zeros_like(e0), asm.weight[None], np.array([static.free_modes.shape[1]]),
                     np.array([static.converged]), np.array([static.max_residual]), np.array([static.iterations]),
                     np.ones(1, dtype=bool), [static.free_modes])
    loads = np.array([np.concatenate([c.force, c.moment]) for c in cases]).reshape(K, 6)
    kin = BatchExactKinematics(asm, geo, bs, eff, loads, np.zeros(K, dtype=int))
    kin.ext = ext
    return kin
