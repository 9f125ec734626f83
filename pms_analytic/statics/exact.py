"""The "exact" kinematics (docs/method.md section 5): finite rotations and the equilibrium of every
body in its current configuration, with the same mounts and static preload as the paper.

Unknowns x (R, n): per body the translation t of its reference point from the reference pose
(m) and its rotation vector theta (rad), c = c_ref + t, R = exp([theta~]).  The reference
pose is the Table 2 geometry (of the row's design), exactly in equilibrium under the weight
because every mount carries the static step's deflection (U0, phi0) there.

For a mount joining side A to side B (LCS fixed to B, A_m = PCS to LCS):

    U   = A_m R_B^T (p_A - p_B) + U0,   phi = A_m log(R_B^T R_A) + phi0
    F   = R_B A_m^T f(U),               M   = R_B A_m^T m(phi)

acting on A as -F at p_A and -M, on B as +F at p_A and +M; moments are taken about each
body's current reference point; the load (fixed PCS directions) and the weight act at the
current CG.  The residual is written per connection (3 x 3 blocks) and so is its analytic
Jacobian (``exact_blocks``, checked against central differences).
"""

from __future__ import annotations

import numpy as np

from pms_analytic.statics.assembly import Assembly, BatchStatic, Geometry, skew
from pms_analytic.model.design import Effects
from pms_analytic.statics.paper import RowsBase, cross
from pms_analytic.model.model import GROUND
from pms_analytic.model.rotations import expmap, left_jacobian, left_jacobian_inverse, logmap


class ExactKinematics(RowsBase):
    """Finite-rotation kinematics for R rows (designs x load cases); x holds each body's pose
    relative to its design's reference.  ``ill_posed`` when a row's design has a strut that
    no rotational stiffness holds (docs/method.md section 6)."""

    name = "exact"

    def __init__(self, asm: Assembly, geo: Geometry, static: BatchStatic, eff: Effects, loads: np.ndarray,
                 design: np.ndarray, *, tangent: np.ndarray | None = None, operating: np.ndarray | None = None):
        nb, nc = asm.n // 6, len(asm.conns)
        # side indices with the ground as an extra, motionless body at the end
        self.ia = np.where(asm.body_a == GROUND, nb, asm.body_a)
        self.ib = np.where(asm.body_b == GROUND, nb, asm.body_b)
        # the body pairs each connection's 6 x 6 blocks land on (the ground dropped)
        self._pairs: dict[tuple[int, int], list[tuple[int, int]]] = {}
        for c in range(nc):
            for blk, (p, q) in enumerate(((self.ia[c], self.ia[c]), (self.ia[c], self.ib[c]),
                                          (self.ib[c], self.ia[c]), (self.ib[c], self.ib[c]))):
                if p < nb and q < nb:
                    self._pairs.setdefault((int(p), int(q)), []).append((blk, c))
        super().__init__(asm, geo, static, eff, loads, design, tangent=tangent, operating=operating)
        self.warnings = ill_posed_warnings(self.free_struts)
        self.ill_posed = bool(self.warnings)  #: the equilibrium is not unique (docs/method.md section 6)

    def _geo(self, d: np.ndarray):
        g = self.geo
        if self.shared:
            return g.A, g.arm_a, g.arm_b, g.origins
        return g.A[d], g.arm_a[d], g.arm_b[d], g.origins[d]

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
        e0 = self.of(self.e0, d)
        U = np.einsum("rcij,rcjk,rck->rci", A, RBT, w) + e0[:, :3 * nc].reshape(-1, nc, 3)
        th = logmap(Q)
        phi = np.einsum("rcij,rcj->rci", A, th) + e0[:, 3 * nc:].reshape(-1, nc, 3)
        e = np.concatenate([U.reshape(R, 3 * nc), phi.reshape(R, 3 * nc)], axis=1)
        f, k = self._springs(e, d, rows, segments)
        RBAT = RB @ np.swapaxes(A, -1, -2)
        ft, fr = f[:, :3 * nc].reshape(R, nc, 3), f[:, 3 * nc:].reshape(R, nc, 3)
        F = np.einsum("rcij,rcj->rci", RBAT, ft)
        M = np.einsum("rcij,rcj->rci", RBAT, fr)
        return dict(d=d, A=A, arm_a=arm_a, arm_b=arm_b, q=q, RA=RA, RB=RB, RBT=RBT, la=la, pA=pA, cB=cB, w=w,
                    th=th, e=e, k=k, ft=ft, fr=fr, F=F, M=M, RBAT=RBAT)

    def residual(self, x, rows, segments=None, jacobian=True):
        """Equilibrium residual (R, n) and its analytic Jacobian (R, n, n)."""
        s = self._state(x, rows, segments)
        F, M, la, pA, cB = s["F"], s["M"], s["la"], s["pA"], s["cB"]
        lb = pA - cB
        ca = np.concatenate([-F, -cross(la, F) - M], axis=-1)
        cb = np.concatenate([F, cross(lb, F) + M], axis=-1)
        r = self._scatter(ca, cb) + self.ext(rows)  # the load and the weight at the current CG: no moment
        if not jacobian:
            return r, None
        return r, self._assemble_jacobian(exact_blocks(s, self.nc, self.ia, self.ib))

    def states(self, X: np.ndarray, rows: np.ndarray):
        """Deflections e (R, 6 nc), reactions on the supported body F, M (R, nc, 3) (world
        axes, N and N m) and the reported range or segment (R, 6 nc) at X (R, n) of ``rows``."""
        s = self._state(X, rows, None)
        j = self.asm.springs.segments(s["e"]) + self.asm.springs.range_base
        return s["e"], -s["F"], -s["M"], j


def exact_blocks(s: dict, nc: int, ia: np.ndarray, ib: np.ndarray) -> np.ndarray:
    """The 6 x 6 Jacobian blocks (R, 4, nc, 6, 6) (aa, ab, ba, bb) of the exact residual at
    the state ``s`` of ``ExactKinematics._state``.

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
    Jl = np.concatenate([left_jacobian(q[:, :, 3:]),
                         np.broadcast_to(np.eye(3), (R, 1, 3, 3))], axis=1)
    JA, JB = Jl[:, ia], Jl[:, ib]
    Sla, Slb, SF, SM = skew(la), skew(lb), skew(F), skew(M)
    Tt = (RBAT * kt[..., None, :]) @ A @ RBT  # dF/d(dp)
    dF_tA, dF_wA, dF_tB, dF_wB = Tt, -Tt @ Sla, -Tt, Tt @ Slb - SF
    Tr = (RBAT * kr[..., None, :]) @ A @ left_jacobian_inverse(th) @ RBT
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


def ill_posed_warnings(free_struts: list[str]) -> list[str]:
    """Exact kinematics with a strut that no rotational stiffness holds is ill-posed
    (docs/method.md section 6): one warning per such strut (``free_struts``: their names)."""
    return [f"ILL-POSED: exact kinematics with no rotational stiffness at strut '{name}': its roll "
                "about P1P2 is held only by second-order effects and the equilibrium is not unique; "
                "this is one of many equilibria, not the answer" for name in free_struts]
