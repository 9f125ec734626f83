"""The mount law as a MuJoCo passive-force callback (docs/method.md section 5.4, "exact" kinematics).

For each connection, from MuJoCo's site frames (S = site xmat, columns u v w; S_B = R_B A^T):

    U   = S_B^T (p_A - p_B) + U0            (m, LCS)
    phi = log(S_B^T S_A) + phi0             (= A log(R_B^T R_A) + phi0, rad, LCS)
    F   = S_B f(U),  M = S_B m(phi)         (world), curves direction by direction

plus, when damping is on, a viscous force S_B diag(c) S_B^T v_rel (v_rel = velocity of p_A as
a point of A minus that of p_A as a point of B; likewise the relative angular velocity).
A receives -F at p_A and -M, B receives +F at p_A and +M (``mj_applyFT`` into
``qfrc_passive``).  The load (force and moment with fixed world = PCS directions) is applied at
the powertrain's current CG in the same callback, so that ``mj_inverse`` sees it.

The callback is process-global: ``mount_forces`` installs it only for the duration of a
``with`` block, removes it in ``finally``, refuses nesting and raises if MuJoCo calls it for
a model other than the one it was installed for.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from collections.abc import Iterator, Sequence

import numpy as np

from pms_analytic.model.curves import ScaledLaw, SpringLaw

from pms_mujoco.rotations import relative_matrix, rotvec_from_matrix
from pms_mujoco.series import MjSeries
from pms_mujoco.system import MjSystem

_ACTIVE: MountForces | None = None


def spring_law(sa: Sequence[float], sb: Sequence[float], pa: Sequence[float], pb: Sequence[float],
               curves: Sequence[SpringLaw], preload: Sequence[float], rotational: bool
               ) -> tuple[list[float], list[float], list[float], list[float]]:
    """The exact mount law for one connection in plain floats.

    Args:
        sa, sb: site frames of A and B (row-major 9, columns = LCS axes in world).
        pa, pb: site positions (world, m).
        curves: the six curves (t u v w, r u v w).
        preload: U0 (m) and phi0 (rad), 6 values.
        rotational: False when every rotational curve is zero (skips the log).

    Returns:
        (e, f, F, M): deflection (U m, phi rad) in the LCS, spring forces/moments in the LCS,
        and F, M in world axes (the action on B; A gets -F, -M).
    """
    dx, dy, dz = pa[0] - pb[0], pa[1] - pb[1], pa[2] - pb[2]
    e = [sb[0] * dx + sb[3] * dy + sb[6] * dz + preload[0],
         sb[1] * dx + sb[4] * dy + sb[7] * dz + preload[1],
         sb[2] * dx + sb[5] * dy + sb[8] * dz + preload[2]]
    if rotational:
        r = rotvec_from_matrix(relative_matrix(sb, sa))
        e += [r[0] + preload[3], r[1] + preload[4], r[2] + preload[5]]
    else:
        e += [0.0, 0.0, 0.0]  # not needed: rotational curves are zero
    f = [curves[k].force(e[k]) for k in range(6)] if rotational else \
        [curves[0].force(e[0]), curves[1].force(e[1]), curves[2].force(e[2]), 0.0, 0.0, 0.0]
    F = [sb[0] * f[0] + sb[1] * f[1] + sb[2] * f[2],
         sb[3] * f[0] + sb[4] * f[1] + sb[5] * f[2],
         sb[6] * f[0] + sb[7] * f[1] + sb[8] * f[2]]
    M = [sb[0] * f[3] + sb[1] * f[4] + sb[2] * f[5],
         sb[3] * f[3] + sb[4] * f[4] + sb[5] * f[5],
         sb[6] * f[3] + sb[7] * f[4] + sb[8] * f[5]]
    return e, f, F, M


def deflections(system: MjSystem, qpos: np.ndarray) -> np.ndarray:
    """(nc, 6) deflections (m, rad; the preload included) of every connection at ``qpos``
    (``spring_law``; the system's scratch MjData is used)."""
    import mujoco

    m, d = system.model, system.data
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    xpos, xmat = d.site_xpos.tolist(), d.site_xmat.tolist()
    return np.array([spring_law(xmat[c.site_a], xmat[c.site_b], xpos[c.site_a], xpos[c.site_b],
                                (*c.translational, *c.rotational), c.preload, True)[0]
                     for c in system.connections]).reshape(len(system.connections), 6)


def scaled_slopes(system: MjSystem, qpos: np.ndarray, factors: np.ndarray) -> MjSystem:
    """``system`` with every connection's six laws turned into ``curves.ScaledLaw`` about their
    deflections at ``qpos`` (``deflections``) by ``factors`` (nc, 6; a factor of 1 leaves
    the law as it is); a mount in series with its attachment has the factor on its own law,
    about the force the pair carries there.  The MuJoCo model is the same object (the callback accepts it)."""
    f = np.asarray(factors, dtype=float).reshape(len(system.connections), 6)
    if not np.all(np.isfinite(f) & (f > 0)):
        raise ValueError(f"slope factors must be positive and finite: {f.tolist()}")
    e = deflections(system, qpos)
    conns = []
    for i, c in enumerate(system.connections):
        laws = []
        for j, law in enumerate((*c.translational, *c.rotational)):
            s = float(f[i, j])
            if s == 1.0:
                laws.append(law)
            elif isinstance(law, MjSeries):  # the factor on the mount alone, about its own deflection
                mount = law.mount
                laws.append(MjSeries(ScaledLaw(mount, slope_factor=s, reference_force=float(law.force(e[i, j]))),
                                     law.body))
            else:
                laws.append(ScaledLaw(law, slope_factor=s, reference_force=float(law.force(e[i, j]))))
        conns.append(dataclasses.replace(c, translational=tuple(laws[:3]), rotational=tuple(laws[3:])))
    return dataclasses.replace(system, connections=tuple(conns))


class MountForces:
    """The state of an installed callback: the system, the load and the damping switch.

    A system written with ``time_domain_mounts`` has its hydraulic fluid paths here too
    (``add_fluid``: the fluid bodies are MuJoCo's own dofs); its Maxwell branches have states
    of their own, advanced by the compiled callback only (``compiled_forces``), and add no
    force here: the branches at rest, as in a static solve.

    ``force`` and ``moment`` (N, N m, world = PCS axes) may be changed between steps (e.g. a
    load ramp); ``damping`` switches the mount damping on (dynamics) or off (statics).
    """

    def __init__(self, system: MjSystem, force: Sequence[float], moment: Sequence[float], damping: bool):
        self.system = system
        self.model = system.model
        self.force = [float(x) for x in force]
        self.moment = [float(x) for x in moment]
        self.damping = damping
        self.calls = 0
        self.mujoco_warnings: list[str] = []  #: MuJoCo warnings raised inside the block
        import mujoco

        self._mj = mujoco
        self._site = int(mujoco.mjtObj.mjOBJ_SITE)
        self._pt = system.body_ids[0]
        self._conns = [
            (c.site_a, c.site_b, c.mj_body_a, c.mj_body_b,
             (*c.translational, *c.rotational), c.preload,
             not all(cv.is_zero for cv in c.rotational), c.damping, c.fluid)
            for c in system.connections
        ]

    def __call__(self, m, d) -> None:
        if m is not self.model:
            raise RuntimeError("pms mount-force callback called for a MuJoCo model it was not "
                               f"installed for (installed for '{self.system.name}')")
        self.calls += 1
        mj = self._mj
        apply = mj.mj_applyFT
        qfrc = d.qfrc_passive
        xpos = d.site_xpos.tolist()
        xmat = d.site_xmat.tolist()
        arr = np.array
        for sa_id, sb_id, ba, bb, curves, pre, rot, damp, fluid in self._conns:
            pa, sa, sb = xpos[sa_id], xmat[sa_id], xmat[sb_id]
            e, _, F, M = spring_law(sa, sb, pa, xpos[sb_id], curves, pre, rot)
            if fluid:
                F = self.add_fluid(d, fluid, e, sb, F, qfrc)
            if self.damping:
                F, M = self.add_damping(m, d, sa_id, sb_id, bb, pa, xpos[sb_id], sb, damp, F, M)
            apply(m, d, arr([-F[0], -F[1], -F[2]]), arr([-M[0], -M[1], -M[2]]), arr(pa), ba, qfrc)
            if bb != 0:
                apply(m, d, arr(F), arr(M), arr(pa), bb, qfrc)
        fl, ml = self.force, self.moment
        if fl[0] or fl[1] or fl[2] or ml[0] or ml[1] or ml[2]:
            apply(m, d, arr(fl), arr(ml), d.xipos[self._pt].copy(), self._pt, qfrc)

    def add_fluid(self, d, fluid, e, sb, F, qfrc):
        """F plus the hydraulic fluid paths (``system.FluidLink``) along their directions,
        the fluid bodies' forces into qfrc (docs/vibration.md): the main rubber's -kf e and
        k1 (e - y) on the mount, k1 (e - y) - k2 y - c_f y' on the fluid (c_f with damping),
        y = offset + (x_fluid - origin) . axis."""
        xb, qvel = d.xpos, d.qvel
        for f in fluid:
            j = f.direction
            y = f.offset + float(np.dot(xb[f.body] - f.origin, f.axis))
            along = f.k1 * (e[j] - y) - f.static_share * e[j]
            F = [F[r] + sb[3 * r + j] * along for r in range(3)]
            force = f.k1 * (e[j] - y) - f.k2 * y
            if self.damping:
                force -= f.fluid_damping * float(qvel[f.dof_adr])
            qfrc[f.dof_adr] += force
        return F

    def add_damping(self, m, d, sa_id, sb_id, bb, pa, pb, sb, c, F, M):
        """F, M plus the viscous mount force (world), relative velocity at p_A in the LCS."""
        va = np.zeros(6)
        self._mj.mj_objectVelocity(m, d, self._site, sa_id, va, 0)
        w = va.tolist()  # (rot, lin) in world axes at the site
        if bb != 0:
            vb = np.zeros(6)
            self._mj.mj_objectVelocity(m, d, self._site, sb_id, vb, 0)
            b = vb.tolist()
            rx, ry, rz = pa[0] - pb[0], pa[1] - pb[1], pa[2] - pb[2]
            # velocity of p_A as a point of B: v_B + w_B x (p_A - p_B)
            lin_b = [b[3] + b[1] * rz - b[2] * ry, b[4] + b[2] * rx - b[0] * rz, b[5] + b[0] * ry - b[1] * rx]
            rel = [w[0] - b[0], w[1] - b[1], w[2] - b[2], w[3] - lin_b[0], w[4] - lin_b[1], w[5] - lin_b[2]]
        else:
            rel = w
        # LCS components: S_B^T v
        lt = [sb[k] * rel[3] + sb[3 + k] * rel[4] + sb[6 + k] * rel[5] for k in range(3)]
        lr = [sb[k] * rel[0] + sb[3 + k] * rel[1] + sb[6 + k] * rel[2] for k in range(3)]
        ft = [c[k] * lt[k] for k in range(3)]
        fr = [c[3 + k] * lr[k] for k in range(3)]
        F = [F[r] + sb[3 * r] * ft[0] + sb[3 * r + 1] * ft[1] + sb[3 * r + 2] * ft[2] for r in range(3)]
        M = [M[r] + sb[3 * r] * fr[0] + sb[3 * r + 1] * fr[1] + sb[3 * r + 2] * fr[2] for r in range(3)]
        return F, M


def load_vector(load) -> tuple[list[float], list[float]]:
    """(force N, moment N m) from a LoadCase, a (force, moment) pair or None (no load)."""
    if load is None:
        return [0.0] * 3, [0.0] * 3
    if hasattr(load, "force") and hasattr(load, "moment"):
        force, moment = load.force, load.moment
    else:
        force, moment = load
    f = [float(x) for x in np.asarray(force, float).ravel()]
    mo = [float(x) for x in np.asarray(moment, float).ravel()]
    if len(f) != 3 or len(mo) != 3 or not all(math.isfinite(x) for x in f + mo):
        raise ValueError(f"load must be (force (3,), moment (3,)) finite: {load!r}")
    return f, mo


@contextlib.contextmanager
def mount_forces(system: MjSystem, load=None, *, damping: bool = False) -> Iterator[MountForces]:
    """Install the mount-force callback for ``system`` for the ``with`` block.

    Args:
        system: the compiled system (compile every model BEFORE entering: MuJoCo cannot
            compile while a Python passive callback is installed).
        load: (force N, moment N m) at the CG in PCS axes, or a LoadCase, or None.
        damping: apply the mount damping (dynamics); statics use False.

    The callback is removed in ``finally``, also when a step raises.  Nesting (or any other
    passive callback already installed) raises RuntimeError.  MuJoCo's warnings (e.g. an
    unstable simulation) are collected in ``mujoco_warnings`` of the yielded object instead
    of being printed and logged to MUJOCO_LOG.TXT; the previous handler is restored after.
    """
    global _ACTIVE
    import mujoco

    if _ACTIVE is not None or mujoco.get_mjcb_passive() is not None:
        holder = f" for '{_ACTIVE.system.name}'" if _ACTIVE is not None else ""
        raise RuntimeError(f"mount_forces: a MuJoCo passive callback is already installed{holder}; "
                           "nested or concurrent use is not supported")
    force, moment = load_vector(load)
    cb = MountForces(system, force, moment, damping)
    previous_warning = mujoco.get_mju_user_warning()
    _ACTIVE = cb
    try:
        mujoco.set_mju_user_warning(cb.mujoco_warnings.append)  # into cb, not MUJOCO_LOG.TXT
        mujoco.set_mjcb_passive(cb)
        yield cb
    finally:
        mujoco.set_mjcb_passive(None)
        mujoco.set_mju_user_warning(previous_warning)
        _ACTIVE = None


def compiled_supported(system: MjSystem) -> bool:
    """True when the compiled callback (``compiled_forces``) takes ``system``: every moving
    body has one free joint, child of the world (what its kernel assumes), and every law has
    a packed form (not a mount in series with its attachment, ``series.MjSeries``)."""
    import mujoco

    if any(isinstance(law, MjSeries) for c in system.connections for law in (*c.translational, *c.rotational)):
        return False
    m = system.model
    for b in system.body_ids:
        j = int(m.body_jntadr[b])
        if (int(m.body_jntnum[b]) != 1 or int(m.body_parentid[b]) != 0
                or int(m.jnt_type[j]) != int(mujoco.mjtJoint.mjJNT_FREE) or np.any(m.jnt_pos[j] != 0)):
            return False
    return True


def callback_installed() -> bool:
    """True while a MuJoCo passive callback is installed (ours or anyone's)."""
    import mujoco

    return mujoco.get_mjcb_passive() is not None
