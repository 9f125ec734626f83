"""The system in arrays: per-connection geometry, small-angle point kinematics, and the static
step (docs/method.md sections 5.1 and 7.1) that both kinematics start from.

Unknowns are stacked body by body: x[6 b : 6 b + 6] = (t, theta) of body b, b = 0 the
powertrain (at its CG, PCS) and b = j + 1 strut j (at its centre, SCS).  SI throughout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import tolerances as tol
from .curves import CurveSet
from .model import GROUND, Connection, Model, ModelError, body_origins, connections

MECHANISM_RCOND = 1e-9  #: singular values below this (relative) mark a mechanism


def skew(r: np.ndarray) -> np.ndarray:
    """[r~] of eq 6, so that [r~] v = r x v; works on (..., 3) stacks."""
    r = np.asarray(r)
    z = np.zeros(r.shape[:-1])
    x, y, w = r[..., 0], r[..., 1], r[..., 2]
    return np.stack(
        [np.stack([z, -w, y], -1), np.stack([w, z, -x], -1), np.stack([-y, x, z], -1)], -2
    )


def point_motion(r: np.ndarray, body: int, n: int) -> np.ndarray:
    """G (3, n): small-angle displacement U = t - [r~] theta of a point at arm r on ``body``
    (eq 4); zero for the ground."""
    g = np.zeros((3, n))
    if body != GROUND:
        g[:, 6 * body : 6 * body + 3] = np.eye(3)
        g[:, 6 * body + 3 : 6 * body + 6] = -skew(r)
    return g


def body_rotation(body: int, n: int) -> np.ndarray:
    """H (3, n): the rotation phi = theta of ``body`` (eq 4); zero for the ground."""
    h = np.zeros((3, n))
    if body != GROUND:
        h[:, 6 * body + 3 : 6 * body + 6] = np.eye(3)
    return h


@dataclass
class Assembly:
    """Connections of one model under one set of options, as arrays (nc connections).

    Attributes:
        model: the model.
        strut: strut model option.
        rotational: rotational set option.
        conns: the connections (model.connections).
        origins: (nb, 3) body reference points in PCS, m.
        n: number of unknowns, 6 nb.
        A: (nc, 3, 3) LCS matrices (PCS to LCS).
        body_a, body_b: (nc,) side indices (GROUND = -1).
        arm_a, arm_b: (nc, 3) mount point relative to the origin of side A / side B, m.
        fixed_arm: (nc,) 1.0 where the moment arm stays at its Table 2 value.
        springs: all 6 nc curves in one set: row 3 c + k is connection c's translational
            direction k (u, v, w), row 3 nc + 3 c + k its rotational one (the order of ``B``).
        Bt, Br: (nc, 3, n) small-angle deflection kinematics (eq 7, 14-15, 25): e = B x.
        B: (6 nc, n) Bt and Br stacked, flat.
        Ga, Gb: (nc, 3, n) small-angle motion of the mount point on side A / B (eq 4).
        weight: (3,) the powertrain weight, N.
    """

    model: Model
    strut: str
    rotational: str
    conns: list[Connection]
    origins: np.ndarray
    n: int
    A: np.ndarray
    body_a: np.ndarray
    body_b: np.ndarray
    arm_a: np.ndarray
    arm_b: np.ndarray
    fixed_arm: np.ndarray
    springs: CurveSet
    Bt: np.ndarray
    Br: np.ndarray
    B: np.ndarray
    Ga: np.ndarray
    Gb: np.ndarray
    weight: np.ndarray

    @property
    def names(self) -> list[str]:
        """Reported connection names."""
        return [c.name for c in self.conns]

    @property
    def strut_names(self) -> list[str]:
        """Names of the strut bodies (body j + 1)."""
        return [s.name for s in self.model.struts] if self.strut == "generic" else []


def assemble(model: Model, strut: str = "generic", rotational: str = "all") -> Assembly:
    """Build the arrays of ``model`` under the options (see ``model.connections``)."""
    conns = connections(model, strut, rotational)
    origins = body_origins(model, strut)
    nb = len(origins)
    n = 6 * nb
    nc = len(conns)
    A = np.array([c.mount.orientation for c in conns]).reshape(nc, 3, 3)
    ba = np.array([c.body_a for c in conns], dtype=int)
    bb = np.array([c.body_b for c in conns], dtype=int)
    arm_a = np.array([c.position - origins[c.body_a] for c in conns]).reshape(nc, 3)
    arm_b = np.array([c.position - (origins[c.body_b] if c.body_b != GROUND else 0.0) for c in conns]).reshape(nc, 3)
    Ga = np.array([point_motion(arm_a[i], ba[i], n) for i in range(nc)]).reshape(nc, 3, n)
    Gb = np.array([point_motion(arm_b[i], bb[i], n) for i in range(nc)]).reshape(nc, 3, n)
    Ha = np.array([body_rotation(ba[i], n) for i in range(nc)]).reshape(nc, 3, n)
    Hb = np.array([body_rotation(bb[i], n) for i in range(nc)]).reshape(nc, 3, n)
    Bt = A @ (Ga - Gb)  # eq 7 (ordinary mounts), eq 14-15 (strut mount 1), eq 25 (mount 2)
    Br = A @ (Ha - Hb)
    springs = CurveSet([k for c in conns for k in c.mount.translational] + [k for c in conns for k in c.mount.rotational])
    Bflat = np.concatenate([Bt.reshape(3 * nc, n), Br.reshape(3 * nc, n)])
    fixed = np.array([1.0 if c.fixed_arm else 0.0 for c in conns])
    weight = np.array([0.0, 0.0, -model.powertrain.mass * model.gravity])
    return Assembly(model, strut, rotational, conns, origins, n, A, ba, bb, arm_a, arm_b, fixed,
                    springs, Bt, Br, Bflat, Ga, Gb, weight)


@dataclass
class StaticState:
    """The dead-weight equilibrium of the static step (the weight on the mount curves, eq 4,
    fixed arms: docs/method.md sections 5.1 and 7.1).

    Attributes:
        q: (n,) body displacements under the weight alone (SI; the paper's static sag).
        e0_t: (nc, 3) static translational deflections in each LCS, m.
        e0_r: (nc, 3) static rotational deflections, rad.
        f0_t: (nc, 3) static spring forces in each LCS, on the curves: F(e0), N.
        f0_r: (nc, 3) static spring moments, N m.
        stiffness: (n, n) the tangent stiffness sum B^T diag(dF/de at e0) B of the static
            step (with every static deflection in the linear range: the paper's K of k3).
        free_modes: (n, k) orthonormal mechanism modes that only strut bodies take part in
            (set III strut roll); empty (n, 0) when there is none.
        converged: the residual of the static equilibrium is below RESIDUAL_TOL.
        max_residual: its largest equilibrium residual, N or N m.
        iterations: Newton iterations on the curves after the k3 solution (0 when every
            static deflection lies in the linear range: the paper's static step).
    """

    q: np.ndarray
    e0_t: np.ndarray
    e0_r: np.ndarray
    f0_t: np.ndarray
    f0_r: np.ndarray
    stiffness: np.ndarray
    free_modes: np.ndarray
    converged: bool = True
    max_residual: float = 0.0
    iterations: int = 0


DIRECTION_NAMES = ("translation along Xp", "translation along Yp", "translation along Zp",
                   "rotation about Xp", "rotation about Yp", "rotation about Zp")


def stiffness_matrix(asm: Assembly, k: np.ndarray) -> np.ndarray:
    """K = sum B^T diag(k) B (n, n) for slopes k (6 nc,) (N/m, N m/rad), translational rows
    first (eq 8-11 with fixed arms)."""
    k2 = k.reshape(2, -1, 3)
    return np.einsum("cin,ci,cim->nm", asm.Bt, k2[0], asm.Bt) + np.einsum("cin,ci,cim->nm", asm.Br, k2[1], asm.Br)


def static_residual(asm: Assembly, q: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The static equilibrium at q (n,): residual r = w - sum B^T F(B q) (N, N m; eq 21, 28,
    29 with fixed arms and no load), and the spring forces F and slopes dF/de (6 nc,)."""
    f, k, _ = asm.springs.evaluate(asm.B @ q)
    return w - asm.B.T @ f, f, k


def _line_step(asm: Assembly, q: np.ndarray, dq: np.ndarray, w: np.ndarray) -> float:
    """Step length along dq to the lowest potential energy: the curves never fall, so the
    energy sum int F - w.q is convex and its slope along dq, -dq . r(q + t dq), never
    decreases in t.  The full step when that slope is still <= 0 at t = 1, else its zero in
    (0, 1) by bisection."""
    def slope(t: float) -> float:
        return -float(dq @ static_residual(asm, q + t * dq, w)[0])

    if not slope(1.0) > 0.0:
        return 1.0
    lo, hi = 0.0, 1.0
    for _ in range(STATIC_BISECTIONS):
        mid = 0.5 * (lo + hi)
        if slope(mid) > 0.0:
            hi = mid
        else:
            lo = mid
    return hi if lo == 0.0 else lo


def carry_on_curves(asm: Assembly, q: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, int, float]:
    """Newton on the static equilibrium sum B^T F(B q) = w on the full curves (docs/method.md
    section 7.1), from q (the k3 solution): the tangent system K_T dq = r solved minimum-norm
    (a strut roll is free in set III), each step cut back to the energy's minimum along it
    (``_line_step``).  Stops when the residual is below ``STATIC_TARGET``, stops falling, or
    after MAX_NEWTON_ITERATIONS.  Returns (q, iterations, largest residual in N or N m)."""
    r, _, k = static_residual(asm, q, w)
    worst = float(np.max(np.abs(r)))
    best, stalled, it = worst, 0, 0
    while worst > STATIC_TARGET and it < tol.MAX_NEWTON_ITERATIONS and stalled < STATIC_STALL:
        dq = np.linalg.lstsq(stiffness_matrix(asm, k), r, rcond=MECHANISM_RCOND)[0]
        if not (np.all(np.isfinite(dq)) and float(dq @ r) > 0.0):
            break  # no descent direction: the curves cannot carry the weight any further
        q = q + _line_step(asm, q, dq, w) * dq
        it += 1
        r, _, k = static_residual(asm, q, w)
        worst = float(np.max(np.abs(r))) if np.all(np.isfinite(r)) else np.inf
        stalled = 0 if worst < best else stalled + 1
        best = min(best, worst)
    return q, it, worst


STATIC_TARGET = 1e-3 * tol.RESIDUAL_TOL  #: N, N m: the static Newton goes on to round-off below this
STATIC_STALL = 3  #: Newton steps allowed without a new lowest residual (round-off reached)
STATIC_BISECTIONS = 60  #: bisections of the line step (relative accuracy 2^-60)


def static_step(asm: Assembly) -> StaticState:
    """Solve under the weight alone (section 5, step 1, on the full curves: section 7.1).

    First the paper's step, every spring at its slope at zero (k3), K q = W; then Newton on
    the curves themselves from there (``carry_on_curves``).  Where every static deflection
    lies in the linear range, the k3 solution is already the equilibrium and is returned
    unchanged (the paper's static step exactly).  A direction of the powertrain that no mount
    resists raises ModelError naming it; a strut mechanism (set III roll) is returned in
    ``free_modes`` and solved minimum-norm.  ``converged`` says whether the residual is
    below RESIDUAL_TOL."""
    k0 = asm.springs.origin_slopes
    # K = sum B^T diag(k3) B (eq 8-11 with fixed arms), the generalized weight on the powertrain
    K = stiffness_matrix(asm, k0)
    w = np.zeros(asm.n)
    w[:3] = asm.weight
    u, s, vt = np.linalg.svd(K)
    null = vt[s < MECHANISM_RCOND * s[0]].T if s[0] > 0 else np.eye(asm.n)
    if null.shape[1]:
        pt = null[:6]  # the powertrain part of each mode
        if np.linalg.norm(pt) > 1e-6:
            v = pt[:, np.argmax(np.linalg.norm(pt, axis=0))]
            k = int(np.argmax(np.abs(v)))
            src = asm.model.source or asm.model.name
            raise ModelError(
                f"{src}: mount: the powertrain is a mechanism: no mount resists its "
                f"{DIRECTION_NAMES[k]} (the static stiffness matrix is singular)"
            )
    q = np.linalg.lstsq(K, w, rcond=MECHANISM_RCOND)[0]
    q, iterations, worst = carry_on_curves(asm, q, w)
    e0_t = np.einsum("cin,n->ci", asm.Bt, q)
    e0_r = np.einsum("cin,n->ci", asm.Br, q)
    nc = len(asm.conns)
    f, k, _ = asm.springs.evaluate(np.concatenate([e0_t.reshape(-1), e0_r.reshape(-1)]))
    f2 = f.reshape(2, nc, 3)
    return StaticState(q, e0_t, e0_r, f2[0], f2[1], stiffness_matrix(asm, k), null,
                       bool(worst < tol.RESIDUAL_TOL), worst, iterations)


def free_struts(asm: Assembly, static: StaticState) -> list[str]:
    """Names of the struts that take part in a mechanism of the static step (set III: a strut
    that no rotational stiffness holds can spin about P1P2)."""
    out = []
    for j, name in enumerate(asm.strut_names):
        block = static.free_modes[6 * (j + 1) : 6 * (j + 2)]
        if block.size and np.linalg.norm(block) > 1e-6:
            out.append(name)
    return out
