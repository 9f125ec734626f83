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

from pms_analytic.statics.assembly import Assembly, BatchStatic, Geometry
from pms_analytic.model.design import Effects
from pms_analytic.statics.paper import RowsBase, cross
from pms_analytic.model.model import GROUND
from pms_analytic.model.rotations import expmap, left_jacobian, left_jacobian_inverse, logmap, skew

_I3 = np.eye(3)
#: rows of one evaluation of the Jacobian blocks (measured: about 1.5 times faster per row at
#: 64 than at 400, whose temporaries no longer fit the cache)
JACOBIAN_ROWS = 64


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
        """Per-connection Jacobians (R, nc, 12, 12) (``exact_blocks``) -> J (R, n, n)."""
        R = blocks.shape[0]
        J = np.zeros((R, self.nb, 6, self.nb, 6))
        for (p, q), items in self._pairs.items():
            acc = None
            for blk, c in items:
                i, j = 6 * (blk // 2), 6 * (blk % 2)
                block = blocks[:, c, i : i + 6, j : j + 6]
                acc = block.copy() if acc is None else acc.__iadd__(block)
            J[:, p, :, q, :] = acc
        return J.reshape(R, self.n, self.n)

    def _state(self, x: np.ndarray, rows: np.ndarray, segments: np.ndarray | None):
        R, nc, nb = x.shape[0], self.nc, self.nb
        d = self.design[rows]
        A, arm_a, arm_b, origins = self._geo(d)
        q = x.reshape(R, nb, 6)
        c = np.zeros((R, nb + 1, 3))  # the ground: a motionless last body
        c[:, :nb] = origins + q[:, :, :3]
        Rm = np.empty((R, nb + 1, 3, 3))
        Rm[:, :nb] = expmap(q[:, :, 3:])
        Rm[:, nb] = _I3
        cA, RA, cB, RB = c[:, self.ia], Rm[:, self.ia], c[:, self.ib], Rm[:, self.ib]
        la = (RA @ arm_a[..., None])[..., 0]  # p_A - c_A
        pA = cA + la
        pB = cB + (RB @ arm_b[..., None])[..., 0]
        RBT = np.swapaxes(RB, -1, -2)
        AR = A @ RBT  # A_m R_B^T; its transpose R_B A_m^T maps the LCS forces to the world
        w = pA - pB
        e0 = self.of(self.e0, d)
        e = np.empty((R, 2, nc, 3))
        e[:, 0] = (AR @ w[..., None])[..., 0]
        th = logmap(RBT @ RA)
        e[:, 1] = (A @ th[..., None])[..., 0]
        e = e.reshape(R, 6 * nc) + e0
        f, k = self._springs(e, d, rows, segments)
        RBAT = np.swapaxes(AR, -1, -2)
        FM = RBAT @ f.reshape(R, 2, nc, 3).transpose(0, 2, 3, 1)  # (R, nc, 3, 2): F and M as columns
        F, M = FM[..., 0], FM[..., 1]
        return dict(d=d, A=A, q=q, RBT=RBT, AR=AR, la=la, pA=pA, cB=cB, th=th, e=e, k=k, F=F, M=M, RBAT=RBAT)

    def residual(self, x, rows, segments=None, jacobian=True):
        """Equilibrium residual (R, n) and its analytic Jacobian (R, n, n)."""
        s = self._state(x, rows, segments)
        F, M, la, pA, cB = s["F"], s["M"], s["la"], s["pA"], s["cB"]
        lb = pA - cB
        g = np.empty((F.shape[0], self.nc, 2, 6))  # the generalized forces on side A and side B
        g[..., 0, :3] = -F
        g[..., 1, :3] = F
        g[..., 3:] = cross(_stack2(la, lb), F[:, :, None, :])
        g[..., 0, 3:] += M
        g[..., 0, 3:] *= -1.0
        g[..., 1, 3:] += M
        r = self._scatter(g[..., 0, :], g[..., 1, :]) + self.ext(rows)  # the load and the weight at the current CG: no moment
        if not jacobian:
            return r, None
        R = x.shape[0]
        if R <= JACOBIAN_ROWS:
            return r, self._assemble_jacobian(exact_blocks(s, self.nc, self.ia, self.ib))
        J = np.empty((R, self.n, self.n))  # a few rows at a time: the blocks' temporaries stay in cache
        for lo in range(0, R, JACOBIAN_ROWS):
            part = {k: v[lo : lo + JACOBIAN_ROWS] if v.shape[0] == R else v for k, v in s.items()}
            J[lo : lo + JACOBIAN_ROWS] = self._assemble_jacobian(exact_blocks(part, self.nc, self.ia, self.ib))
        return r, J

    def states(self, X: np.ndarray, rows: np.ndarray):
        """Deflections e (R, 6 nc), reactions on the supported body F, M (R, nc, 3) (world
        axes, N and N m) and the reported range or segment (R, 6 nc) at X (R, n) of ``rows``."""
        s = self._state(X, rows, None)
        j = self.asm.springs.segments(s["e"]) + self.asm.springs.range_base
        return s["e"], -s["F"], -s["M"], j


def exact_blocks(s: dict, nc: int, ia: np.ndarray, ib: np.ndarray) -> np.ndarray:
    """The Jacobian of every connection's generalized forces (R, nc, 12, 12) at the state
    ``s`` of ``ExactKinematics._state``: rows and columns side A's 6 then side B's 6, so
    that its 6 x 6 blocks are (aa, ab / ba, bb).

    Variations are written as small world rotations omega = J_l(theta) dtheta of each body
    (d/dtheta = d/domega J_l).  With l_A = p_A - c_A, l_B = p_A - c_B, w = p_A - p_B and
    th = log(R_B^T R_A): dp_A = dt_A - [l_A~] omega_A, dU = A R_B^T (dt_A - [l_A~] omega_A
    - dt_B + [l_B~] omega_B), d th = J_l(th)^-1 R_B^T (omega_A - omega_B), and
    dF = R_B A^T diag(k) dU - [F~] omega_B, dM = R_B A^T diag(k_r) A d th - [M~] omega_B.
    Side A takes -F and -l_A x F - M, side B +F and l_B x F + M."""
    A, RBT, AR, la, th, k = s["A"], s["RBT"], s["AR"], s["la"], s["th"], s["k"]
    F, M, RBAT, q = s["F"], s["M"], s["RBAT"], s["q"]
    R = F.shape[0]
    kt = k[:, :3 * nc].reshape(R, nc, 3)
    kr = k[:, 3 * nc:].reshape(R, nc, 3)
    S = skew(np.concatenate([a[:, :, None] for a in (la, s["pA"] - s["cB"], F, M)], axis=2))  # (R, nc, 4, 3, 3)
    Sla, SF, SM = S[:, :, 0], S[:, :, 2], S[:, :, 3]
    Tt = (RBAT * kt[..., None, :]) @ AR  # dF/d(dp)
    Tr = (RBAT * kr[..., None, :]) @ A @ left_jacobian_inverse(th) @ RBT
    nb = q.shape[1]
    Jl = np.empty((R, nb + 1, 3, 3))  # the ground's: the identity
    Jl[:, :nb] = left_jacobian(q[:, :, 3:])
    Jl[:, nb] = _I3
    TS = Tt[:, :, None] @ S[:, :, :2]  # Tt [l_A~], Tt [l_B~]
    SFla = SF @ Sla
    # every omega column times J_l of its body (d/dtheta = d/domega J_l): first the ones that
    # the [l~] products below reuse, then dM's and the arms' (-[F~][l_A~] omega_A)
    wA = _stack2(-TS[:, :, 0], Tr + SFla) @ Jl[:, ia, None]
    wB = _stack2(TS[:, :, 1] - SF, Tr + SM) @ Jl[:, ib, None]
    dF = np.concatenate([Tt, wA[:, :, 0], -Tt, wB[:, :, 0]], axis=-1)  # (R, nc, 3, 12)
    lF = S[:, :, :2] @ dF[:, :, None]  # [l_A~] dF, [l_B~] dF
    # rows: the generalized forces (-F, -l_A x F - M) on A, (F, l_B x F + M) on B; columns:
    # (dt_A, omega_A, dt_B, omega_B); dM = Tr omega_A - (Tr + [M~]) omega_B, and the arms
    # at fixed F: -d l_A x F = -[F~][l_A~] omega_A on A, d l_B x F = -[F~] d l_B on B
    G = np.empty((R, nc, 12, 12))
    G[:, :, 0:3], G[:, :, 6:9] = -dF, dF
    G[:, :, 3:6], G[:, :, 9:12] = -lF[:, :, 0], lF[:, :, 1]
    G[:, :, 3:6, 3:6] -= wA[:, :, 1]
    G[:, :, 3:6, 9:12] += wB[:, :, 1]
    G[:, :, 9:12, 3:6] += wA[:, :, 1]
    G[:, :, 9:12, 9:12] -= wB[:, :, 1]
    G[:, :, 9:12, 0:3] -= SF
    G[:, :, 9:12, 6:9] += SF
    return G


def _stack2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """np.stack([a, b], axis=2) in one C call (np.stack's checks cost more than the copy here)."""
    return np.concatenate([a[:, :, None], b[:, :, None]], axis=2)


def ill_posed_warnings(free_struts: list[str]) -> list[str]:
    """Exact kinematics with a strut that no rotational stiffness holds is ill-posed
    (docs/method.md section 6): one warning per such strut (``free_struts``: their names)."""
    return [f"ILL-POSED: exact kinematics with no rotational stiffness at strut '{name}': its roll "
                "about P1P2 is held only by second-order effects and the equilibrium is not unique; "
                "this is one of many equilibria, not the answer" for name in free_struts]
