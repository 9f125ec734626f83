"""The hydraulic and Maxwell mounts in MuJoCo's time domain: what the harmonic check needs
besides their forces (docs/vibration.md, "MuJoCo's time-domain mounts").

A system written with ``time_domain_mounts`` (``mjcf._time_domain_bodies``) has, per hydraulic
direction, a fluid body on a slide joint (``system.FluidLink``: k1 to the powertrain's mount
point, k2 and c_f to the ground, the static curve less k1 k2 / (k1 + k2) on the mount), and per
Maxwell direction its branches (``system.BranchLink``: spring k_i in series with a dashpot
c_i = k_i tau_i, the dashpot's state advanced each step by the compiled callback).  Here:

- ``at_rest``: the fluid bodies at rest at a pose, y = k1 / (k1 + k2) e (the fluid path then
  carries k1 k2 / (k1 + k2) e and the mount as a whole its static curve f(e));
- ``stiffening``: the linear terms the fluid paths and branches add to the stiffness and
  damping in MuJoCo's qvel space (for the stable step);
- ``branch_poles``: the poles of a linearisation with the branches' states added (the
  Python callback's linearisation holds them at rest).

Nothing here uses the frequency-domain formulas of ``pms_analytic.model.dynamic``.
"""

from __future__ import annotations

import numpy as np

from pms_mujoco.forces import deflections
from pms_mujoco.linear import connection_kinematics
from pms_mujoco.system import MjSystem, site_pairs

__all__ = ["at_rest", "stiffening", "branch_poles", "kinematics_at"]


def at_rest(system: MjSystem, qpos: np.ndarray) -> np.ndarray:
    """``qpos`` with every fluid body at rest for the mounts' deflections there (the fluid
    joints' own entries of ``qpos`` ignored): y = k1 / (k1 + k2) e."""
    q = np.array(qpos, dtype=float)
    links = [(i, f) for i, c in enumerate(system.connections) for f in c.fluid]
    if not links:
        return q
    e = deflections(system, q)
    for i, f in links:
        q[f.qpos_adr] = f.k1 / (f.k1 + f.k2) * e[i, f.direction] - f.offset
    return q


def kinematics_at(system: MjSystem, qpos: np.ndarray) -> np.ndarray:
    """B_c (nc, 6, nv) at ``qpos`` (``linear.connection_kinematics``)."""
    import mujoco

    m, d = system.model, system.data
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    return connection_kinematics(m, d, site_pairs(system))


def stiffening(system: MjSystem, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(K, C) (nv, nv): what the fluid paths and the branches add to sum_c B_c^T diag(k) B_c
    and to the damping (B (nc, 6, nv) the connections' kinematics): a fluid path
    -kf d d^T + k1 (d - f)(d - f)^T + k2 f f^T and c_f f f^T (d the direction's row of B, f the
    fluid dof), a Maxwell series sum_i k_i d d^T (its branches at high frequency)."""
    nv = system.model.nv
    K, C = np.zeros((nv, nv)), np.zeros((nv, nv))
    for i, c in enumerate(system.connections):
        for fl in c.fluid:
            d = B[i, fl.direction]
            f = np.zeros(nv)
            f[fl.dof_adr] = 1.0
            K += -fl.static_share * np.outer(d, d) + fl.k1 * np.outer(d - f, d - f) + fl.k2 * np.outer(f, f)
            C += fl.fluid_damping * np.outer(f, f)
        for br in c.branches:
            d = B[i, br.direction]
            K += sum(k for k, _ in br.branches) * np.outer(d, d)
    return K, C


def branch_poles(system: MjSystem, B: np.ndarray, K: np.ndarray, C: np.ndarray, M: np.ndarray) -> np.ndarray:
    """The eigenvalues of the linearisation (K, C, M (nv, nv), the branches at rest) with the
    Maxwell branches' dashpot states q_b added: M x'' = -K x - C x' - sum_b k_b d_b (d_b x - q_b),
    tau_b q_b' = d_b x - q_b (d_b the direction's row of B (nc, 6, nv)); all of them (the
    first-order system of size 2 nv + number of branches)."""
    rows = [(B[i, br.direction], k, tau) for i, c in enumerate(system.connections)
            for br in c.branches for k, tau in br.branches]
    nv, nb = K.shape[0], len(rows)
    n = 2 * nv + nb
    A = np.zeros((n, n))
    A[:nv, nv:2 * nv] = np.eye(nv)
    Minv = np.linalg.inv(M)
    Kt = K.copy()
    coupling = np.zeros((nv, nb))
    for b, (d, k, tau) in enumerate(rows):
        Kt += k * np.outer(d, d)
        coupling[:, b] = k * d
        A[2 * nv + b, :nv] = d / tau
        A[2 * nv + b, 2 * nv + b] = -1.0 / tau
    A[nv:2 * nv, :nv] = -Minv @ Kt
    A[nv:2 * nv, nv:2 * nv] = -Minv @ C
    A[nv:2 * nv, 2 * nv:] = Minv @ coupling
    return np.linalg.eigvals(A)
