"""The static preload (U0, phi0) from MuJoCo's own kinematics (docs/method.md sections 5.1, 7.1).

At the reference pose (``linear.linearize``: the connection kinematics B_c from the site
Jacobians) with every spring at its slope at the origin, K = sum_c B_c^T diag(k_c) B_c, the
weight's generalized force is w = Jcom_P^T (m g_vec), and
K q = w is solved (minimum norm when a strut mode is free).  Given the curves, the weight is
then carried on the curves themselves: Newton on sum_c B_c^T f_c(B_c q) = w from that
solution (``carry_weight``, this module's own, with the curves' force and tangent).  Then
U0 = B_t q, phi0 = B_r q, so the reference pose is exactly an equilibrium of the exact mount
law under the weight.
"""

from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Sequence

import numpy as np

from pms_analytic.model.model import ModelError
from pms_analytic.model.tolerances import MECHANISM_RCOND

from pms_mujoco.linear import Linearization, connection_kinematics, linearize  # noqa: F401  (connection_kinematics: re-exported)
from pms_mujoco.tolerances import PRELOAD_CONVERGED, PRELOAD_TARGET

PRELOAD_ITERATIONS = 50  #: Newton iterations allowed on the curves
PRELOAD_BISECTIONS = 60  #: bisections of a line step
DOF_NAMES = ("translation along X", "translation along Y", "translation along Z",
             "rotation about X", "rotation about Y", "rotation about Z")


@dataclass(frozen=True)
class Preload:
    """The static step on the MuJoCo side.

    Attributes:
        q: (nv,) generalized static displacement under the weight (MuJoCo qvel space: per free
            body world translation m, body-frame rotation rad; body axes = world at reference).
        translational: (nc, 3) U0 per connection in its LCS, m.
        rotational: (nc, 3) phi0 per connection in its LCS, rad.
        stiffness: (nv, nv) K at origin slopes.
        kinematics: (nc, 6, nv) B_c.
        free_modes: (nv, k) strut-only mechanism modes (empty when none).
        linearization: B and the mass matrix at the reference pose (``linear.linearize``).
        converged: the residual of the static equilibrium on the curves is below
            PRELOAD_CONVERGED (always True for the origin-slope solve alone).
        max_residual: that residual, N or N m (0 for the origin-slope solve alone).
        iterations: Newton iterations on the curves.
    """

    q: np.ndarray
    translational: np.ndarray
    rotational: np.ndarray
    stiffness: np.ndarray
    kinematics: np.ndarray
    free_modes: np.ndarray
    linearization: Linearization
    converged: bool = True
    max_residual: float = 0.0
    iterations: int = 0


def _curve_residual(B: np.ndarray, curves, q: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """w - sum_c B_c^T f_c(B_c q) (nv,) and the tangents (nc, 6) at B_c q."""
    e = np.einsum("cin,n->ci", B, q)
    f = np.array([[cv.force(float(x)) for cv, x in zip(cs, row)] for cs, row in zip(curves, e)]).reshape(e.shape)
    k = np.array([[cv.tangent(float(x)) for cv, x in zip(cs, row)] for cs, row in zip(curves, e)]).reshape(e.shape)
    return w - np.einsum("cin,ci->n", B, f), k


def carry_weight(B: np.ndarray, curves, q: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, int, float]:
    """Newton on the static equilibrium sum_c B_c^T f_c(B_c q) = w on the curves (docs/method.md
    section 7.1), from q.  Each step solves sum_c B_c^T diag(f_c') B_c dq = r (minimum norm: a
    free strut roll) and is cut back, where it overshoots, to where the slope of the potential
    energy along it, -dq . r(q + t dq), reaches zero (it never falls in t: the curves never
    fall).  Args: B (nc, 6, nv) the connection kinematics, curves (nc, 6) the spring laws
    (m -> N, rad -> N m), q (nv,) the start, w (nv,) the weight's generalized force.  Returns
    (q, iterations, largest residual in N or N m)."""
    r, k = _curve_residual(B, curves, q, w)
    worst, it, stalled = float(np.abs(r).max()), 0, 0
    while worst > PRELOAD_TARGET and it < PRELOAD_ITERATIONS and stalled < 3:
        K = np.einsum("cin,ci,cim->nm", B, k, B)
        dq = np.linalg.lstsq(K, r, rcond=MECHANISM_RCOND)[0]
        if not (np.all(np.isfinite(dq)) and float(dq @ r) > 0.0):
            break  # no way down: the curves cannot carry the weight

        def along(t: float) -> float:
            return float(dq @ _curve_residual(B, curves, q + t * dq, w)[0])  # noqa: B023 (called in this iteration only)

        t = 1.0
        if along(1.0) < 0.0:  # overshoots: the zero of the slope in (0, 1)
            lo, hi = 0.0, 1.0
            for _ in range(PRELOAD_BISECTIONS):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if along(mid) > 0.0 else (lo, mid)
            t = lo if lo > 0.0 else hi
        q = q + t * dq
        r, k = _curve_residual(B, curves, q, w)
        new = float(np.abs(r).max()) if np.all(np.isfinite(r)) else np.inf
        stalled = 0 if new < worst else stalled + 1  # three steps without a new low: round-off
        worst, it = new, it + 1
    return q, it, worst


def static_preload(m, site_pairs: Sequence[tuple[int, int, bool]], k_t: np.ndarray, k_r: np.ndarray,
                   powertrain_body: int, mass: float, source: str = "model", curves=None,
                   others: Sequence[tuple[int, float]] = ()) -> Preload:
    """Solve the static step at the reference pose (qpos0) of the compiled model ``m``.

    Args:
        m: MjModel (compiled; no passive callback needed).
        site_pairs: per connection (site on A, site on B, B is the world).
        k_t, k_r: (nc, 3) origin slopes, N/m and N m/rad.
        powertrain_body: MuJoCo body id of the powertrain.
        mass: powertrain mass, kg (its weight is m * m.opt.gravity at its CG).
        source: name used in error messages.
        curves: per connection the six spring laws (t u v w, r u v w; SI): the weight is then
            carried on the curves (``carry_weight``); None: origin slopes only.
        others: (MuJoCo body id, mass kg) of the other bodies whose weight counts (the
            [[body]] subframes; the struts are gravity-compensated), at their centres of mass.

    Raises ModelError when the powertrain itself is a mechanism (names the free direction).
    """
    import mujoco

    d = mujoco.MjData(m)
    lin = linearize(m, site_pairs, d)
    B = lin.kinematics
    K = lin.combine(np.concatenate([np.asarray(k_t, float), np.asarray(k_r, float)], axis=1))
    jp = np.zeros((3, m.nv))
    mujoco.mj_jacBodyCom(m, d, jp, None, powertrain_body)
    w = jp.T @ (mass * np.asarray(m.opt.gravity, float))
    for body, body_mass in others:
        mujoco.mj_jacBodyCom(m, d, jp, None, body)
        w = w + jp.T @ (body_mass * np.asarray(m.opt.gravity, float))
    _, s, vt = np.linalg.svd(K)
    null = vt[s <= MECHANISM_RCOND * s[0]].T if s[0] > 0 else np.eye(m.nv)
    pt_dofs = slice(int(m.body_dofadr[powertrain_body]), int(m.body_dofadr[powertrain_body]) + 6)
    if null.shape[1]:
        pt = null[pt_dofs]
        if np.linalg.norm(pt) > 1e-6:
            v = pt[:, np.argmax(np.linalg.norm(pt, axis=0))]
            raise ModelError(
                f"{source}: mount: the powertrain is a mechanism: no mount resists its "
                f"{DOF_NAMES[int(np.argmax(np.abs(v)))]} (the static stiffness matrix is singular)")
    q = np.linalg.lstsq(K, w, rcond=MECHANISM_RCOND)[0]
    iterations, worst = 0, 0.0
    if curves is not None:
        q, iterations, worst = carry_weight(B, curves, q, w)
    e = np.einsum("cin,n->ci", B, q)
    return Preload(q, e[:, :3].copy(), e[:, 3:].copy(), K, B, null, lin, bool(worst < PRELOAD_CONVERGED), worst,
                   iterations)
