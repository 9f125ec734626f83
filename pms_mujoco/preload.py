"""The static preload (U0, phi0) from MuJoCo's own kinematics (method.md section 5, step 1).

At the reference pose (``linear.linearize``: the connection kinematics B_c from the site
Jacobians) with every spring at its slope at the origin, K = sum_c B_c^T diag(k_c) B_c, the
weight's generalized force is w = Jcom_P^T (m g_vec), and
K q = w is solved (minimum norm when a strut mode is free).  Then U0 = B_t q, phi0 = B_r q,
so the reference pose is exactly an equilibrium of the exact mount law under the weight.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from pms_analytic.model import ModelError

from .linear import Linearization, connection_kinematics, linearize  # noqa: F401  (connection_kinematics: re-exported)

MECHANISM_RCOND = 1e-10  #: singular values below this fraction of the largest are free modes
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
    """

    q: np.ndarray
    translational: np.ndarray
    rotational: np.ndarray
    stiffness: np.ndarray
    kinematics: np.ndarray
    free_modes: np.ndarray
    linearization: Linearization


def static_preload(m, site_pairs: Sequence[tuple[int, int, bool]], k_t: np.ndarray, k_r: np.ndarray,
                   powertrain_body: int, mass: float, source: str = "model") -> Preload:
    """Solve the static step at the reference pose (qpos0) of the compiled model ``m``.

    Args:
        m: MjModel (compiled; no passive callback needed).
        site_pairs: per connection (site on A, site on B, B is the world).
        k_t, k_r: (nc, 3) origin slopes, N/m and N m/rad.
        powertrain_body: MuJoCo body id of the powertrain.
        mass: powertrain mass, kg (its weight is m * m.opt.gravity at its CG).
        source: name used in error messages.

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
    e = np.einsum("cin,n->ci", B, q)
    return Preload(q, e[:, :3].copy(), e[:, 3:].copy(), K, B, null, lin)
