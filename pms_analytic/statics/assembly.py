"""The system in arrays: per-connection geometry, small-angle point kinematics, and the static
step (docs/method.md sections 5.1 and 7.1) that both kinematics start from, for one model
(``Assembly``) and for the D designs of a study (``Geometry``, ``BatchStatic``: one model is
D = 1 design with no edits; ``static_step`` is that design's).

Unknowns are stacked body by body: x[6 b : 6 b + 6] = (t, theta) of body b, b = 0 the
powertrain (at its CG, PCS), b = j + 1 strut j (at its centre, SCS), then each [[body]] (a
subframe, at its CG).  Every body with a mass carries its weight at its reference point.
SI throughout.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from pms_analytic.model import tolerances as tol
from pms_analytic.model.curves import CurveSet, Series, series_slope
from pms_analytic.model.design import Effects, unedited
from pms_analytic.model.model import (GROUND, Connection, Model, ModelError, body_names, body_origins, connections,
                                      gravity_load)
from pms_analytic.model.rotations import skew
from pms_analytic.model.tolerances import MECHANISM_RCOND, STATIC_BISECTIONS, STATIC_STALL, STATIC_TARGET


def deflection_maps(A: np.ndarray, arm_a: np.ndarray, arm_b: np.ndarray, body_a: np.ndarray,
                    body_b: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The small-angle maps of G geometries (A (G, nc, 3, 3), arms (G, nc, 3)): the motion of
    each mount point on side A and side B, U = t - [r~] theta of its body (eq 4; zero for
    the ground), Ga, Gb (G, nc, 3, n), and the deflections e = B x, Bt = A (Ga - Gb) (eq 7,
    14-15 for strut mount 1, 25 for mount 2) and Br = A (theta_A - theta_B), (G, nc, 3, n)."""
    G, nc = A.shape[0], A.shape[1]
    Ga, Gb, Bt, Br = (np.zeros((G, nc, 3, n)) for _ in range(4))
    for c in range(nc):
        for body, arm, Gs, sign in ((body_a[c], arm_a[:, c], Ga, 1.0), (body_b[c], arm_b[:, c], Gb, -1.0)):
            if body == GROUND:
                continue
            o = 6 * body
            Gs[:, c, :, o:o + 3] = np.eye(3)
            Gs[:, c, :, o + 3:o + 6] = -skew(arm)
            # A (Ga - Gb) block by block (the other columns are zero): the same sums, fewer terms
            Bt[:, c, :, o:o + 3] += sign * A[:, c]
            Bt[:, c, :, o + 3:o + 6] += sign * (A[:, c] @ Gs[:, c, :, o + 3:o + 6])
            Br[:, c, :, o + 3:o + 6] += sign * A[:, c]
    return Ga, Gb, Bt, Br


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
        gravity_load: (n,) the weight of every body as generalized forces (N at each body's
            reference point, its CG; zero for a massless strut), N.
        bodies: the moving bodies' names in the order of the unknowns.
        rigid: (nb,) True for a body that must not be a mechanism (the powertrain and every
            [[body]]; a strut may spin about its axis in set III).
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
    gravity_load: np.ndarray
    bodies: list[str]
    rigid: np.ndarray

    @property
    def names(self) -> list[str]:
        """Reported connection names."""
        return [c.name for c in self.conns]

    @property
    def dynamic_factors(self) -> np.ndarray | None:
        """(6 nc,) every spring's ``dynamic_factor`` in the springs' order (the slopes' factor
        of modes and frequency responses), or None when every factor is 1."""
        f = np.array([x for c in self.conns for x in c.mount.dynamic_factor[:3]]
                     + [x for c in self.conns for x in c.mount.dynamic_factor[3:]], dtype=float)
        return f if np.any(f != 1.0) else None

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
    positions = np.array([c.position for c in conns]).reshape(1, nc, 3)
    arm_a, arm_b = (arm[0] for arm in mount_arms(positions, origins[None], ba, bb))
    Ga, Gb, Bt, Br = (m[0] for m in deflection_maps(A[None], arm_a[None], arm_b[None], ba, bb, n))
    springs = CurveSet([k for c in conns for k in c.mount.laws[:3]] + [k for c in conns for k in c.mount.laws[3:]])
    Bflat = np.concatenate([Bt.reshape(3 * nc, n), Br.reshape(3 * nc, n)])
    fixed = np.array([1.0 if c.fixed_arm else 0.0 for c in conns])
    weight = np.array([0.0, 0.0, -model.powertrain.mass * model.gravity])
    rigid = np.ones(nb, dtype=bool)
    if strut == "generic":
        rigid[1:1 + len(model.struts)] = False
    return Assembly(model, strut, rotational, conns, origins, n, A, ba, bb, arm_a, arm_b, fixed,
                    springs, Bt, Br, Bflat, Ga, Gb, weight, gravity_load(model, strut), body_names(model, strut), rigid)


def design_weights(asm: Assembly, mass_scale: np.ndarray, gravity: float) -> np.ndarray:
    """(D, n) the weight of every body of D designs as generalized forces, N: the powertrain's
    mass times each design's ``mass_scale`` (D,), the other bodies' as in the model, under
    ``gravity`` (m/s^2)."""
    base = gravity_load(asm.model, asm.strut, gravity)
    w = np.broadcast_to(base, (len(mass_scale), asm.n)).copy()
    w[:, 2] = -asm.model.powertrain.mass * np.asarray(mass_scale, dtype=float) * gravity
    return w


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
        Ga, Gb: (G, nc, 3, n) small-angle motion of the mount point on side A / B (eq 4).
    """

    A: np.ndarray
    arm_a: np.ndarray
    arm_b: np.ndarray
    origins: np.ndarray
    Bt: np.ndarray
    Br: np.ndarray
    B: np.ndarray
    Ga: np.ndarray
    Gb: np.ndarray


def mount_arms(positions: np.ndarray, origins: np.ndarray, body_a: np.ndarray,
               body_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The mount points (G, nc, 3) relative to side A's and side B's reference (G, nc, 3)
    each, m: a body's origin (``origins`` (G, nb, 3)), or the PCS origin for the ground, on
    either side."""
    G, nb = origins.shape[:2]
    pad = np.concatenate([origins, np.zeros((G, 1, 3))], axis=1)  # the ground: the PCS origin
    return (positions - pad[:, np.where(body_a == GROUND, nb, body_a)],
            positions - pad[:, np.where(body_b == GROUND, nb, body_b)])


def geometry(asm: Assembly, eff: Effects) -> Geometry:
    """The stacked geometry of the designs of ``eff`` (one shared geometry, the assembly's,
    when no design moves or turns a mount or the CG)."""
    nc, n, nb = len(asm.conns), asm.n, asm.n // 6
    if not eff.geometry:
        return Geometry(asm.A[None], asm.arm_a[None], asm.arm_b[None], asm.origins[None], asm.Bt[None],
                        asm.Br[None], asm.B[None], asm.Ga[None], asm.Gb[None])
    p0 = np.array([c.position for c in asm.conns]).reshape(1, nc, 3)
    A = eff.rotation @ asm.A[None]
    pos = p0 + eff.position - eff.cg[:, None, :]
    G = A.shape[0]
    origins = np.broadcast_to(asm.origins[None], (G, nb, 3)).copy()
    for j in range(1, nb):
        if asm.rigid[j]:  # a [[body]]: its CG stays where it is, the PCS origin moves with the powertrain's CG
            origins[:, j] -= eff.cg
            continue
        m1 = int(np.flatnonzero(asm.body_b == j)[0])  # a strut's centre: the midpoint of its two mounts
        m2 = int(np.flatnonzero(asm.body_a == j)[0])
        origins[:, j] += 0.5 * (eff.position[:, m1] + eff.position[:, m2]) - eff.cg
    arm_a, arm_b = mount_arms(pos, origins, asm.body_a, asm.body_b)
    Ga, Gb, Bt, Br = deflection_maps(A, arm_a, arm_b, asm.body_a, asm.body_b, n)
    B = np.concatenate([Bt.reshape(G, 3 * nc, n), Br.reshape(G, 3 * nc, n)], axis=1)
    return Geometry(A, arm_a, arm_b, origins, Bt, Br, B, Ga, Gb)


@dataclass
class BatchStatic:
    """The static step of D designs (``StaticState`` is one design's).

    Attributes:
        q: (D, n) body displacements under the weight alone, SI.
        e0: (D, 6 nc) static deflections (translational, then rotational), m and rad.
        f0: (D, 6 nc) static spring forces on the (scaled) curves, N and N m.
        k0: (D, 6 nc) the curves' slopes there.
        weight: (D, n) the weight of every body as generalized forces (``design_weights``;
            [:, :3] the powertrain's), N.
        free: (D,) number of mechanism modes (a set III strut roll: min-norm steps).
        converged: (D,) the static residual is below RESIDUAL_TOL.
        max_residual: (D,) that residual, N or N m.
        iterations: (D,) Newton iterations on the curves after the k3 solution.
        valid: (D,) False where the static step failed outright (a powertrain mechanism, a
            non-finite state): that design's cases are not solved (converged false).
        free_basis: per design, (n, k) orthonormal mechanism modes (k = free[d]; for a
            design whose powertrain is a mechanism, those modes).
        mechanism: (D,) the powertrain itself is a mechanism (no mount resists some
            direction of it; not valid).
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
    mechanism: np.ndarray

    def state(self, d: int, asm: Assembly, geo: Geometry) -> StaticState:
        """Design d's static step as a ``StaticState`` (its tangent stiffness K_T at e0 with
        fixed arms, ``stiffness_matrix`` on that design's geometry)."""
        nc, g = len(asm.conns), d if geo.B.shape[0] > 1 else 0
        e0, f0 = self.e0[d].reshape(2, nc, 3), self.f0[d].reshape(2, nc, 3)
        K = stiffness_matrix(replace(asm, Bt=geo.Bt[g], Br=geo.Br[g]), self.k0[d])
        return StaticState(self.q[d], e0[0], e0[1], f0[0], f0[1], K, self.free_basis[d], bool(self.converged[d]),
                           float(self.max_residual[d]), int(self.iterations[d]))


def static_steps(asm: Assembly, geo: Geometry, eff: Effects, gravity: float) -> BatchStatic:
    """Solve every design under the weight alone (section 5, step 1, on the full curves:
    section 7.1), all at once.

    First the paper's step, every spring at its slope at zero (k3), K q = W (minimum norm:
    a strut mechanism, the set III roll, takes no part); then, for a design whose k3
    solution is not an equilibrium on its curves (a static deflection outside the linear
    range), Newton on the curves themselves from there (``carry_on_curves``).  Where every
    static deflection lies in the linear range, the k3 solution is the equilibrium (the
    paper's static step exactly).  A design whose powertrain is a mechanism, or whose state
    is not finite, is marked not ``valid`` (its NaN and inf raise no warnings: they are
    reported so)."""
    with np.errstate(all="ignore"):
        return _static_steps(asm, geo, eff, gravity)


def _static_steps(asm: Assembly, geo: Geometry, eff: Effects, gravity: float) -> BatchStatic:
    D = eff.spring_scale.shape[0]
    n = asm.n
    G = geo.B.shape[0]
    gi = np.arange(D) if G > 1 else np.zeros(D, dtype=int)
    k3 = asm.springs.origin_slopes * eff.spring_scale  # (D, 6 nc)
    B = geo.B[gi] if G > 1 else np.broadcast_to(geo.B, (D,) + geo.B.shape[1:])
    K = np.einsum("dim,di,din->dmn", B, k3, B)  # eq 8-11 with fixed arms: sum B^T diag(k3) B
    w = weight = design_weights(asm, eff.mass_scale, gravity)
    u, s, vt = np.linalg.svd(K)
    cut = MECHANISM_RCOND * s[:, :1]
    nullmask = s < cut
    free = nullmask.sum(axis=1)
    valid = np.isfinite(s).all(axis=1) & (s[:, 0] > 0)
    mechanism = ~(s[:, 0] > 0)  # no stiffness at all
    bases = []
    rigid_rows = np.repeat(asm.rigid, 6)
    for d in range(D):
        null = vt[d][nullmask[d]].T if free[d] else np.zeros((n, 0))
        if null.shape[1] and np.linalg.norm(null[rigid_rows]) > 1e-6:
            mechanism[d] = True  # the powertrain (or a [[body]]) itself is a mechanism
        bases.append(null)
    valid &= ~mechanism
    inv_s = np.where(nullmask, 0.0, 1.0 / np.where(s == 0, 1.0, s))
    q = np.einsum("dji,dj,dkj,dk->di", vt, inv_s, u, w)  # the minimum-norm solution
    f, k, _ = asm.springs.evaluate(np.einsum("dim,dm->di", B, q))
    f, k = f * eff.spring_scale, k * eff.spring_scale
    r = w - np.einsum("dim,di->dm", B, f)
    worst = np.max(np.abs(r), axis=1)
    iterations = np.zeros(D, dtype=int)
    for d in map(int, np.flatnonzero(valid & ~(worst <= STATIC_TARGET))):
        g = int(gi[d])
        one = replace(asm, A=geo.A[g], Bt=geo.Bt[g], Br=geo.Br[g], B=geo.B[g], arm_a=geo.arm_a[g],
                      arm_b=geo.arm_b[g], springs=asm.springs.scaled(eff.spring_scale[d]), weight=weight[d])
        q[d], iterations[d], worst[d] = carry_on_curves(one, q[d], w[d])
    e0 = np.einsum("dim,dm->di", B, q)
    f0, k0, _ = asm.springs.evaluate(e0)
    f0, k0 = f0 * eff.spring_scale, k0 * eff.spring_scale
    valid &= np.isfinite(e0).all(axis=1) & np.isfinite(f0).all(axis=1)
    converged = valid & (worst < tol.RESIDUAL_TOL)
    return BatchStatic(q, e0, f0, k0, weight, free, converged, worst, iterations, valid, bases, mechanism)


def static_step(asm: Assembly) -> StaticState:
    """The static step of the model as it is (``static_steps`` of its one unedited design).
    A direction of the powertrain that no mount resists raises ModelError naming it; a
    static state with NaN or inf in it (e.g. from an absurd mass) raises ModelError."""
    eff = unedited(len(asm.conns), 0)
    geo = geometry(asm, eff)
    static = static_steps(asm, geo, eff, asm.model.gravity)
    check_static(asm, static)
    return static.state(0, asm, geo)


def check_static(asm: Assembly, static: BatchStatic) -> None:
    """ModelError for the first design whose static step failed outright: its powertrain is a
    mechanism (naming the direction no mount resists) or its state is not finite."""
    src = asm.model.source or asm.model.name
    nc = len(asm.conns)
    for d in np.flatnonzero(~static.valid):
        if static.mechanism[d]:
            null = static.free_basis[d]
            b = 0  # the rigid body that takes the largest part in the mechanism modes
            if null.shape[1]:
                parts = np.array([np.linalg.norm(null[6 * j:6 * j + 6]) if asm.rigid[j] else 0.0
                                  for j in range(asm.n // 6)])
                b = int(np.argmax(parts))
            pt = null[6 * b:6 * b + 6] if null.shape[1] and np.linalg.norm(null[6 * b:6 * b + 6]) > 1e-6 \
                else np.eye(asm.n)[:6]
            v = pt[:, np.argmax(np.linalg.norm(pt, axis=0))]
            k = int(np.argmax(np.abs(v)))
            what = "the powertrain" if b == 0 else f"body '{asm.bodies[b]}'"
            raise ModelError(f"{src}: mount: {what} is a mechanism: no mount resists its "
                             f"{DIRECTION_NAMES[k]} (the static stiffness matrix is singular)")
        for what, values in (("deflection", static.e0[d, :3 * nc]), ("rotation", static.e0[d, 3 * nc:]),
                             ("force", static.f0[d, :3 * nc])):
            if not np.all(np.isfinite(values)):
                raise ModelError(f"{src}: powertrain: the static step gives a non-finite {what} (NaN or inf): "
                                 "the mass, gravity or stiffness values are out of any usable range")
        raise ModelError(f"{src}: powertrain: the static step failed")


def free_struts(asm: Assembly, free_modes: np.ndarray) -> list[str]:
    """Names of the struts that take part in the mechanism modes ``free_modes`` (n, k) of a
    static step (set III: a strut that no rotational stiffness holds can spin about P1P2)."""
    out = []
    for j, name in enumerate(asm.strut_names):
        block = free_modes[6 * (j + 1) : 6 * (j + 2)]
        if block.size and np.linalg.norm(block) > 1e-6:
            out.append(name)
    return out


def series_factors(asm: Assembly, e: np.ndarray, factors: np.ndarray) -> np.ndarray:
    """(R, 6 nc) the slope factors of the springs at total deflections e (R, 6 nc): the
    mounts' dynamic ``factors`` (6 nc,), except that where a mount is in series with its
    attachment the factor acts on the mount alone, so that the pair's slope goes from
    1/(1/k_m + 1/k_b) to 1/(1/(s k_m) + 1/k_b): its factor is the ratio of the two at each
    row's own split."""
    out = np.broadcast_to(np.asarray(factors, dtype=float), e.shape).copy()
    for i, law in enumerate(asm.springs.curves):
        if not isinstance(law, Series) or factors[i] == 1.0:
            continue
        for r in range(e.shape[0]):
            em = law.split(float(e[r, i]))[0]
            km, kb = law.mount.tangent(em), law.body.tangent(float(e[r, i]) - em)
            base = series_slope(km, kb)
            out[r, i] = series_slope(factors[i] * km, kb) / base if base > 0.0 else 1.0
    return out
