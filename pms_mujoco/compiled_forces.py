"""The mount-force callback compiled (numba ``cfunc``): ``forces.MountForces`` without Python.

The same physics as ``forces.spring_law`` and ``MountForces.add_damping`` (docs/method.md
section 5.4, "exact" kinematics), from the same MJCF custom data (``system.MjSystem``), in
one compiled kernel (``_evaluate``) that MuJoCo calls through a C function pointer
(``mujoco.set_mjcb_passive`` accepts a ``ctypes`` pointer), so a step runs without the
Python interpreter.  Per connection, from the site frames (S = site xmat, S_B = R_B A^T):

    U = S_B^T (p_A - p_B) + U0,  phi = log(S_B^T S_A) + phi0,  F = S_B f(U),  M = S_B m(phi)

plus, with damping, S_B diag(c) S_B^T v_rel (v_rel: p_A's velocity as a point of A minus as
a point of B; likewise the angular velocity).  The laws are evaluated from their packed
piecewise-cubic form (``curves.PackedLaws``: breakpoints, and per segment a cubic in
t = x - origin, Horner's rule; a ``curves.ScaledLaw`` with a slope factor adds F(x_ref) + s (F - F(x_ref))).

The generalized force of a world force F at a world point p and a torque M on a body with a
free joint (every moving body of a pms MJCF: one free joint, child of the world) is, in
MuJoCo's qvel space, F on the translational dofs and R^T ((p - x_body) x F + M) on the
rotational ones (R the body's rotation, x_body its origin): what ``mj_applyFT`` gives for
such a body.  The load at the CG (xipos) is F_case + s(t) Re(F e^{i w t}) with
s(t) = sin^2(pi t / 2 T_r) up to T_r and 1 after, at the stage's time d.time (as
``harmonic._staged``; no harmonic part: the case load alone).

The kernel reads MjData through its pointer: the offsets of ``time`` and of the arrays
(qvel, xpos, xmat, xipos, site_xpos, site_xmat, qfrc_passive) inside the mjData struct are
found once per process by looking for their known values in a fresh MjData
(``_data_offsets``).  The parameters live in two arrays whose addresses a module-level slot
holds while the callback is installed (``compiled_mount_forces``), with those offsets; the
compiled code finds the slot through an external symbol (``llvm.add_symbol``), so it has no
constants of the process and numba caches it on disk like the kernels.  The callback serves
the MjData it is installed for and, if given, one more (``also``: e.g. the second MjData on
which ``statics.settle`` evaluates the residual); a call for any other MjData adds nothing
and is counted, and the context raises.  The held load is ``P[MEAN:MEAN + 6]``, read on
every call: ``force`` and ``moment`` of ``CompiledMountForces`` write it in place.  tests/test_compiled_forces.py holds the kernel equal to ``MountForces`` (qfrc_passive
to round-off over random poses and velocities of the example models).

numba is imported here only, and this module only when a compiled callback is used.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
from collections.abc import Iterator

import numpy as np
import llvmlite.binding as llvm
from llvmlite import ir
from numba import carray, cfunc, njit, types
from numba.core.extending import intrinsic

from pms_analytic.model.curves import ScaledLaw

from pms_mujoco.forces import compiled_supported as supported  # where it is said (no numba there)
from pms_mujoco.forces import load_vector
from pms_mujoco.system import MjSystem

# integer parameters I: header, then per connection CONN_INTS
N_CONN, DAMPING, PT_BODY, PT_DOF, HARMONIC, N_LAWS, MAX_BP, N_RECORDS = range(8)
HEADER_INTS = 8
CONN_INTS = 8  #: site_a, site_b, body_a, dof_a, body_b (-1: world), dof_b, rotational, time-domain laws
# float parameters P: header, then per connection CONN_FLOATS, then the law tables
MEAN, HARM_RE, HARM_IM, OMEGA, RAMP = 0, 6, 12, 18, 19
HEADER_FLOATS = 20
CONN_FLOATS = 12  #: preload (6), damping (6)
_FIELDS = ("qvel", "xpos", "xmat", "xipos", "site_xpos", "site_xmat", "qfrc_passive")

# the slot: where the installed callback's parameters are, the MjData it serves (DATA, and
# DATA2 when a second one is given, else 0), and MjData's field offsets
FLOATS, INTS, DATA, CALLS, WRONG, DATA2, OFFSETS = 0, 1, 2, 3, 4, 5, 6  #: OFFSETS: time, then _FIELDS
SLOT_SIZE = OFFSETS + 1 + len(_FIELDS)
_SLOT = np.zeros(SLOT_SIZE, dtype=np.int64)
_SLOT_SYMBOL = "pms_mujoco_compiled_forces_slot"
llvm.add_symbol(_SLOT_SYMBOL, _SLOT.ctypes.data)  # the compiled code finds the slot by name: cacheable
_POINTER = None  #: the ctypes pointer of ``_passive``, once its offsets are known
_ACTIVE = None


@intrinsic
def _slot_address(typingctx):
    """The address of ``_SLOT`` (an external symbol of the compiled code, ``llvm.add_symbol``)."""
    sig = types.intp()

    def codegen(context, builder, signature, args):
        gv = builder.module.globals.get(_SLOT_SYMBOL)
        if gv is None:
            gv = ir.GlobalVariable(builder.module, ir.IntType(64), name=_SLOT_SYMBOL)
            gv.linkage = "external"
        return builder.ptrtoint(gv, context.get_value_type(types.intp))

    return sig, codegen


@intrinsic
def _address(typingctx, pointer):
    """The integer address of a void pointer."""
    sig = types.intp(types.voidptr)

    def codegen(context, builder, signature, args):
        return builder.ptrtoint(args[0], context.get_value_type(types.intp))

    return sig, codegen


@intrinsic
def _f64(typingctx, address):
    """A float64 pointer at an integer address."""
    sig = types.CPointer(types.float64)(types.intp)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.float64)))

    return sig, codegen


@intrinsic
def _i64(typingctx, address):
    """An int64 pointer at an integer address."""
    sig = types.CPointer(types.int64)(types.intp)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.int64)))

    return sig, codegen


@njit(cache=True)
def _law(P, I, law, x):
    """Force of law ``law`` at x: its segment's cubic (Horner), slope-scaled when flagged."""
    n_laws, m = I[N_LAWS], I[MAX_BP]
    nc = I[N_CONN]
    base = HEADER_FLOATS + CONN_FLOATS * nc
    bp = base + law * m
    j = 0
    for k in range(m):
        if x > P[bp + k]:
            j += 1
    org = base + n_laws * m + law * (m + 1) + j
    co = base + n_laws * m + n_laws * (m + 1) + (law * (m + 1) + j) * 4
    t = x - P[org]
    f = ((P[co] * t + P[co + 1]) * t + P[co + 2]) * t + P[co + 3]
    sc = base + n_laws * m + n_laws * (m + 1) + n_laws * (m + 1) * 4 + 3 * law
    if P[sc] != 0.0:
        f = P[sc + 2] + P[sc + 1] * (f - P[sc + 2])
    return f


@njit(cache=True)
def _rotvec(r00, r01, r02, r10, r11, r12, r20, r21, r22):
    """log of a rotation matrix as a rotation vector (``rotations.rotvec_from_matrix``)."""
    tr = r00 + r11 + r22
    if tr >= r00 and tr >= r11 and tr >= r22:
        s = 2.0 * math.sqrt(max(1.0 + tr, 0.0))
        w, x, y, z = 0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s
    elif r00 >= r11 and r00 >= r22:
        s = 2.0 * math.sqrt(max(1.0 + r00 - r11 - r22, 0.0))
        w, x, y, z = (r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s
    elif r11 >= r22:
        s = 2.0 * math.sqrt(max(1.0 + r11 - r00 - r22, 0.0))
        w, x, y, z = (r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s
    else:
        s = 2.0 * math.sqrt(max(1.0 + r22 - r00 - r11, 0.0))
        w, x, y, z = (r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    sn = math.sqrt(x * x + y * y + z * z)
    if sn < 1e-300:
        return 0.0, 0.0, 0.0
    f = 2.0 * math.atan2(sn, w) / sn
    return f * x, f * y, f * z


@njit(cache=True)
def _apply(xpos, xmat, qfrc, body, dof, fx, fy, fz, mx, my, mz, px, py, pz):
    """Add a world force (fx, fy, fz) at world point p and a torque m on a free body into
    qfrc: F on the translational dofs, R^T ((p - x_body) x F + M) on the rotational ones."""
    rx, ry, rz = px - xpos[3 * body], py - xpos[3 * body + 1], pz - xpos[3 * body + 2]
    tx = ry * fz - rz * fy + mx
    ty = rz * fx - rx * fz + my
    tz = rx * fy - ry * fx + mz
    r = 9 * body
    qfrc[dof] += fx
    qfrc[dof + 1] += fy
    qfrc[dof + 2] += fz
    qfrc[dof + 3] += xmat[r] * tx + xmat[r + 3] * ty + xmat[r + 6] * tz
    qfrc[dof + 4] += xmat[r + 1] * tx + xmat[r + 4] * ty + xmat[r + 7] * tz
    qfrc[dof + 5] += xmat[r + 2] * tx + xmat[r + 5] * ty + xmat[r + 8] * tz


@njit(cache=True)
def _point_velocity(qvel, xpos, xmat, body, dof, px, py, pz):
    """(angular, linear) world velocity of the point p as a point of the free body."""
    r = 9 * body
    a, b, c = qvel[dof + 3], qvel[dof + 4], qvel[dof + 5]
    wx = xmat[r] * a + xmat[r + 1] * b + xmat[r + 2] * c
    wy = xmat[r + 3] * a + xmat[r + 4] * b + xmat[r + 5] * c
    wz = xmat[r + 6] * a + xmat[r + 7] * b + xmat[r + 8] * c
    dx, dy, dz = px - xpos[3 * body], py - xpos[3 * body + 1], pz - xpos[3 * body + 2]
    return (wx, wy, wz, qvel[dof] + wy * dz - wz * dy, qvel[dof + 1] + wz * dx - wx * dz,
            qvel[dof + 2] + wx * dy - wy * dx)


# the time-domain laws (issue 20; ``system.FluidLink``, ``system.BranchLink``): one record per
# law in P after the law tables (``_records_base``), I[N_RECORDS] of them, each REC_HEAD floats
# (+ 3 per Maxwell branch: k_i, tau_i, the state q_i of its dashpot)
REC_KIND, REC_CONN, REC_DIR = 0, 1, 2
FLUID, BRANCHES = 1.0, 2.0  #: REC_KIND
H_K1, H_K2, H_KF, H_CF, H_OFFSET, H_BODY, H_DOF, H_ORIGIN, H_AXIS = 3, 4, 5, 6, 7, 8, 9, 10, 13
X_N, X_TIME, X_E, X_EDOT, X_MAX_S, X_STALE = 3, 4, 5, 6, 7, 8
REC_HEAD = 16
CALLBACK, SAMPLE, ADVANCE, REST = 0, 1, 2, 3  #: what ``_evaluate`` does


@njit(cache=True)
def _records_base(I):
    """Where the time-domain records start in P."""
    n_laws, m = I[N_LAWS], I[MAX_BP]
    return HEADER_FLOATS + CONN_FLOATS * I[N_CONN] + n_laws * m + n_laws * (m + 1) * 5 + 3 * n_laws


@njit(cache=True)
def _phi(z):
    """phi_1..phi_4 at z <= 0 (phi_k(z) = sum_m z^m / (m + k)!): the series for |z| < 1, else
    the recursion phi_{k+1} = (phi_k - 1 / k!) / z from phi_1 = (e^z - 1) / z."""
    if z > -1.0:
        out = np.zeros(4)
        for k in range(4):
            term = 1.0
            for j in range(1, k + 2):
                term /= j
            acc = 0.0
            for m in range(24):
                acc += term
                term *= z / (m + k + 2)
            out[k] = acc
        return out[0], out[1], out[2], out[3]
    p1 = math.expm1(z) / z
    p2 = (p1 - 1.0) / z
    p3 = (p2 - 0.5) / z
    return p1, p2, p3, (p3 - 1.0 / 6.0) / z


@njit(cache=True)
def _dashpot(q0, e0, ed0, e1, ed1, s, tau):
    """The state q of a Maxwell branch's dashpot (q' = (e - q) / tau) a time s after it was q0,
    the deflection e cubic in between (Hermite: e0, ed0 then, e1, ed1 now): exactly
    q = e^z q0 - z sum_k s^k phi_{k+1}(z) e^(k)(0), z = -s / tau."""
    if s <= 0.0:
        return q0
    z = -s / tau
    p1, p2, p3, p4 = _phi(z)
    s2p2 = 6.0 * (e1 - e0) - s * (4.0 * ed0 + 2.0 * ed1)  # s^2 e''(0)
    s3p3 = 12.0 * (e0 - e1) + 6.0 * s * (ed0 + ed1)  # s^3 e'''(0)
    return math.exp(z) * q0 - z * (p1 * e0 + s * p2 * ed0 + p3 * s2p2 + p4 * s3p3)


@njit(cache=True)
def _time_domain(P, I, c, E, V, xpos, qvel, time, qfrc, mode, damping, add):
    """The time-domain laws of connection c at deflections E (6) and their rates V (6): their
    forces along the directions (LCS, the action on B like the curves) added into ``add``;
    CALLBACK: the fluid bodies' forces into qfrc too; SAMPLE: the force on B (a fluid path's
    ground side); ADVANCE: every Maxwell branch's state carried to ``time`` and kept (after
    a step); REST: the branches at rest at E (no force)."""
    r = _records_base(I)
    for _ in range(I[N_RECORDS]):
        kind = P[r + REC_KIND]
        size = REC_HEAD + (3 * int(P[r + X_N]) if kind == BRANCHES else 0)
        if int(P[r + REC_CONN]) != c:
            r += size
            continue
        j = int(P[r + REC_DIR])
        e = E[j]
        if kind == FLUID:
            b, dof = int(P[r + H_BODY]), int(P[r + H_DOF])
            y = P[r + H_OFFSET]
            for k in range(3):
                y += (xpos[3 * b + k] - P[r + H_ORIGIN + k]) * P[r + H_AXIS + k]
            k1, kf = P[r + H_K1], P[r + H_KF]
            if mode == SAMPLE:  # on the ground: the main rubber's -kf e, then k2 y + c_f y'
                add[j] += -kf * e + P[r + H_K2] * y + P[r + H_CF] * qvel[dof]
            elif mode == CALLBACK:
                add[j] += k1 * (e - y) - kf * e
                f = k1 * (e - y) - P[r + H_K2] * y
                if damping:
                    f -= P[r + H_CF] * qvel[dof]
                qfrc[dof] += f
        else:
            s = time - P[r + X_TIME]
            if mode != REST and (s < -1e-9 * P[r + X_MAX_S] or s > P[r + X_MAX_S]):
                P[r + X_STALE] += 1.0
            e0, ed0 = P[r + X_E], P[r + X_EDOT]
            force = 0.0
            for k in range(int(P[r + X_N])):
                o = r + REC_HEAD + 3 * k
                q = e if mode == REST else _dashpot(P[o + 2], e0, ed0, e, V[j], s, P[o + 1])
                force += P[o] * (e - q)
                if mode == ADVANCE or mode == REST:
                    P[o + 2] = q
            if mode == ADVANCE or mode == REST:
                P[r + X_TIME], P[r + X_E], P[r + X_EDOT] = time, e, V[j]
            else:
                add[j] += force
        r += size


@njit(cache=True)
def _evaluate(P, I, qvel, xpos, xmat, xipos, site_xpos, site_xmat, time, qfrc, out, mode):
    """The mount forces (and the load) at the state given: added into qfrc (``mode`` CALLBACK),
    or each connection's force and moment on B (world, damping included) written into
    ``out`` (6 nc) instead (SAMPLE), or the Maxwell branch states carried to the state
    (ADVANCE, REST: ``_time_domain``)."""
    nc = I[N_CONN]
    damping = I[DAMPING] != 0
    sample = mode == SAMPLE
    states = mode == ADVANCE or mode == REST
    E = np.zeros(6)
    V = np.zeros(6)
    add = np.zeros(6)
    for c in range(nc):
        ci = HEADER_INTS + CONN_INTS * c
        cf = HEADER_FLOATS + CONN_FLOATS * c
        sa, sb_, ba, da, bb, db, rot = I[ci], I[ci + 1], I[ci + 2], I[ci + 3], I[ci + 4], I[ci + 5], I[ci + 6]
        laws = I[ci + 7] != 0
        if states and not laws:
            continue
        pax, pay, paz = site_xpos[3 * sa], site_xpos[3 * sa + 1], site_xpos[3 * sa + 2]
        pbx, pby, pbz = site_xpos[3 * sb_], site_xpos[3 * sb_ + 1], site_xpos[3 * sb_ + 2]
        A = 9 * sa
        B = 9 * sb_
        dx, dy, dz = pax - pbx, pay - pby, paz - pbz
        e0 = site_xmat[B] * dx + site_xmat[B + 3] * dy + site_xmat[B + 6] * dz + P[cf]
        e1 = site_xmat[B + 1] * dx + site_xmat[B + 4] * dy + site_xmat[B + 7] * dz + P[cf + 1]
        e2 = site_xmat[B + 2] * dx + site_xmat[B + 5] * dy + site_xmat[B + 8] * dz + P[cf + 2]
        f0 = _law(P, I, 6 * c, e0)
        f1 = _law(P, I, 6 * c + 1, e1)
        f2 = _law(P, I, 6 * c + 2, e2)
        f3 = f4 = f5 = 0.0
        r0 = r1 = r2 = 0.0
        if rot != 0:
            rel = np.empty(9)
            for i in range(3):
                for j in range(3):
                    rel[3 * i + j] = (site_xmat[B + i] * site_xmat[A + j] + site_xmat[B + 3 + i] * site_xmat[A + 3 + j]
                                      + site_xmat[B + 6 + i] * site_xmat[A + 6 + j])
            r0, r1, r2 = _rotvec(rel[0], rel[1], rel[2], rel[3], rel[4], rel[5], rel[6], rel[7], rel[8])
            r0, r1, r2 = r0 + P[cf + 3], r1 + P[cf + 4], r2 + P[cf + 5]
            f3 = _law(P, I, 6 * c + 3, r0)
            f4 = _law(P, I, 6 * c + 4, r1)
            f5 = _law(P, I, 6 * c + 5, r2)
        S = site_xmat
        lt0 = lt1 = lt2 = lr0 = lr1 = lr2 = 0.0
        if damping or sample or laws:
            w0, w1, w2, w3, w4, w5 = _point_velocity(qvel, xpos, xmat, ba, da, pax, pay, paz)
            if bb >= 0:
                b0, b1, b2, b3, b4, b5 = _point_velocity(qvel, xpos, xmat, bb, db, pbx, pby, pbz)
                rx, ry, rz = pax - pbx, pay - pby, paz - pbz
                l0 = b3 + b1 * rz - b2 * ry
                l1 = b4 + b2 * rx - b0 * rz
                l2 = b5 + b0 * ry - b1 * rx
                w0, w1, w2, w3, w4, w5 = w0 - b0, w1 - b1, w2 - b2, w3 - l0, w4 - l1, w5 - l2
            lt0 = S[B] * w3 + S[B + 3] * w4 + S[B + 6] * w5
            lt1 = S[B + 1] * w3 + S[B + 4] * w4 + S[B + 7] * w5
            lt2 = S[B + 2] * w3 + S[B + 5] * w4 + S[B + 8] * w5
            lr0 = S[B] * w0 + S[B + 3] * w1 + S[B + 6] * w2
            lr1 = S[B + 1] * w0 + S[B + 4] * w1 + S[B + 7] * w2
            lr2 = S[B + 2] * w0 + S[B + 5] * w1 + S[B + 8] * w2
        if laws:
            E[0], E[1], E[2], E[3], E[4], E[5] = e0, e1, e2, r0, r1, r2
            V[0], V[1], V[2], V[3], V[4], V[5] = lt0, lt1, lt2, lr0, lr1, lr2
            add[:] = 0.0
            _time_domain(P, I, c, E, V, xpos, qvel, time, qfrc, mode, damping, add)
            if states:
                continue
            f0, f1, f2, f3, f4, f5 = f0 + add[0], f1 + add[1], f2 + add[2], f3 + add[3], f4 + add[4], f5 + add[5]
        Fx = S[B] * f0 + S[B + 1] * f1 + S[B + 2] * f2
        Fy = S[B + 3] * f0 + S[B + 4] * f1 + S[B + 5] * f2
        Fz = S[B + 6] * f0 + S[B + 7] * f1 + S[B + 8] * f2
        Mx = S[B] * f3 + S[B + 1] * f4 + S[B + 2] * f5
        My = S[B + 3] * f3 + S[B + 4] * f4 + S[B + 5] * f5
        Mz = S[B + 6] * f3 + S[B + 7] * f4 + S[B + 8] * f5
        if damping or sample:
            ft0, ft1, ft2 = P[cf + 6] * lt0, P[cf + 7] * lt1, P[cf + 8] * lt2
            fr0, fr1, fr2 = P[cf + 9] * lr0, P[cf + 10] * lr1, P[cf + 11] * lr2
            Fx += S[B] * ft0 + S[B + 1] * ft1 + S[B + 2] * ft2
            Fy += S[B + 3] * ft0 + S[B + 4] * ft1 + S[B + 5] * ft2
            Fz += S[B + 6] * ft0 + S[B + 7] * ft1 + S[B + 8] * ft2
            Mx += S[B] * fr0 + S[B + 1] * fr1 + S[B + 2] * fr2
            My += S[B + 3] * fr0 + S[B + 4] * fr1 + S[B + 5] * fr2
            Mz += S[B + 6] * fr0 + S[B + 7] * fr1 + S[B + 8] * fr2
        if sample:
            out[6 * c], out[6 * c + 1], out[6 * c + 2] = Fx, Fy, Fz
            out[6 * c + 3], out[6 * c + 4], out[6 * c + 5] = Mx, My, Mz
            continue
        _apply(xpos, xmat, qfrc, ba, da, -Fx, -Fy, -Fz, -Mx, -My, -Mz, pax, pay, paz)
        if bb >= 0:
            _apply(xpos, xmat, qfrc, bb, db, Fx, Fy, Fz, Mx, My, Mz, pax, pay, paz)
    if sample or states:
        return
    fl = np.empty(6)
    for k in range(6):
        fl[k] = P[MEAN + k]
    if I[HARMONIC] != 0:
        ramp = P[RAMP]
        s = math.sin(0.5 * math.pi * time / ramp) ** 2 if time < ramp else 1.0
        w = P[OMEGA]
        cs, sn = s * math.cos(w * time), s * math.sin(w * time)
        for k in range(6):
            fl[k] = P[MEAN + k] + cs * P[HARM_RE + k] - sn * P[HARM_IM + k]
    if fl[0] != 0.0 or fl[1] != 0.0 or fl[2] != 0.0 or fl[3] != 0.0 or fl[4] != 0.0 or fl[5] != 0.0:
        pt = I[PT_BODY]
        _apply(xpos, xmat, qfrc, pt, I[PT_DOF], fl[0], fl[1], fl[2], fl[3], fl[4], fl[5],
               xipos[3 * pt], xipos[3 * pt + 1], xipos[3 * pt + 2])


def _data_offsets() -> dict[str, int]:
    """Byte offsets inside the mjData struct of ``time`` and of the array pointers in
    ``_FIELDS``, found in a fresh MjData: each field's known value (time set to a marker, the
    arrays' addresses) looked for 8 bytes at a time from the struct's start."""
    import mujoco

    m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><body><freejoint/><geom size="0.1"/><site name="s"/>'
                                       '</body></worldbody></mujoco>')
    d = mujoco.MjData(m)
    marker = 1234.56789012345678
    d.time = marker
    wanted = {"time": np.float64(marker).view(np.int64)}
    for name in _FIELDS:
        wanted[name] = np.int64(getattr(d, name).ctypes.data)
    found: dict[str, int] = {}
    base = int(d._address)
    offset, chunk = 0, 4096
    while len(found) < len(wanted) and offset < (1 << 22):
        words = np.frombuffer(ctypes.string_at(base + offset, chunk), dtype=np.int64)
        for name, value in wanted.items():
            if name not in found:
                hit = np.flatnonzero(words == value)
                if hit.size:
                    found[name] = offset + 8 * int(hit[0])
        offset += chunk
    missing = [n for n in wanted if n not in found]
    d.time = 7.0
    if missing or ctypes.c_double.from_address(base + found["time"]).value != 7.0:
        raise RuntimeError(f"compiled mount forces: mjData fields not found ({', '.join(missing) or 'time'})")
    return found


@cfunc(types.void(types.voidptr, types.voidptr), cache=True)
def _passive(m, d):  # pragma: no cover - runs inside MuJoCo
    """The callback MuJoCo calls: the slot says where the parameters and MjData's fields are."""
    s = carray(_i64(_slot_address()), SLOT_SIZE)
    a = _address(d)
    if a != s[DATA] and a != s[DATA2]:
        s[WRONG] += 1
        return
    s[CALLS] += 1
    ni = carray(_i64(s[INTS]), HEADER_INTS)
    tail = carray(_i64(s[INTS] + 8 * (HEADER_INTS + CONN_INTS * ni[N_CONN])), 2)  # size of P; nv, nbody, nsite
    P = carray(_f64(s[FLOATS]), tail[0])
    I = carray(_i64(s[INTS]), HEADER_INTS + CONN_INTS * ni[N_CONN] + 2)
    nv, nbody, nsite = tail[1] & 0xFFFF, (tail[1] >> 16) & 0xFFFF, tail[1] >> 32
    qvel = carray(_f64(carray(_i64(a + s[OFFSETS + 1]), 1)[0]), nv)
    xpos = carray(_f64(carray(_i64(a + s[OFFSETS + 2]), 1)[0]), 3 * nbody)
    xmat = carray(_f64(carray(_i64(a + s[OFFSETS + 3]), 1)[0]), 9 * nbody)
    xipos = carray(_f64(carray(_i64(a + s[OFFSETS + 4]), 1)[0]), 3 * nbody)
    sxpos = carray(_f64(carray(_i64(a + s[OFFSETS + 5]), 1)[0]), 3 * nsite)
    sxmat = carray(_f64(carray(_i64(a + s[OFFSETS + 6]), 1)[0]), 9 * nsite)
    qfrc = carray(_f64(carray(_i64(a + s[OFFSETS + 7]), 1)[0]), nv)
    time = carray(_f64(a + s[OFFSETS]), 1)[0]
    _evaluate(P, I, qvel, xpos, xmat, xipos, sxpos, sxmat, time, qfrc, np.empty(0), CALLBACK)


def _pointer():
    """The callback as a ctypes function pointer, and MjData's field offsets in the slot
    (found once per process)."""
    global _POINTER
    if _POINTER is None:
        off = _data_offsets()
        _SLOT[OFFSETS:OFFSETS + 1 + len(_FIELDS)] = [off["time"], *(off[n] for n in _FIELDS)]
        _POINTER = ctypes.cast(_passive.address, ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p))
    return _POINTER


class CompiledMountForces:
    """The parameters of an installed compiled callback (``compiled_mount_forces``).

    Attributes:
        system: the system.  P, I: the float and integer parameters the kernel reads.
        data, also: the MjData the callback serves (``also`` None or a second one).
        mujoco_warnings: MuJoCo warnings raised inside the block.

    ``force`` and ``moment`` (lists of 3 floats, N and N m, world = PCS axes, at the CG) are
    the held load and may be set between calls, as on ``forces.MountForces``.
    """

    def __init__(self, system: MjSystem, data, load, damping: bool, harmonic=None, also=None):
        from pms_analytic.model.curves import PackedLaws

        self.system = system
        self.data = data
        self.also = also
        self.mujoco_warnings: list[str] = []
        conns = system.connections
        nc = len(conns)
        laws = [law for c in conns for law in (*c.translational, *c.rotational)]
        if any(isinstance(law, ScaledLaw) and law.force_factor != 1.0 for law in laws):
            raise ValueError("the compiled callback scales slopes only, not forces")
        base = [law.base if isinstance(law, ScaledLaw) else law for law in laws]
        packed = PackedLaws(base)
        m_bp = packed.breakpoints.shape[1]
        ids = {b: k for k, b in enumerate(system.body_ids)}
        I = np.zeros(HEADER_INTS + CONN_INTS * nc + 2, dtype=np.int64)
        I[N_CONN], I[DAMPING], I[N_LAWS], I[MAX_BP] = nc, int(bool(damping)), len(laws), m_bp
        I[PT_BODY], I[PT_DOF] = system.body_ids[0], system.dof_adr[0]
        for c, conn in enumerate(conns):
            ci = HEADER_INTS + CONN_INTS * c
            ka = ids[conn.mj_body_a]
            I[ci:ci + 4] = conn.site_a, conn.site_b, conn.mj_body_a, system.dof_adr[ka]
            if conn.mj_body_b == 0:
                I[ci + 4:ci + 6] = -1, -1
            else:
                I[ci + 4:ci + 6] = conn.mj_body_b, system.dof_adr[ids[conn.mj_body_b]]
            I[ci + 6] = int(not all(cv.is_zero for cv in conn.rotational) or any(b.direction >= 3 for b in conn.branches))
            I[ci + 7] = int(bool(conn.fluid or conn.branches))
        records = _records(system)
        I[N_RECORDS] = sum(1 for conn in conns for _ in (*conn.fluid, *conn.branches))
        scale = np.zeros((len(laws), 3))
        for k, law in enumerate(laws):
            if isinstance(law, ScaledLaw) and law.slope_factor is not None:
                scale[k] = 1.0, law.slope_factor, law.reference_force
        head = np.zeros(HEADER_FLOATS)
        force, moment = load_vector(load)
        head[MEAN:MEAN + 6] = [*force, *moment]
        if harmonic is not None:
            F, omega, ramp_s = harmonic
            F = np.asarray(F, dtype=complex).reshape(6)
            head[HARM_RE:HARM_RE + 6], head[HARM_IM:HARM_IM + 6] = F.real, F.imag
            head[OMEGA], head[RAMP] = float(omega), float(ramp_s)
            I[HARMONIC] = 1
        per_conn = np.array([[*conn.preload, *conn.damping] for conn in conns], dtype=float).reshape(-1)
        self.P = np.concatenate([head, per_conn, packed.breakpoints.ravel(), packed.origins.ravel(),
                                 packed.coefficients.ravel(), scale.ravel(), records])
        self.branches = any(conn.branches for conn in conns)
        m = system.model
        I[-2] = self.P.size
        I[-1] = int(m.nv) | (int(m.nbody) << 16) | (int(m.nsite) << 32)
        self.I = I

    @property
    def calls(self) -> int:
        """Callback calls for the MjData served (``data`` and ``also``) so far."""
        return int(_SLOT[CALLS])

    @property
    def force(self) -> list[float]:
        """The held force at the CG, N, world (= PCS) axes."""
        return [float(x) for x in self.P[MEAN:MEAN + 3]]

    @force.setter
    def force(self, value) -> None:
        self.P[MEAN:MEAN + 3] = _three(value, "force")

    @property
    def moment(self) -> list[float]:
        """The held moment, N m, world (= PCS) axes."""
        return [float(x) for x in self.P[MEAN + 3:MEAN + 6]]

    @moment.setter
    def moment(self, value) -> None:
        self.P[MEAN + 3:MEAN + 6] = _three(value, "moment")

    def sample(self, d) -> np.ndarray:
        """(nc, 6) each connection's force and moment on B (world, N and N m, damping
        included) at d's state (its kinematics and velocities must be current)."""
        out = np.empty(6 * len(self.system.connections))
        _evaluate(self.P, self.I, d.qvel, d.xpos.reshape(-1), d.xmat.reshape(-1), d.xipos.reshape(-1),
                  d.site_xpos.reshape(-1), d.site_xmat.reshape(-1), float(d.time), np.empty(0), out, SAMPLE)
        return out.reshape(-1, 6)

    def add_forces(self, d, qfrc: np.ndarray) -> None:
        """Add the forces at d's state into ``qfrc`` (what the callback does; for tests)."""
        _evaluate(self.P, self.I, d.qvel, d.xpos.reshape(-1), d.xmat.reshape(-1), d.xipos.reshape(-1),
                  d.site_xpos.reshape(-1), d.site_xmat.reshape(-1), float(d.time), qfrc, np.empty(1), CALLBACK)

    def _states(self, d, mode: int) -> None:
        import mujoco

        mujoco.mj_kinematics(self.system.model, d)
        _evaluate(self.P, self.I, d.qvel, d.xpos.reshape(-1), d.xmat.reshape(-1), d.xipos.reshape(-1),
                  d.site_xpos.reshape(-1), d.site_xmat.reshape(-1), float(d.time), np.empty(0), np.empty(1), mode)

    def advance(self, d) -> None:
        """After each ``mj_step``: every Maxwell branch's dashpot state carried over the step to
        d's state (``_dashpot``, exact for a deflection cubic over the step) and kept; the
        callback's stages within the next step start from it.  Nothing without branches."""
        if self.branches:
            self._states(d, ADVANCE)

    def rest(self, d) -> None:
        """Every Maxwell branch at rest at d's deflections (no branch force; done on entry)."""
        if self.branches:
            self._states(d, REST)

    @property
    def stale(self) -> int:
        """Stage calls more than one step (``opt.timestep``) after the branch states were last
        advanced, or before it: the states were not advanced (``advance``) after a step."""
        r, n = int(_records_base(self.I)), 0
        for _ in range(int(self.I[N_RECORDS])):
            if self.P[r + REC_KIND] == BRANCHES:
                n += int(self.P[r + X_STALE])
            r += REC_HEAD + (3 * int(self.P[r + X_N]) if self.P[r + REC_KIND] == BRANCHES else 0)
        return n


def _three(value, what: str) -> list[float]:
    """Three finite floats (written into P in place: the kernel reads it on every call)."""
    v = [float(x) for x in value]
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        raise ValueError(f"compiled mount forces: {what} must be 3 finite floats, got {value!r}")
    return v


def _records(system: MjSystem) -> np.ndarray:
    """The time-domain records (see ``REC_HEAD``) of ``system``'s fluid paths and Maxwell
    series, in the order of the connections; a branch's stage may lie up to one
    ``opt.timestep`` after its state (X_MAX_S)."""
    out: list[float] = []
    dt = float(system.model.opt.timestep)
    for c, conn in enumerate(system.connections):
        for f in conn.fluid:
            rec = [FLUID, c, f.direction, f.k1, f.k2, f.static_share, f.fluid_damping, f.offset, f.body, f.dof_adr,
                   *f.origin, *f.axis]
            out += rec + [0.0] * (REC_HEAD - len(rec))
        for b in conn.branches:
            rec = [BRANCHES, c, b.direction, len(b.branches), 0.0, 0.0, 0.0, dt * (1.0 + 1e-9), 0.0]
            out += rec + [0.0] * (REC_HEAD - len(rec))
            for k, tau in b.branches:
                out += [k, tau, 0.0]
    return np.array(out, dtype=float)


@contextlib.contextmanager
def compiled_mount_forces(system: MjSystem, data, load=None, *, damping: bool = False,
                          harmonic=None, also=None) -> Iterator[CompiledMountForces]:
    """Install the compiled mount-force callback for ``system`` stepping the MjData ``data``
    for the ``with`` block (as ``forces.mount_forces``: compile models before, removed in
    ``finally``, nesting refused, MuJoCo's warnings collected in ``mujoco_warnings``).

    Args:
        system: the compiled system (``supported`` must hold).
        data: the MjData the block steps (calls for any other add nothing; RuntimeError after).
        load: (force N, moment N m) at the CG, PCS axes, held; or None.
        damping: the mount damping on.
        harmonic: (F (6,) complex, omega rad/s, ramp s): the load becomes
            load + s(t) Re(F e^{i w t}) at each stage's time (see the module docstring).
        also: a second MjData of the same model the callback serves too (e.g. one on which a
            residual is evaluated while ``data`` steps); refused with Maxwell series (their
            states follow ``data`` alone).

    With Maxwell series (``system.BranchLink``) the branches start at rest at ``data``'s
    state and the block must call ``advance(data)`` after every ``mj_step`` (RuntimeError
    after the block otherwise).
    """
    global _ACTIVE
    import mujoco

    from pms_mujoco import forces

    if _ACTIVE is not None or forces._ACTIVE is not None or mujoco.get_mjcb_passive() is not None:
        raise RuntimeError("compiled_mount_forces: a MuJoCo passive callback is already installed; "
                           "nested or concurrent use is not supported")
    if not supported(system):
        raise RuntimeError(f"compiled_mount_forces: '{system.name}' has a body that is not a free body of the world, or a "
                           "mount in series with its attachment (the Python callback takes those)")
    if also is not None and any(c.branches for c in system.connections):
        raise ValueError("compiled_mount_forces: a second MjData (also) with Maxwell series: their states follow one "
                         "MjData only")
    if also is not None and (also is data or also.model is not data.model):
        raise ValueError("compiled_mount_forces: also must be another MjData of the same model")
    pointer = _pointer()
    cb = CompiledMountForces(system, data, load, damping, harmonic, also)
    previous_warning = mujoco.get_mju_user_warning()
    _SLOT[:OFFSETS] = (cb.P.ctypes.data, cb.I.ctypes.data, int(data._address), 0, 0,
                       0 if also is None else int(also._address))
    _ACTIVE = cb
    try:
        cb.rest(data)
        mujoco.set_mju_user_warning(cb.mujoco_warnings.append)
        mujoco.set_mjcb_passive(pointer)
        yield cb
        if _SLOT[WRONG]:
            raise RuntimeError(f"compiled mount forces: called {int(_SLOT[WRONG])} times for an MjData it was not "
                               "installed for (those calls added no force)")
        if cb.stale:
            raise RuntimeError(f"compiled mount forces: {cb.stale} stage calls found the Maxwell branch states more "
                               "than a step old: call advance(d) after every mj_step")
    finally:
        mujoco.set_mjcb_passive(None)
        mujoco.set_mju_user_warning(previous_warning)
        _SLOT[:OFFSETS] = 0
        _ACTIVE = None
