"""The exact kinematics compiled (numba): every row's solve of a batch in one call.

The compiled twin of ``exact.ExactKinematics`` (docs/method.md section 5.4: finite
rotations, the equilibrium of every body in its current configuration) and of the numpy
solve around it (section 5.5): per row, the residual and its analytic Jacobian
(``exact.exact_blocks``: the exponential and logarithm maps of SO(3), the left Jacobian and
its inverse), the globalized Newton of ``solver.newton`` (``compiled.newton_driver``),
load stepping where Newton fails at the full load (``solver.load_stepping_rows``: first
increment FIRST_LOAD_STEP, halved on a failure, doubled after a success, STEP_ITERATIONS
Newton iterations per increment from the secant predictor), the final residual check on
the final state, the mount states, the stability test on the tangent stiffness with the
rotation map of ``batch.stiffness_at`` (``compiled.stable``: ``modes.is_stable``'s test)
and the extrapolation flag.

What the kernel does not do, it hands back: a row whose Newton needs a minimum-norm step or
a Levenberg-Marquardt step, whose load stepping stalls, or whose final state fails the
check is marked ``fallback``, and ``batch.solve_designs`` solves those rows with the numpy
path (``batch._numpy_rows``), all at once, so that every row gets what the numpy engine gives it:
the same numbers to round-off and the same flags and messages (tests/test_compiled_exact.py).
The arithmetic follows the numpy reference operation by operation where that costs nothing.

Imported only where the compiled engine runs (``Options.engine == "compiled"``).
"""

from __future__ import annotations

import math

import numpy as np

from pms_analytic.statics.compiled import driver as compiled
from pms_analytic.statics.compiled.driver import CONVERGED, NOT_CONVERGED, kernel, spring
from pms_analytic.model.rotations import principal_rotation_vector
from pms_analytic.model.tolerances import (FIRST_LOAD_STEP, MAX_NEWTON_ITERATIONS, MIN_LOAD_STEP, NEWTON_STALL, RESIDUAL_TOL,
                                           SMALL_ANGLE, STEP_ITERATIONS)

__all__ = ["NEWTON", "LOAD_STEPPING", "FALLBACK"]

#: how a row ended in the kernel (``status``)
NEWTON = 0  #: converged by Newton at the full load
LOAD_STEPPING = 1  #: converged by load stepping
FALLBACK = 2  #: left to the numpy path (min-norm or LM step needed, stalled, failed check)

# the 3 x 3 scratch slots of one connection (W[slot])
(RA, RB, RBT, QQ, RBAT, SLA, SLB, SF, SM, TT, TR, JA, JB, DINV, T1, T2, T3, T4, AM,
 DFWA, DFWB, DMWB, MA1, MA3, MB1, MB3, X1, X2, X3) = range(29)
SLOTS = 29


@kernel(helper=True)
def _mm(W, o, a, b):
    """W[o] = W[a] @ W[b] (the sum over k in order, as numpy's matmul)."""
    for i in range(3):
        for j in range(3):
            W[o, i, j] = W[a, i, 0] * W[b, 0, j] + W[a, i, 1] * W[b, 1, j] + W[a, i, 2] * W[b, 2, j]


@kernel(helper=True)
def _skew(W, o, v0, v1, v2):
    """W[o] = [v~] (assembly.skew)."""
    W[o, 0, 0] = 0.0
    W[o, 0, 1] = -v2
    W[o, 0, 2] = v1
    W[o, 1, 0] = v2
    W[o, 1, 1] = 0.0
    W[o, 1, 2] = -v0
    W[o, 2, 0] = -v1
    W[o, 2, 1] = v0
    W[o, 2, 2] = 0.0


@kernel(helper=True)
def _rotation(t0, t1, t2, out, b, kind):
    """out[b] (3, 3) at the rotation vector t: kind 0 the exponential map
    (``rotations.expmap``, Rodrigues), 1 the left Jacobian J_l (``batch._left_jacobians``),
    2 its inverse (``batch._dlog_inverse``)."""
    a2 = t0 * t0 + t1 * t1 + t2 * t2
    a = math.sqrt(a2)
    small = a < SMALL_ANGLE
    if kind == 0:  # R = I + sin a / a K + (1 - cos a) / a^2 K^2
        c1 = 1.0 - a2 / 6.0 + a2 * a2 / 120.0 if small else math.sin(a) / a
        c2 = 0.5 - a2 / 24.0 + a2 * a2 / 720.0 if small else (1.0 - math.cos(a)) / (a * a)
    elif kind == 1:  # J_l = I + (1 - cos a) / a^2 K + (a - sin a) / a^3 K^2
        c1 = 0.5 - a2 / 24.0 if small else (1.0 - math.cos(a)) / (a * a)
        c2 = 1.0 / 6.0 - a2 / 120.0 if small else (a - math.sin(a)) / (a ** 3)
    else:  # J_l^-1 = I - K / 2 + (1 / a^2 - (1 + cos a) / (2 a sin a)) K^2
        c1 = -0.5
        c2 = 1.0 / 12.0 + a2 / 720.0 if small else 1.0 / (a * a) - (1.0 + math.cos(a)) / (2.0 * a * math.sin(a))
    # K = [t~] and K @ K (as numpy's matmul sums it: its zero products drop out exactly)
    q00, q11, q22 = -t2 * t2 - t1 * t1, -t2 * t2 - t0 * t0, -t1 * t1 - t0 * t0
    q01, q02, q12 = t1 * t0, t2 * t0, t2 * t1
    q10, q20, q21 = t0 * t1, t0 * t2, t1 * t2
    if kind == 2:
        out[b, 0, 0] = 1.0 + c2 * q00
        out[b, 0, 1] = -0.5 * -t2 + c2 * q01
        out[b, 0, 2] = -0.5 * t1 + c2 * q02
        out[b, 1, 0] = -0.5 * t2 + c2 * q10
        out[b, 1, 1] = 1.0 + c2 * q11
        out[b, 1, 2] = -0.5 * -t0 + c2 * q12
        out[b, 2, 0] = -0.5 * -t1 + c2 * q20
        out[b, 2, 1] = -0.5 * t0 + c2 * q21
        out[b, 2, 2] = 1.0 + c2 * q22
    else:
        out[b, 0, 0] = 1.0 + c2 * q00
        out[b, 0, 1] = c1 * -t2 + c2 * q01
        out[b, 0, 2] = c1 * t1 + c2 * q02
        out[b, 1, 0] = c1 * t2 + c2 * q10
        out[b, 1, 1] = 1.0 + c2 * q11
        out[b, 1, 2] = c1 * -t0 + c2 * q12
        out[b, 2, 0] = c1 * -t1 + c2 * q20
        out[b, 2, 1] = c1 * t0 + c2 * q21
        out[b, 2, 2] = 1.0 + c2 * q22


@kernel(helper=True)
def _lin(W, o, ca, a, cb, b):
    """W[o] = ca W[a] + cb W[b]."""
    for i in range(3):
        for j in range(3):
            W[o, i, j] = ca * W[a, i, j] + cb * W[b, i, j]


@kernel(helper=True)
def _add_block(J, ro, co, W, force, sign_t, rot_f, sign_w, m0, m1, Jc):
    """One 6 x 6 block of a connection into J at rows ro, columns co: [sign_t W[force],
    sign_w W[rot_f] @ W[Jc]; W[m0], W[m1] @ W[Jc]] (``exact.exact_blocks``)."""
    for i in range(3):
        for j in range(3):
            J[ro + i, co + j] += sign_t * W[force, i, j]
            J[ro + i, co + 3 + j] += ((sign_w * W[rot_f, i, 0]) * W[Jc, 0, j] + (sign_w * W[rot_f, i, 1]) * W[Jc, 1, j]
                                      + (sign_w * W[rot_f, i, 2]) * W[Jc, 2, j])
            J[ro + 3 + i, co + j] += W[m0, i, j]
            J[ro + 3 + i, co + 3 + j] += W[m1, i, 0] * W[Jc, 0, j] + W[m1, i, 1] * W[Jc, 1, j] + W[m1, i, 2] * W[Jc, 2, j]


@kernel(helper=True)
def evaluate(problem, x, r, J, jacobian):
    """The exact-kinematics residual (n,) at x into r and, with ``jacobian``, dr/dx (n, n)
    into J (``exact.ExactKinematics.residual``, docs/method.md 5.4); the mount deflections,
    segments and forces (world axes) of the state are left in the problem's e, seg, F, M."""
    (ia, ib, A, arm_a, arm_b, origins, e0, scale, ext, bp, lo, co, W, V, Rb, Jl, e, seg, F, M) = problem
    nb = origins.shape[0]
    nc = A.shape[0]
    n = 6 * nb
    for i in range(n):
        r[i] = 0.0
    if jacobian:
        for i in range(n):
            for j in range(n):
                J[i, j] = 0.0
    for b in range(nb + 1):  # body rotations and left Jacobians; the ground (slot nb): I
        if b < nb:
            _rotation(x[6 * b + 3], x[6 * b + 4], x[6 * b + 5], Rb, b, 0)
            if jacobian:
                _rotation(x[6 * b + 3], x[6 * b + 4], x[6 * b + 5], Jl, b, 1)
        else:
            for i in range(3):
                for j in range(3):
                    Rb[b, i, j] = 1.0 if i == j else 0.0
                    Jl[b, i, j] = 1.0 if i == j else 0.0
    for c in range(nc):
        a = ia[c]
        b = ib[c]
        cA, cB, ft, fr, kt, kr = V[0], V[1], V[2], V[3], V[4], V[5]
        for i in range(3):
            cA[i] = 0.0
            cB[i] = 0.0
            if a < nb:
                cA[i] = origins[a, i] + x[6 * a + i]
            if b < nb:
                cB[i] = origins[b, i] + x[6 * b + i]
            for j in range(3):
                W[RA, i, j] = Rb[a, i, j]
                W[RB, i, j] = Rb[b, i, j]
                W[AM, i, j] = A[c, i, j]
                W[RBT, j, i] = Rb[b, i, j]
        _mm(W, QQ, RBT, RA)
        la0 = W[RA, 0, 0] * arm_a[c, 0] + W[RA, 0, 1] * arm_a[c, 1] + W[RA, 0, 2] * arm_a[c, 2]  # p_A - c_A
        la1 = W[RA, 1, 0] * arm_a[c, 0] + W[RA, 1, 1] * arm_a[c, 1] + W[RA, 1, 2] * arm_a[c, 2]
        la2 = W[RA, 2, 0] * arm_a[c, 0] + W[RA, 2, 1] * arm_a[c, 1] + W[RA, 2, 2] * arm_a[c, 2]
        pA0, pA1, pA2 = cA[0] + la0, cA[1] + la1, cA[2] + la2
        pB0 = cB[0] + (W[RB, 0, 0] * arm_b[c, 0] + W[RB, 0, 1] * arm_b[c, 1] + W[RB, 0, 2] * arm_b[c, 2])
        pB1 = cB[1] + (W[RB, 1, 0] * arm_b[c, 0] + W[RB, 1, 1] * arm_b[c, 1] + W[RB, 1, 2] * arm_b[c, 2])
        pB2 = cB[2] + (W[RB, 2, 0] * arm_b[c, 0] + W[RB, 2, 1] * arm_b[c, 1] + W[RB, 2, 2] * arm_b[c, 2])
        w0, w1, w2 = pA0 - pB0, pA1 - pB1, pA2 - pB2
        # th = log(R_B^T R_A) (rotations.logmap)
        q0 = 0.5 * (W[QQ, 2, 1] - W[QQ, 1, 2])
        q1 = 0.5 * (W[QQ, 0, 2] - W[QQ, 2, 0])
        q2 = 0.5 * (W[QQ, 1, 0] - W[QQ, 0, 1])
        sin_a = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
        cos_a = 0.5 * (W[QQ, 0, 0] + W[QQ, 1, 1] + W[QQ, 2, 2] - 1.0)
        ang = math.atan2(sin_a, cos_a)
        fac = 1.0 + ang * ang / 6.0 if ang < SMALL_ANGLE else ang / sin_a
        th0, th1, th2 = fac * q0, fac * q1, fac * q2
        for i in range(3):  # U = A_m R_B^T (p_A - p_B) + U0, phi = A_m th + phi0; the curves
            it = 3 * c + i
            ir = 3 * nc + 3 * c + i
            u = 0.0
            for j in range(3):  # the sum of numpy's einsum, in its order
                u += A[c, i, j] * W[RBT, j, 0] * w0
                u += A[c, i, j] * W[RBT, j, 1] * w1
                u += A[c, i, j] * W[RBT, j, 2] * w2
            e[it] = u + e0[it]
            e[ir] = (A[c, i, 0] * th0 + A[c, i, 1] * th1 + A[c, i, 2] * th2) + e0[ir]
            f, k_, j_ = spring(e[it], it, bp, lo, co)
            seg[it] = j_
            ft[i] = f * scale[it]
            kt[i] = k_ * scale[it]
            f, k_, j_ = spring(e[ir], ir, bp, lo, co)
            seg[ir] = j_
            fr[i] = f * scale[ir]
            kr[i] = k_ * scale[ir]
        for i in range(3):  # R_B A_m^T: LCS to world
            for j in range(3):
                W[RBAT, i, j] = W[RB, i, 0] * A[c, j, 0] + W[RB, i, 1] * A[c, j, 1] + W[RB, i, 2] * A[c, j, 2]
        for i in range(3):
            F[c, i] = W[RBAT, i, 0] * ft[0] + W[RBAT, i, 1] * ft[1] + W[RBAT, i, 2] * ft[2]
            M[c, i] = W[RBAT, i, 0] * fr[0] + W[RBAT, i, 1] * fr[1] + W[RBAT, i, 2] * fr[2]
        F0, F1, F2 = F[c, 0], F[c, 1], F[c, 2]
        M0, M1, M2 = M[c, 0], M[c, 1], M[c, 2]
        lb0, lb1, lb2 = pA0 - cB[0], pA1 - cB[1], pA2 - cB[2]  # p_A - c_B
        if a < nb:  # side A: -F at p_A and -M
            o = 6 * a
            r[o] += -F0
            r[o + 1] += -F1
            r[o + 2] += -F2
            r[o + 3] += -(la1 * F2 - la2 * F1) - M0
            r[o + 4] += -(la2 * F0 - la0 * F2) - M1
            r[o + 5] += -(la0 * F1 - la1 * F0) - M2
        if b < nb:  # side B: +F at p_A and +M
            o = 6 * b
            r[o] += F0
            r[o + 1] += F1
            r[o + 2] += F2
            r[o + 3] += (lb1 * F2 - lb2 * F1) + M0
            r[o + 4] += (lb2 * F0 - lb0 * F2) + M1
            r[o + 5] += (lb0 * F1 - lb1 * F0) + M2
        if not jacobian:
            continue
        # Tt = R_B A^T diag(k_t) A R_B^T = dF/d(dp); Tr = R_B A^T diag(k_r) A J_l(th)^-1 R_B^T
        for i in range(3):
            for j in range(3):
                W[T1, i, j] = W[RBAT, i, j] * kt[j]
                W[T2, i, j] = W[RBAT, i, j] * kr[j]
        _mm(W, T3, T1, AM)
        _mm(W, TT, T3, RBT)
        _rotation(th0, th1, th2, W[DINV:DINV + 1], 0, 2)
        _mm(W, T3, T2, AM)
        _mm(W, T4, T3, DINV)
        _mm(W, TR, T4, RBT)
        _skew(W, SLA, la0, la1, la2)
        _skew(W, SLB, lb0, lb1, lb2)
        _skew(W, SF, F0, F1, F2)
        _skew(W, SM, M0, M1, M2)
        for i in range(3):
            for j in range(3):
                W[JA, i, j] = Jl[a, i, j]
                W[JB, i, j] = Jl[b, i, j]
        # dF_tA = Tt, dF_wA = -Tt Sla, dF_tB = -Tt, dF_wB = Tt Slb - SF; dM_wA = Tr, dM_wB = -Tr - SM
        _mm(W, X1, TT, SLA)
        _lin(W, DFWA, -1.0, X1, 0.0, X1)
        _mm(W, X1, TT, SLB)
        _lin(W, DFWB, 1.0, X1, -1.0, SF)
        _lin(W, DMWB, -1.0, TR, -1.0, SM)
        if a < nb:  # rows of A: -F, -l_A x F - M
            _mm(W, X1, SLA, TT)  # dmA0 = -Sla dF_tA (into X3)
            _lin(W, X3, -1.0, X1, 0.0, X1)
            _mm(W, X1, SF, SLA)
            _mm(W, X2, SLA, DFWA)
            for i in range(3):
                for j in range(3):
                    W[MA1, i, j] = (-W[X1, i, j] - W[X2, i, j]) - W[TR, i, j]
            _add_block(J, 6 * a, 6 * a, W, TT, -1.0, DFWA, -1.0, X3, MA1, JA)
            if b < nb:
                _mm(W, X1, SLA, TT)  # dmA2 = -Sla dF_tB = Sla Tt
                _mm(W, X2, SLA, DFWB)
                for i in range(3):
                    for j in range(3):
                        W[MA3, i, j] = -W[X2, i, j] - W[DMWB, i, j]
                _add_block(J, 6 * a, 6 * b, W, TT, 1.0, DFWB, -1.0, X1, MA3, JB)
        if b < nb:  # rows of B: +F, l_B x F + M
            _mm(W, X1, SLB, TT)
            _lin(W, X3, -1.0, SF, 1.0, X1)  # dmB0 = -SF + Slb dF_tA
            _mm(W, X1, SF, SLA)
            _mm(W, X2, SLB, DFWA)
            for i in range(3):
                for j in range(3):
                    W[MB1, i, j] = (W[X1, i, j] + W[X2, i, j]) + W[TR, i, j]
            if a < nb:
                _add_block(J, 6 * b, 6 * a, W, TT, 1.0, DFWA, 1.0, X3, MB1, JA)
            _mm(W, X1, SLB, TT)
            _lin(W, X3, 1.0, SF, -1.0, X1)  # dmB2 = SF + Slb dF_tB
            _mm(W, X2, SLB, DFWB)
            _lin(W, MB3, 1.0, X2, 1.0, DMWB)
            _add_block(J, 6 * b, 6 * b, W, TT, -1.0, DFWB, 1.0, X3, MB3, JB)
    for i in range(n):  # the load and the weight, at the current CG (no moment)
        r[i] += ext[i]


_newton = compiled.newton_driver(evaluate, inline=False)  # two call sites in _solve_row


@kernel(helper=True)
def _loads(base, load, factor, ext):
    """ext = base + factor load (``batch.ExternalRows``)."""
    for i in range(ext.shape[0]):
        ext[i] = base[i] + factor * load[i]


@kernel(helper=True)
def _unstable(x, J, K, S, Ti):
    """The stability test of the final state x with its Jacobian J (``modes.is_stable`` on
    the tangent stiffness); K, S (n, n) and Ti (nb, 3, 3) are scratch.  A helper of its own,
    so that ``_rotation`` is compiled once: numba compiles a helper once per set of the
    caller's compile flags, and the other callers of ``_rotation`` are helpers."""
    n = x.shape[0]
    nb = n // 6
    # K_T = -J, its rotational columns mapped to small rotations: K T^-1 (batch.stiffness_at)
    for b in range(nb):
        _rotation(x[6 * b + 3], x[6 * b + 4], x[6 * b + 5], Ti, b, 2)
    for i in range(n):
        for b in range(nb):
            for j in range(3):
                K[i, 6 * b + j] = -J[i, 6 * b + j]
            for j in range(3):
                o = 6 * b + 3
                K[i, o + j] = (-J[i, o]) * Ti[b, 0, j] + (-J[i, o + 1]) * Ti[b, 1, j] + (-J[i, o + 2]) * Ti[b, 2, j]
    return not compiled.stable(K, S)


@kernel(inline=True)
def _solve_row(problem, base, load, x, xt, xp, work, K, S, Ti):
    """One row: Newton at the full load, else load stepping; then the check, states and
    stability.  Returns (status, iterations, increments, max_residual, unstable)."""
    ext = problem[8]
    n = x.shape[0]
    _loads(base, load, 1.0, ext)
    for i in range(n):
        x[i] = 0.0
    status, iterations, worst = _newton(problem, x, work, MAX_NEWTON_ITERATIONS, NEWTON_STALL)
    how = NEWTON
    increments = 0
    if status == NOT_CONVERGED:  # load stepping from the static equilibrium (x = 0)
        how = LOAD_STEPPING
        lam = 0.0
        lam_prev = 0.0
        step = FIRST_LOAD_STEP
        for i in range(n):
            x[i] = 0.0
            xp[i] = 0.0
        while lam < 1.0:
            target = min(1.0, lam + step)
            _loads(base, load, 1.0 * target, ext)
            gone = lam - lam_prev  # the secant predictor (as newton.load_stepping_rows)
            w = (target - lam) / gone if gone > 0 else 0.0
            for i in range(n):
                xt[i] = x[i] + w * (x[i] - xp[i])
            st, its, worst = _newton(problem, xt, work, STEP_ITERATIONS, 0)
            iterations += its
            if st == CONVERGED:
                lam_prev = lam
                lam = target
                for i in range(n):
                    xp[i] = x[i]
                    x[i] = xt[i]
                increments += 1
                step *= 2.0
                continue
            if st != NOT_CONVERGED:
                return FALLBACK, iterations, increments, worst, False
            step = 0.5 * min(step, 1.0 - lam)  # the increment tried halved (as newton.load_stepping_rows)
            if step < MIN_LOAD_STEP:  # stalled: the numpy path says where and why
                return FALLBACK, iterations, increments, worst, False
        _loads(base, load, 1.0, ext)
    elif status != CONVERGED:
        return FALLBACK, iterations, 0, worst, False
    # the final state, every spring on its own segment: no iteration, one evaluation (r, J)
    # and max |r| (evaluate is called only inside _newton: compiled once)
    _, _, worst = _newton(problem, x, work, 0, 0)
    if not worst < RESIDUAL_TOL:
        return FALLBACK, iterations, increments, worst, False
    return how, iterations, increments, worst, _unstable(x, work[1], K, S, Ti)


@kernel
def solve_chunk(ia, ib, A, arm_a, arm_b, origins, gidx, e0, scale, weight, loads, design, bp, lo, co,
                data_low, data_high, X, E, F, M, SEG, status, iterations, increments, max_residual, unstable,
                extrapolated):
    """Every row of a chunk (R rows: design ``design[r]``, load ``loads[r]`` (6,)) solved in
    the exact kinematics, the results written into X (R, n), E (R, 6 nc), F, M (R, nc, 3)
    (the springs' forces in world axes), SEG (R, 6 nc) (0-based), status (NEWTON,
    LOAD_STEPPING or FALLBACK), iterations, increments, max_residual, unstable and
    extrapolated (R,).  Geometry per design ``gidx[d]`` (A, arms, origins), static
    deflections e0, force factors and weight per design."""
    R = design.shape[0]
    nb = origins.shape[1]
    nc = A.shape[1]
    n = 6 * nb
    W = np.zeros((SLOTS, 3, 3))
    V = np.zeros((6, 3))  # per connection: c_A, c_B, f_t, f_r, k_t, k_r
    Rb = np.empty((nb + 1, 3, 3))
    Jl = np.empty((nb + 1, 3, 3))
    Ti = np.empty((nb, 3, 3))
    ext = np.empty(n)
    base = np.zeros(n)
    load = np.zeros(n)
    Fw = np.empty((nc, 3))
    Mw = np.empty((nc, 3))
    e = np.empty(6 * nc)
    seg = np.empty(6 * nc, dtype=np.int64)
    xt = np.empty(n)
    xp = np.empty(n)
    K = np.empty((n, n))
    S = np.empty((n, n))
    work = compiled.workspace(n)
    for row in range(R):
        d = design[row]
        g = gidx[d]
        for i in range(n):  # every body's weight (assembly.design_weights)
            base[i] = weight[d, i]
        for i in range(6):
            load[i] = loads[row, i]
        problem = (ia, ib, A[g], arm_a[g], arm_b[g], origins[g], e0[d], scale[d], ext, bp, lo, co, W, V, Rb, Jl,
                   e, seg, Fw, Mw)
        x = X[row]
        how, its, incs, worst, bad = _solve_row(problem, base, load, x, xt, xp, work, K, S, Ti)
        status[row] = how
        iterations[row] = its
        increments[row] = incs
        max_residual[row] = worst
        unstable[row] = bad
        if how == FALLBACK:
            continue
        beyond = False
        for i in range(6 * nc):
            E[row, i] = e[i]
            SEG[row, i] = seg[i]
            beyond = beyond or e[i] < data_low[i] or e[i] > data_high[i]
        extrapolated[row] = beyond
        for c in range(nc):
            for i in range(3):
                F[row, c, i] = Fw[c, i]
                M[row, c, i] = Mw[c, i]


def solve_batch(asm, geo, static, eff, loads: np.ndarray, design: np.ndarray) -> dict:
    """Solve rows (``loads`` (R, 6), ``design`` (R,)) of designs without a mechanism in the
    exact kinematics with the kernel (``asm``, ``geo``, ``static``, ``eff``: the assembly,
    geometry, static steps and effects of ``batch.solve_designs``).  Returns what
    ``batch._numpy_rows`` returns for the same rows (arrays (R, ...)), valid where
    ``fallback`` (R,) is false; the caller solves the fallback rows with the numpy path."""
    springs = asm.springs
    p = springs.packed
    R, n, nc = design.size, asm.n, len(asm.conns)
    G = geo.A.shape[0]
    gidx = np.arange(eff.spring_scale.shape[0]) if G > 1 else np.zeros(eff.spring_scale.shape[0], dtype=np.int64)
    X = np.zeros((R, n))
    E = np.full((R, 6 * nc), np.nan)
    F = np.full((R, nc, 3), np.nan)
    M = np.full((R, nc, 3), np.nan)
    SEG = np.zeros((R, 6 * nc), dtype=np.int64)
    status = np.zeros(R, dtype=np.int64)
    iterations = np.zeros(R, dtype=np.int64)
    increments = np.zeros(R, dtype=np.int64)
    max_residual = np.zeros(R)
    unstable = np.zeros(R, dtype=np.bool_)
    extrapolated = np.zeros(R, dtype=np.bool_)
    ia = np.where(asm.body_a < 0, n // 6, asm.body_a).astype(np.int64)
    ib = np.where(asm.body_b < 0, n // 6, asm.body_b).astype(np.int64)
    solve_chunk(ia, ib, np.ascontiguousarray(geo.A), np.ascontiguousarray(geo.arm_a),
                np.ascontiguousarray(geo.arm_b), np.ascontiguousarray(geo.origins), gidx,
                np.ascontiguousarray(static.e0), np.ascontiguousarray(eff.spring_scale, dtype=float),
                np.ascontiguousarray(static.weight), np.ascontiguousarray(loads, dtype=float),
                np.ascontiguousarray(design, dtype=np.int64), p.breakpoints, p.origins, p.coefficients,
                springs.data_low, springs.data_high, X, E, F, M, SEG, status, iterations, increments, max_residual,
                unstable, extrapolated)
    # the same poses, each rotation vector at its principal value (as solver.solve_step)
    poses = X.reshape(R, n // 6, 6)
    poses[:, :, 3:] = principal_rotation_vector(poses[:, :, 3:])
    out = dict(X=X, converged=status != FALLBACK, iterations=iterations, max_residual=max_residual, e=E, F=-F,
               M=-M, j=SEG + springs.range_base, extrapolated=extrapolated, unstable=unstable,
               ill_posed=np.zeros(R, dtype=bool), small_angle_exceeded=np.zeros(R, dtype=bool), messages={},
               increments=increments, fallback=status == FALLBACK)
    return out
