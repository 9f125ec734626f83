"""Kinematics: from the bodies' displacements to mount deflections, forces and the residual.

Both kinematics offer the same small interface (``Kinematics``), which the solver uses.  A
kinematics object holds a batch of B load cases on one assembly; unknowns are x (B, n):

- ``residual(x, rows, segments=None, jacobian=True)`` -> (r, J): the equilibrium residual of
  every body (B, n) in N and N m, and its Jacobian (B, n, n), or None when not asked for or
  not available (the solver then differentiates numerically).  ``rows`` picks the load cases
  that the rows of x belong to; with ``segments`` (B, 6 nc) every spring is held on the given
  curve segment (the fixed-range systems of the range iteration);
- ``segments(x)``: the curve segment of every spring (B, 6 nc);
- ``mounts(x)``: the mount states for the results, for one case (x of shape (n,));
- ``cg(x)``: the powertrain CG displacement (translation m, rotation rad), one case.

``PaperKinematics`` is the reading of docs/method.md section 5 that reproduces the paper's tables:
small-angle kinematics about the Table 2 geometry on the increments from the static
equilibrium, absolute curves, and the R* = R + U arms on the increment of each reaction.
"""

from __future__ import annotations

from typing import Protocol, Sequence

import numpy as np

from .assembly import Assembly, StaticState, free_struts, skew
from .model import LoadCase
from .results import MountStates


class Kinematics(Protocol):
    """What the solver needs of a kinematics (see the module docstring)."""

    name: str
    asm: Assembly
    static: StaticState
    n: int
    warnings: list[str]
    ill_posed: bool
    ext: ExternalLoads

    def residual(self, x: np.ndarray, rows: np.ndarray, segments: np.ndarray | None = None,
                 jacobian: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """Equilibrium residual r (B, n) of every body, N and N m, at unknowns x (B, n) of the
        load cases ``rows``, and its Jacobian (B, n, n) or None; ``segments`` (B, 6 nc) holds
        the springs on fixed curve segments."""
        ...

    def segments(self, x: np.ndarray) -> np.ndarray:
        """Curve segment (0-based) of every spring at x (B, n): (B, 6 nc), translational
        springs first."""
        ...

    def mounts(self, x: np.ndarray) -> MountStates:
        """Deflections, reactions and ranges of every connection at x (n,) of one case (SI)."""
        ...

    def cg(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Powertrain CG translation (m) and rotation (rad) at x (n,) of one case."""
        ...


class ExternalLoads:
    """Generalized loads of a batch of cases (n per case): the weight, always fully on, plus
    each case's force and moment at the powertrain CG times its load factor ``scale`` (1 by
    default; the solver's load stepping lowers it).  Nothing acts on the struts (massless)."""

    def __init__(self, asm: Assembly, cases: Sequence[LoadCase]):
        self.weight = np.zeros(asm.n)
        self.weight[:3] = asm.weight
        self.load = np.zeros((len(cases), asm.n))
        for i, case in enumerate(cases):
            self.load[i, :3] = case.force
            self.load[i, 3:6] = case.moment
        self.scale = np.ones(len(cases))

    def __call__(self, rows: np.ndarray) -> np.ndarray:
        """Loads (len(rows), n) of the cases ``rows``, N and N m."""
        return self.weight + self.scale[rows, None] * self.load[rows]


#: the Levi-Civita symbol as a (9, 3) matrix: (a x b)_i = sum_jk eps_ijk a_j b_k = (a b^T).flat @ EPS9
EPS9 = np.zeros((9, 3))
for _i, _j, _k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    EPS9[3 * _j + _k, _i] = 1.0
    EPS9[3 * _k + _j, _i] = -1.0


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis, for stacks (..., 3): one outer product and one matmul (few
    numpy calls: cheaper than np.cross on small stacks)."""
    outer = a[..., :, None] * b[..., None, :]
    return outer.reshape(*outer.shape[:-2], 9) @ EPS9


def cross_columns(a: np.ndarray, m: np.ndarray) -> np.ndarray:
    """[a~] m: a (..., 3) crossed into every column of m (..., 3, n)."""
    outer = a[..., :, None, None] * m[..., None, :, :]  # (..., j, k, n)
    return EPS9.T @ outer.reshape(*outer.shape[:-3], 9, outer.shape[-1])


def spring_forces(curves, e: np.ndarray, segments: np.ndarray | None):
    """Forces and slopes of a curve set at deflections e (B, 3 nc), free or held on segments."""
    if segments is None:
        f, k, _ = curves.evaluate(e)
    else:
        f, k = curves.evaluate_in(e, segments)
    return f, k


class PaperKinematics(Kinematics):
    """The paper's kinematics (docs/method.md section 5, "paper"); unknowns are the increments dq
    of every body from the static equilibrium, about the Table 2 geometry.

    The residual is written as two constant linear maps and one bilinear term, so that a batch
    of cases costs a handful of array operations:

        e  = e0 + B dq                          eq 4, 7, 14-15, 25 (deflections, LCS)
        f  = curve(e)                           eq 3, Table 1 (absolute curves)
        FM = (A^T f_t, A^T f_r)                 eq 8-11 (spring forces, moments in PCS)
        r  = FM P1 + (U x (F - F0)) P2 + load   eq 13, 20, 24, 21, 28, 29

    P1 applies each spring force F at its Table 2 arm R (-F and -R x F - M on side A, the
    opposite on side B); the second term adds U x (F - F0), the update of the arm to
    R* = R + U (eq 12, 19, 23) acting on the increment of the reaction only.
    """

    name = "paper"
    analytic_jacobian = True
    ill_posed = False  #: the paper kinematics stay consistent with a strut mechanism (min-norm step)

    def __init__(self, asm: Assembly, static: StaticState, cases: Sequence[LoadCase]):
        self.asm = asm
        self.static = static
        self.n = n = asm.n
        self.warnings = [
            f"strut '{name}' can spin freely about P1P2 (no rotational stiffness holds it): a mechanism "
            "that carries no load; solved with a minimum-norm step (no roll)" for name in free_struts(asm, static)]
        self.ext = ExternalLoads(asm, cases)
        self.nc = nc = len(asm.conns)
        AT = np.transpose(asm.A, (0, 2, 1))
        self.AT = np.zeros((6 * nc, 6 * nc))  # block diagonal A_i^T: LCS to PCS (eq 8-11)
        for i in range(2 * nc):
            self.AT[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = AT[i % nc]
        self.e0 = np.concatenate([static.e0_t.reshape(-1), static.e0_r.reshape(-1)])
        self.F0 = (self.AT[: 3 * nc, : 3 * nc] @ static.f0_t.reshape(-1)).reshape(nc, 3)
        moving = (1.0 - asm.fixed_arm)[:, None, None]  # 0 where the arm keeps its Table 2 value
        G = np.concatenate([asm.Ga * moving, asm.Gb * moving])  # (2 nc, 3, n): U of each side
        self.G = G.reshape(2, nc, 3, n)
        self.G_flat = G.reshape(6 * nc, n)
        self.P1 = np.zeros((6 * nc, n))
        self.P2 = np.zeros((6 * nc, n))
        for c in range(nc):
            rows_f = slice(3 * c, 3 * c + 3)
            rows_m = slice(3 * nc + 3 * c, 3 * nc + 3 * c + 3)
            for body, arm, sign, urows in ((asm.body_a[c], asm.arm_a[c], -1.0, rows_f),
                                           (asm.body_b[c], asm.arm_b[c], 1.0, slice(3 * nc + 3 * c, 3 * nc + 3 * c + 3))):
                if body < 0:
                    continue
                fo, mo = 6 * body, 6 * body + 3
                self.P1[rows_f, fo : fo + 3] = sign * np.eye(3)  # the force on the body
                self.P1[rows_f, mo : mo + 3] = sign * skew(arm).T  # its moment R x F (fixed arm)
                self.P1[rows_m, mo : mo + 3] = sign * np.eye(3)  # the spring moment
                self.P2[urows, mo : mo + 3] = sign * np.eye(3)  # U x (F - F0): the arm update

    def _deflections(self, x: np.ndarray) -> np.ndarray:
        return self.e0 + x @ self.asm.B.T  # eq 4 and 7, 14-15 (strut mount 1), 25 (mount 2)

    def segments(self, x: np.ndarray) -> np.ndarray:
        return self.asm.springs.segments(self._deflections(x))

    def residual(self, x, rows, segments=None, jacobian=True):
        nc, n = self.nc, self.n
        Bn = x.shape[0]
        f, k = spring_forces(self.asm.springs, self._deflections(x), segments)
        FM = f @ self.AT.T  # eq 8-11
        dF = FM[:, : 3 * nc].reshape(Bn, 1, nc, 3) - self.F0
        U = (x @ self.G_flat.T).reshape(Bn, 2, nc, 3)  # eq 12, 19, 23: R* - R = U
        C = cross(U, dF)
        r = FM @ self.P1 + C.reshape(Bn, 6 * nc) @ self.P2 + self.ext(rows)  # eq 21, 28, 29
        if not jacobian:
            return r, None
        dFM = self.AT @ (k[:, :, None] * self.asm.B)  # (Bn, 6 nc, n), current segments' slopes
        ddF = dFM[:, None, : 3 * nc].reshape(Bn, 1, nc, 3, n)
        dC = cross_columns(U, ddF) - cross_columns(dF, self.G)
        J = self.P1.T @ dFM + self.P2.T @ dC.reshape(Bn, 6 * nc, n)
        return r, J

    def mounts(self, x: np.ndarray) -> MountStates:
        nc = self.nc
        e = self._deflections(x)
        f, _, rng = self.asm.springs.evaluate(e)
        FM = self.AT @ f
        t, rr = slice(0, 3 * nc), slice(3 * nc, 6 * nc)
        return MountStates(e[t].reshape(nc, 3), e[rr].reshape(nc, 3), -FM[t].reshape(nc, 3),
                           -FM[rr].reshape(nc, 3), rng[t].reshape(nc, 3), rng[rr].reshape(nc, 3))

    def cg(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return x[:3].copy(), x[3:6].copy()
