"""Kinematics: from the bodies' displacements to mount deflections, forces and the residual,
for R rows of a batch: row i is one load case of one design (``design[i]``; one model is
one design).

Both kinematics (``PaperKinematics`` here, ``exact.ExactKinematics``) offer the same small
interface (``Kinematics``), which the solver uses; unknowns are x (R, n):

- ``residual(x, rows, segments=None, jacobian=True)`` -> (r, J): the equilibrium residual of
  every body (R, n) in N and N m, and its analytic Jacobian (R, n, n), or None when not asked
  for.  ``rows`` picks the rows (design and load case) that the rows of x belong to; with
  ``segments`` (R, 6 nc) every spring is held on the given curve segment (the fixed-range
  systems of the range iteration);
- ``segments(x)``: the curve segment of every spring (R, 6 nc);
- ``states(X, rows)``: deflections, reactions and ranges for the results; ``mounts(x)`` the
  same for one row as ``MountStates``; ``slopes(X, rows)`` the springs' slopes;
- ``cg(x)``: the powertrain CG displacement (translation m, rotation rad), one row.

The springs are the model's curves seen through ``curves.scale_forces``: each design's force
factors (a study's curve scales), and, for a linearisation at operating points (modes,
frequency response), the mounts' dynamic factors on the slopes about those points
(``tangent``, ``operating``): given at construction, never changed afterwards.

``PaperKinematics`` is the reading of docs/method.md section 5 that reproduces the paper's
tables: small-angle kinematics about the Table 2 geometry on the increments from the static
equilibrium, absolute curves, and the R* = R + U arms on the increment of each reaction.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from pms_analytic.statics.assembly import Assembly, BatchStatic, Geometry, free_struts
from pms_analytic.model.curves import scale_forces
from pms_analytic.model.design import Effects
from pms_analytic.model.results import MountStates
from pms_analytic.model.rotations import skew


class Kinematics(Protocol):
    """What the solver and the pipeline need of a kinematics (see the module docstring)."""

    name: str
    asm: Assembly
    geo: Geometry
    static: BatchStatic
    eff: Effects
    design: np.ndarray
    n: int
    warnings: list[str]
    ill_posed: bool
    ext: ExternalLoads

    def residual(self, x: np.ndarray, rows: np.ndarray, segments: np.ndarray | None = None,
                 jacobian: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """Equilibrium residual r (R, n) of every body, N and N m, at unknowns x (R, n) of the
        rows ``rows``, and its Jacobian (R, n, n) or None; ``segments`` (R, 6 nc) holds the
        springs on fixed curve segments."""
        ...

    def segments(self, x: np.ndarray) -> np.ndarray:
        """Curve segment (0-based) of every spring at x (R, n) of rows 0..R-1: (R, 6 nc),
        translational springs first."""
        ...

    def states(self, X: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Deflections e (R, 6 nc), reactions on the supported body F, M (R, nc, 3) (PCS, N
        and N m) and the reported range or segment (R, 6 nc) at X (R, n) of ``rows``."""
        ...

    def slopes(self, X: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """The springs' slopes (R, 6 nc) at X (R, n) of ``rows`` (scaled as the forces)."""
        ...

    def mounts(self, x: np.ndarray, row: int = 0) -> MountStates:
        """Deflections, reactions and ranges of every connection at x (n,) of one row (SI)."""
        ...

    def cg(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Powertrain CG translation (m) and rotation (rad) at x (n,) of one row."""
        ...


class ExternalLoads:
    """The generalized loads of R rows (n per row): the weight of every body of each row's
    design (``weight`` (R, n), or (R, 3): the powertrain's alone), always fully on, plus its
    case's force and moment at the powertrain CG times its load factor ``scale`` (1 by
    default; the solver's load stepping lowers it).  No load case acts on the other bodies."""

    def __init__(self, weight: np.ndarray, load: np.ndarray, n: int):
        self.base = np.zeros((len(load), n))
        self.base[:, :weight.shape[-1]] = weight
        self.load = np.zeros((len(load), n))
        self.load[:, :6] = load
        self.scale = np.ones(len(load))
        self._one = self.base[:1] if len(load) and np.all(self.base == self.base[:1]) else None  # one weight

    def __call__(self, rows: np.ndarray) -> np.ndarray:
        """Loads (len(rows), n) of the rows ``rows``, N and N m."""
        base = self._one if self._one is not None else self.base[rows]
        return base + self.scale[rows, None] * self.load[rows]


#: the Levi-Civita symbol as a (9, 3) matrix: (a x b)_i = sum_jk eps_ijk a_j b_k = (a b^T).flat @ EPS9
EPS9 = np.zeros((9, 3))
for _i, _j, _k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    EPS9[3 * _j + _k, _i] = 1.0
    EPS9[3 * _k + _j, _i] = -1.0


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis, for stacks (..., 3): one outer product and one matmul (few
    numpy calls: cheaper than np.cross on small stacks; each component has two non-zero
    terms, so it is rounded once, whatever the batch)."""
    outer = a[..., :, None] * b[..., None, :]
    return outer.reshape(*outer.shape[:-2], 9) @ EPS9


def cross_columns(a: np.ndarray, m: np.ndarray) -> np.ndarray:
    """[a~] m: a (..., 3) crossed into every column of m (..., 3, n)."""
    outer = a[..., :, None, None] * m[..., None, :, :]  # (..., j, k, n)
    return EPS9.T @ outer.reshape(*outer.shape[:-3], 9, outer.shape[-1])


def per_row(M: np.ndarray, v: np.ndarray) -> np.ndarray:
    """M v for every row: v (R, k) and M (m, k), one map for all rows, or (R, m, k), one per
    row -> (R, m).  Row by row (a stacked product), so that a row's result does not depend on
    the other rows of the batch (a matrix product over all rows at once may round a row
    differently with the batch's size: a sweep's table would then depend on its chunks)."""
    return (M @ v[..., None])[..., 0]


class RowsBase:
    """What both kinematics share: R rows (design, load case), each row's design data
    gathered by ``rows``, the scaled springs, and the results' views."""

    name = "rows"
    ill_posed = False

    def __init__(self, asm: Assembly, geo: Geometry, static: BatchStatic, eff: Effects, loads: np.ndarray,
                 design: np.ndarray, *, tangent: np.ndarray | None = None, operating: np.ndarray | None = None):
        """``loads`` (R, 6): each row's force and moment at the CG; ``design`` (R,): its
        design.  ``tangent`` (6 nc,), or (R, 6 nc) one set per row: the slopes times these
        factors about each row's operating point ``operating`` (R, n) (default: the static
        equilibrium, x = 0)."""
        self.asm = asm
        self.geo = geo
        self.static = static
        self.eff = eff
        self.n = asm.n
        self.nb = asm.n // 6
        self.nc = len(asm.conns)
        self.design = np.asarray(design, dtype=int)
        self.shared = geo.A.shape[0] == 1  #: one geometry for every design
        self.single = static.e0.shape[0] == 1  #: one design: its arrays broadcast over the rows
        self.scale = None if np.all(eff.spring_scale == 1.0) else eff.spring_scale  #: None: no force scale
        self.e0 = static.e0
        self.ext = ExternalLoads(static.weight[self.design], loads, asm.n)
        designs = np.unique(self.design)
        self.free_struts = sorted({s for d in designs for s in free_struts(asm, static.free_basis[d])})
        self.warnings: list[str] = []
        self.tangent: np.ndarray | None = None  #: (6 nc,) or (R, 6 nc) factors on the slopes about the operating points
        self._reference: np.ndarray | None = None  #: (R, 6 nc) the forces at the operating points
        if tangent is not None:  # the springs' own forces there, then the factors about them
            X = np.zeros((len(self.design), self.n)) if operating is None else np.asarray(operating, dtype=float)
            rows = np.arange(len(X))
            self._reference = self._springs(self.states(X, rows)[0], self.design, rows, None)[0]
            self.tangent = np.asarray(tangent, dtype=float)

    def _springs(self, e: np.ndarray, d: np.ndarray, rows: np.ndarray, segments: np.ndarray | None):
        """Forces and slopes (R, 6 nc) at deflections e of rows ``rows`` (designs d)."""
        springs = self.asm.springs
        if segments is None:
            f, k, _ = springs.evaluate(e)
        else:
            f, k = springs.evaluate_in(e, segments)
        force = 1.0 if self.scale is None else self.of(self.scale, d)
        tangent = self.tangent if self.tangent is None or self.tangent.ndim == 1 else self.tangent[rows]
        return scale_forces(f, k, force, tangent, None if self._reference is None else self._reference[rows])

    def of(self, a: np.ndarray, d: np.ndarray) -> np.ndarray:
        """The rows of designs d of a per-design array a (D, ...): a itself when there is one
        design (it broadcasts), else gathered."""
        return a if self.single else a[d]

    def slopes(self, X: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """The springs' slopes (R, 6 nc) at X (R, n) of ``rows``."""
        e = self.states(X, rows)[0]
        return self._springs(e, self.design[rows], rows, None)[1]

    def states(self, X: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Deflections, reactions and ranges at X (R, n) of ``rows`` (the kinematics' own)."""
        raise NotImplementedError

    def segments(self, x: np.ndarray) -> np.ndarray:
        """Curve segment (0-based) of every spring at x (R, n) of rows 0..R-1."""
        return self.asm.springs.segments(self.states(x, np.arange(x.shape[0]))[0])

    def mounts(self, x: np.ndarray, row: int = 0) -> MountStates:
        """Deflections, reactions and ranges of every connection at x (n,) of row ``row``."""
        nc = self.nc
        e, F, M, j = (a[0] for a in self.states(np.asarray(x, dtype=float)[None], np.array([row])))
        t, r = slice(0, 3 * nc), slice(3 * nc, 6 * nc)
        return MountStates(e[t].reshape(nc, 3), e[r].reshape(nc, 3), F, M, j[t].reshape(nc, 3), j[r].reshape(nc, 3))

    def cg(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Powertrain CG translation (m) and rotation (rad) at x (n,)."""
        return x[:3].copy(), x[3:6].copy()


class PaperKinematics(RowsBase):
    """The paper's kinematics (docs/method.md section 5, "paper"); unknowns are the increments dq
    of every body from its design's static equilibrium, about the Table 2 geometry.

    The residual is written as two linear maps per geometry and one bilinear term, so that a
    batch of rows costs a handful of array operations:

        e  = e0 + B dq                          eq 4, 7, 14-15, 25 (deflections, LCS)
        f  = curve(e)                           eq 3, Table 1 (absolute curves)
        FM = (A^T f_t, A^T f_r)                 eq 8-11 (spring forces, moments in PCS)
        r  = FM P1 + (U x (F - F0)) P2 + load   eq 13, 20, 24, 21, 28, 29

    P1 applies each spring force F at its Table 2 arm R (-F and -R x F - M on side A, the
    opposite on side B); the second term adds U x (F - F0), the update of the arm to
    R* = R + U (eq 12, 19, 23) acting on the increment of the reaction only (the
    conventional strut model keeps the Table 2 arm: no U term).  The maps are one array for
    all rows when the designs share one geometry, else one per row's design.
    """

    name = "paper"

    def __init__(self, asm: Assembly, geo: Geometry, static: BatchStatic, eff: Effects, loads: np.ndarray,
                 design: np.ndarray, *, tangent: np.ndarray | None = None, operating: np.ndarray | None = None):
        nc, n, G = len(asm.conns), asm.n, geo.A.shape[0]
        AT = np.swapaxes(geo.A, -1, -2)
        self._AT = np.zeros((G, 6 * nc, 6 * nc))  # block diagonal A_i^T: LCS to PCS (eq 8-11)
        for i in range(2 * nc):
            self._AT[:, 3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = AT[:, i % nc]
        moving = (1.0 - asm.fixed_arm)[None, :, None, None]  # 0 where the arm keeps its Table 2 value
        Gm = np.concatenate([geo.Ga * moving, geo.Gb * moving], axis=1)  # (G, 2 nc, 3, n): U of each side
        self._G = Gm.reshape(G, 2, nc, 3, n)
        G_flat = Gm.reshape(G, 6 * nc, n)
        self._P1T = np.zeros((G, n, 6 * nc))
        self._P2 = np.zeros((6 * nc, n))
        for c in range(nc):
            rows_f = slice(3 * c, 3 * c + 3)
            rows_m = slice(3 * nc + 3 * c, 3 * nc + 3 * c + 3)
            for body, arm, sign, urows in ((asm.body_a[c], geo.arm_a[:, c], -1.0, rows_f),
                                           (asm.body_b[c], geo.arm_b[:, c], 1.0, rows_m)):
                if body < 0:
                    continue
                fo, mo = 6 * body, 6 * body + 3
                self._P1T[:, fo : fo + 3, rows_f] = sign * np.eye(3)  # the force on the body
                self._P1T[:, mo : mo + 3, rows_f] = sign * skew(arm)  # its moment R x F (fixed arm)
                self._P1T[:, mo : mo + 3, rows_m] = sign * np.eye(3)  # the spring moment
                self._P2[urows, mo : mo + 3] = sign * np.eye(3)  # U x (F - F0): the arm update
        self._B = geo.B
        self._BG = np.concatenate([geo.B, G_flat], axis=1)  # (G, 12 nc, n): e - e0 and U at once
        if G == 1:  # one map for every row
            self._AT, self._G, self._P1T, self._B, self._BG = (a[0] for a in (self._AT, self._G, self._P1T, self._B,
                                                                             self._BG))
        gd = np.zeros(static.f0.shape[0], dtype=int) if G == 1 else np.arange(static.f0.shape[0])
        AT_t = self._AT[..., : 3 * nc, : 3 * nc] if G == 1 else self._AT[gd, : 3 * nc, : 3 * nc]
        self._F0 = per_row(AT_t, static.f0[:, : 3 * nc]).reshape(-1, 1, nc, 3)  # (D, 1, nc, 3)
        super().__init__(asm, geo, static, eff, loads, design, tangent=tangent, operating=operating)
        self.warnings = [
            f"strut '{name}' can spin freely about P1P2 (no rotational stiffness holds it): a mechanism "
            "that carries no load; solved with a minimum-norm step (no roll)" for name in self.free_struts]

    def _maps(self, d: np.ndarray):
        """(B, A^T, P1^T, G, [B; G flat]) of rows of designs d: shared arrays, or gathered."""
        if self.shared:
            return self._B, self._AT, self._P1T, self._G, self._BG
        return self._B[d], self._AT[d], self._P1T[d], self._G[d], self._BG[d]

    def _forces(self, x: np.ndarray, rows: np.ndarray, segments: np.ndarray | None):
        nc = self.nc
        d = self.design[rows]
        B, AT, P1T, G, BG = self._maps(d)
        eU = per_row(BG, x)
        e = self.of(self.e0, d) + eU[:, : 6 * nc]  # eq 4 and 7, 14-15 (strut mount 1), 25 (mount 2)
        f, k = self._springs(e, d, rows, segments)
        return d, e, f, k, per_row(AT, f), eU[:, 6 * nc :], (B, AT, P1T, G)  # FM: eq 8-11; U: eq 12, 19, 23

    def residual(self, x, rows, segments=None, jacobian=True):
        """Equilibrium residual (R, n), N and N m, and its analytic Jacobian (R, n, n)."""
        nc, n = self.nc, self.n
        R = x.shape[0]
        d, e, f, k, FM, U, (B, AT, P1T, G) = self._forces(x, rows, segments)
        dF = FM[:, : 3 * nc].reshape(R, 1, nc, 3) - self.of(self._F0, d)
        U = U.reshape(R, 2, nc, 3)  # eq 12, 19, 23: R* - R = U
        C = cross(U, dF)
        r = per_row(P1T, FM) + per_row(self._P2.T, C.reshape(R, 6 * nc)) + self.ext(rows)  # eq 21, 28, 29
        if not jacobian:
            return r, None
        dFM = AT @ (k[:, :, None] * B)  # (R, 6 nc, n), current segments' slopes
        ddF = dFM[:, None, : 3 * nc].reshape(R, 1, nc, 3, n)
        dC = cross_columns(U, ddF) - cross_columns(dF, G)
        J = P1T @ dFM + self._P2.T @ dC.reshape(R, 6 * nc, n)
        return r, J

    def states(self, X: np.ndarray, rows: np.ndarray):
        """Deflections e (R, 6 nc), reactions on the supported body F, M (R, nc, 3) (PCS, N
        and N m) and the reported range or segment (R, 6 nc) at X (R, n) of ``rows``."""
        nc, R = self.nc, X.shape[0]
        _, e, _, _, FM, _, _ = self._forces(X, rows, None)
        j = self.asm.springs.segments(e) + self.asm.springs.range_base
        return e, -FM[:, : 3 * nc].reshape(R, nc, 3), -FM[:, 3 * nc :].reshape(R, nc, 3), j
