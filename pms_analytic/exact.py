"""The "exact" kinematics (docs/method.md section 5): finite rotations and the equilibrium of every
body in its current configuration, with the same mounts and static preload as the paper.

Unknowns x (B, n): per body the translation t of its reference point from the reference pose
(m) and its rotation vector theta (rad), c = c_ref + t, R = exp([theta~]).  The reference
pose is the Table 2 geometry, exactly in equilibrium under the weight because every mount
carries the static step's deflection (U0, phi0) there.

For a mount joining side A to side B (LCS fixed to B, A_m = PCS to LCS):

    U   = A_m R_B^T (p_A - p_B) + U0,   phi = A_m log(R_B^T R_A) + phi0
    F   = R_B A_m^T f(U),               M   = R_B A_m^T m(phi)

acting on A as -F at p_A and -M, on B as +F at p_A and +M; moments are taken about each
body's current reference point; the load (fixed PCS directions) and the weight act at the
current CG.  The Jacobian is analytic (``batch.exact_blocks``, checked against central differences).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .assembly import Assembly, StaticState, free_struts
from .kinematics import ExternalLoads, Kinematics, cross, spring_forces
from .results import MountStates
from .model import GROUND, LoadCase
from .rotations import expmap, logmap


class ExactKinematics(Kinematics):
    """Finite-rotation kinematics; x holds each body's pose relative to the reference."""

    name = "exact"
    analytic_jacobian = True  #: the Jacobian of batch.BatchExactKinematics (exact_blocks), not differences

    def __init__(self, asm: Assembly, static: StaticState, cases: Sequence[LoadCase]):
        self.asm = asm
        self.static = static
        self.n = asm.n
        self.nb = asm.n // 6
        self.nc = len(asm.conns)
        self.ext = ExternalLoads(asm, cases)
        self.e0_t, self.e0_r = static.e0_t, static.e0_r
        self.warnings = ill_posed_warnings(asm, static)
        self.ill_posed = bool(self.warnings)  #: the equilibrium is not unique (docs/method.md section 6)
        # side indices with the ground as an extra, motionless body at the end
        self.ia = np.where(asm.body_a == GROUND, self.nb, asm.body_a)
        self.ib = np.where(asm.body_b == GROUND, self.nb, asm.body_b)
        # generalized-force rows of each side (the ground's rows are dropped)
        self.scatter_a = np.zeros((self.nc, self.nb + 1))
        self.scatter_a[np.arange(self.nc), self.ia] = 1.0
        self.scatter_b = np.zeros((self.nc, self.nb + 1))
        self.scatter_b[np.arange(self.nc), self.ib] = 1.0
        from .batch import single  # the same residual with its analytic Jacobian, per connection

        self._batch = single(asm, static, cases, self.ext)

    def _poses(self, x: np.ndarray):
        """Centres (B, nb+1, 3) and rotations (B, nb+1, 3, 3), the ground last."""
        B = x.shape[0]
        q = x.reshape(B, self.nb, 6)
        c = np.concatenate([self.asm.origins + q[:, :, :3], np.zeros((B, 1, 3))], axis=1)
        R = np.concatenate([expmap(q[:, :, 3:]), np.broadcast_to(np.eye(3), (B, 1, 3, 3))], axis=1)
        return c, R

    def _springs(self, x: np.ndarray, segments=None):
        """Deflections (B, 6 nc), spring forces/moments in world axes (B, nc, 3) x 2, and the
        current mount point on side A and the side centres."""
        asm, nc = self.asm, self.nc
        c, R = self._poses(x)
        cA, RA = c[:, self.ia], R[:, self.ia]
        cB, RB = c[:, self.ib], R[:, self.ib]
        pA = cA + np.einsum("bcij,cj->bci", RA, asm.arm_a)
        pB = cB + np.einsum("bcij,cj->bci", RB, asm.arm_b)  # the ground: its fixed point
        RBT = np.swapaxes(RB, -1, -2)
        U = np.einsum("cij,bcjk,bck->bci", asm.A, RBT, pA - pB) + self.e0_t
        phi = np.einsum("cij,bcj->bci", asm.A, logmap(RBT @ RA)) + self.e0_r
        e = np.concatenate([U.reshape(-1, 3 * nc), phi.reshape(-1, 3 * nc)], axis=1)
        f, _ = spring_forces(asm.springs, e, segments)
        RBAT = RB @ np.transpose(asm.A, (0, 2, 1))  # LCS to world
        F = np.einsum("bcij,bcj->bci", RBAT, f[:, : 3 * nc].reshape(-1, nc, 3))
        M = np.einsum("bcij,bcj->bci", RBAT, f[:, 3 * nc :].reshape(-1, nc, 3))
        return e, F, M, pA, cA, cB

    def segments(self, x: np.ndarray) -> np.ndarray:
        return self.asm.springs.segments(self._springs(x)[0])

    def residual(self, x, rows, segments=None, jacobian=True):
        """The equilibrium residual (B, n) and its analytic Jacobian (B, n, n) (the batched
        kinematics' formulas, ``batch.exact_blocks``); ``_residual_reference`` is the same
        residual written on the whole system at once."""
        return self._batch.residual(x, rows, segments, jacobian)

    def _residual_reference(self, x, rows, segments=None):
        """The residual (B, n) as the module docstring writes it (for checks)."""
        _, F, M, pA, cA, cB = self._springs(x, segments)
        mA = -cross(pA - cA, F) - M  # on A: -F at p_A and -M, about A's current centre
        mB = cross(pA - cB, F) + M  # on B: +F at p_A and +M
        force = np.einsum("bci,cn->bni", -F, self.scatter_a) + np.einsum("bci,cn->bni", F, self.scatter_b)
        moment = np.einsum("bci,cn->bni", mA, self.scatter_a) + np.einsum("bci,cn->bni", mB, self.scatter_b)
        r = np.concatenate([force, moment], axis=2)[:, : self.nb].reshape(x.shape[0], self.n)
        return r + self.ext(rows)  # the load and the weight at the current CG: no moment

    def mounts(self, x: np.ndarray) -> MountStates:
        nc = self.nc
        e, F, M, *_ = self._springs(x[None])
        _, _, rng = self.asm.springs.evaluate(e[0])
        t, r = slice(0, 3 * nc), slice(3 * nc, 6 * nc)
        return MountStates(e[0, t].reshape(nc, 3), e[0, r].reshape(nc, 3), -F[0], -M[0],
                           rng[t].reshape(nc, 3), rng[r].reshape(nc, 3))

    def cg(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return x[:3].copy(), x[3:6].copy()


def ill_posed_warnings(asm: Assembly, static: StaticState) -> list[str]:
    """Exact kinematics with a strut that no rotational stiffness holds is ill-posed
    (docs/method.md section 6): one warning per such strut."""
    return [f"ILL-POSED: exact kinematics with no rotational stiffness at strut '{name}': its roll "
                "about P1P2 is held only by second-order effects and the equilibrium is not unique; "
                "this is one of many equilibria, not the answer" for name in free_struts(asm, static)]
