"""The paper-kinematics batch, compiled: every row's Newton, final check, outputs and flags in
one call per chunk of rows (``Options.engine == "compiled"``).

A twin of ``kinematics.PaperKinematics`` (its residual, eq 4-25, and analytic Jacobian,
written per connection on scalars) driven by ``compiled.newton_driver`` (the steps of
``solver.newton``).  Row i is what the numpy engine gives for it, to round-off, with the
same flags: ``tests/test_compiled_paper.py`` holds the two engines equal.  A row the kernel
does not finish (``status`` not CONVERGED: Newton did not converge, or it needed the
minimum-norm or the Levenberg-Marquardt step) is left for ``solver.solve_step``, which the
caller (``batch.solve_designs``) runs on all such rows at once; so are designs with
mechanism modes (minimum-norm steps throughout).

Importing this module imports numba: only ``batch.solve_designs`` does, and only for the
compiled engine.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import prange

from pms_analytic.statics.compiled import driver as compiled
from pms_analytic.statics.compiled.driver import CONVERGED, kernel, newton_driver, spring
from pms_analytic.model.tolerances import MAX_NEWTON_ITERATIONS, NEWTON_STALL, SMALL_ANGLE_LIMIT_DEG
from pms_analytic.model.units import DEG


@kernel(inline=True)
def _cross(a0, a1, a2, b0, b1, b2):
    """a x b on components."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@kernel(inline=True)
def _skew_times(W, o, a0, a1, a2, m):
    """W[o] = [a~] W[m] (3 x 3 slots of the scratch W)."""
    for q in range(3):
        m0, m1, m2 = W[m, 0, q], W[m, 1, q], W[m, 2, q]
        W[o, 0, q] = a1 * m2 - a2 * m1
        W[o, 1, q] = a2 * m0 - a0 * m2
        W[o, 2, q] = a0 * m1 - a1 * m0


@kernel(inline=True)
def _times_skew(W, o, m, a0, a1, a2):
    """W[o] = W[m] [a~]."""
    for p in range(3):
        m0, m1, m2 = W[m, p, 0], W[m, p, 1], W[m, p, 2]
        W[o, p, 0] = m1 * a2 - m2 * a1
        W[o, p, 1] = m2 * a0 - m0 * a2
        W[o, p, 2] = m0 * a1 - m1 * a0


@kernel(inline=True)
def _skew_skew(W, o, s0, s1, s2, a0, a1, a2):
    """W[o] = [s~][a~] = a s^T - (s . a) I."""
    sa = s0 * a0 + s1 * a1 + s2 * a2
    W[o, 0, 0] = a0 * s0 - sa
    W[o, 0, 1] = a0 * s1
    W[o, 0, 2] = a0 * s2
    W[o, 1, 0] = a1 * s0
    W[o, 1, 1] = a1 * s1 - sa
    W[o, 1, 2] = a1 * s2
    W[o, 2, 0] = a2 * s0
    W[o, 2, 1] = a2 * s1
    W[o, 2, 2] = a2 * s2 - sa


# the 3 x 3 slots of the scratch W: Kt = A^T diag(k) A, Kr likewise, Kt [a~], Kt [b~],
# [Ra~] Kt, [Ra~] Kt [a~], [dF~][a~], [Rb~] Kt, [Ra~] Kt [b~], [Rb~] Kt [a~], [Rb~] Kt [b~], [dF~][b~]
KT, KR, KSA, KSB, SRAKT, SRAKSA, SDFSA, SRBKT, SRAKSB, SRBKSA, SRBKSB, SDFSB = range(12)
SLOTS = 12


@kernel(refcounts=False)
def evaluate(problem, x, r, J, jacobian):
    """The residual r (n,) at x (n,) of one row and, with ``jacobian``, its Jacobian J (n, n):
    ``kinematics.PaperKinematics.residual`` for one row.  Leaves the deflections, the forces on
    side B (PCS) and the segments of x in the problem's e, F, M, seg.

    Per connection: U_A = t_A + theta_A x arm_A (eq 4), e = e0 + A (U_A - U_B) and the
    rotations likewise (eq 7, 14-15, 25), F = A^T f(e), M = A^T m(phi) (eq 8-11); side A
    takes -F and -(R_A x F) + U_A x F0 - M with R_A = arm_A + U_A the updated arm (eq 12-13,
    19-24; the conventional model keeps the Table 2 arm), side B the opposite.

    At x = 0 (where Newton starts every row) everything but the load is that of the row's
    design alone: the first such evaluation of design d is kept in the problem's memo arrays
    and the design's next rows copy it (the load added last, as always: the same numbers)."""
    (nb, nc, ia, ib, A, arm_a, arm_b, moving, e0, F0, scale, ext, breakpoints, origins, coefficients,
     W, e, F, M, seg, d, memo_d, memo_r, memo_J, memo_e, memo_F, memo_M, memo_seg) = problem
    n = 6 * nb
    start = jacobian  # at x = 0 with the Jacobian: the same for every case of design d but the load
    for i in range(n):
        if x[i] != 0.0:
            start = False
            break
    if start and memo_d[0] == d:  # kept from the design's previous case: the same numbers, not computed again
        for i in range(n):
            r[i] = memo_r[i] + ext[i]
            for j in range(n):
                J[i, j] = memo_J[i, j]
        for i in range(6 * nc):
            e[i] = memo_e[i]
            seg[i] = memo_seg[i]
        for c in range(nc):
            for i in range(3):
                F[c, i] = memo_F[c, i]
                M[c, i] = memo_M[c, i]
        return
    for i in range(n):
        r[i] = 0.0
    if jacobian:
        for i in range(n):
            for j in range(n):
                J[i, j] = 0.0
    for c in range(nc):
        a = ia[c]
        b = ib[c]
        ta0 = ta1 = ta2 = tha0 = tha1 = tha2 = 0.0
        tb0 = tb1 = tb2 = thb0 = thb1 = thb2 = 0.0
        if a < nb:
            o = 6 * a
            ta0, ta1, ta2, tha0, tha1, tha2 = x[o], x[o + 1], x[o + 2], x[o + 3], x[o + 4], x[o + 5]
        if b < nb:
            o = 6 * b
            tb0, tb1, tb2, thb0, thb1, thb2 = x[o], x[o + 1], x[o + 2], x[o + 3], x[o + 4], x[o + 5]
        ra0, ra1, ra2 = arm_a[c, 0], arm_a[c, 1], arm_a[c, 2]
        rb0, rb1, rb2 = arm_b[c, 0], arm_b[c, 1], arm_b[c, 2]
        c0, c1, c2 = _cross(tha0, tha1, tha2, ra0, ra1, ra2)
        ua0, ua1, ua2 = ta0 + c0, ta1 + c1, ta2 + c2  # eq 4
        c0, c1, c2 = _cross(thb0, thb1, thb2, rb0, rb1, rb2)
        ub0, ub1, ub2 = tb0 + c0, tb1 + c1, tb2 + c2
        d0, d1, d2 = ua0 - ub0, ua1 - ub1, ua2 - ub2
        w0, w1, w2 = tha0 - thb0, tha1 - thb1, tha2 - thb2
        Fx = Fy = Fz = Mx = My = Mz = 0.0
        for i in range(3):
            it = 3 * c + i
            ir = 3 * nc + 3 * c + i
            et = e0[it] + (A[c, i, 0] * d0 + A[c, i, 1] * d1 + A[c, i, 2] * d2)  # eq 7
            er = e0[ir] + (A[c, i, 0] * w0 + A[c, i, 1] * w1 + A[c, i, 2] * w2)  # eq 25
            e[it] = et
            e[ir] = er
            f, k, j = spring(et, it, breakpoints, origins, coefficients)
            seg[it] = j
            f *= scale[it]
            k *= scale[it]
            g, kk, j = spring(er, ir, breakpoints, origins, coefficients)
            seg[ir] = j
            g *= scale[ir]
            kk *= scale[ir]
            Fx += A[c, i, 0] * f  # eq 8-11: F = A^T f
            Fy += A[c, i, 1] * f
            Fz += A[c, i, 2] * f
            Mx += A[c, i, 0] * g
            My += A[c, i, 1] * g
            Mz += A[c, i, 2] * g
            if jacobian:  # A^T diag(k) A, one rank-one term after the other
                for p in range(3):
                    ap = A[c, i, p]
                    for q in range(3):
                        aq = A[c, i, q]
                        if i == 0:
                            W[KT, p, q] = k * ap * aq
                            W[KR, p, q] = kk * ap * aq
                        else:
                            W[KT, p, q] += k * ap * aq
                            W[KR, p, q] += kk * ap * aq
        F[c, 0], F[c, 1], F[c, 2] = Fx, Fy, Fz
        M[c, 0], M[c, 1], M[c, 2] = Mx, My, Mz
        mov = moving[c]
        uam0, uam1, uam2 = mov * ua0, mov * ua1, mov * ua2
        ubm0, ubm1, ubm2 = mov * ub0, mov * ub1, mov * ub2
        Ra0, Ra1, Ra2 = ra0 + uam0, ra1 + uam1, ra2 + uam2  # the updated arm R* = R + U
        Rb0, Rb1, Rb2 = rb0 + ubm0, rb1 + ubm1, rb2 + ubm2
        p0, p1, p2 = F0[c, 0], F0[c, 1], F0[c, 2]
        if a < nb:  # eq 19-24
            o = 6 * a
            x0, x1, x2 = _cross(Ra0, Ra1, Ra2, Fx, Fy, Fz)
            y0, y1, y2 = _cross(uam0, uam1, uam2, p0, p1, p2)
            r[o] -= Fx
            r[o + 1] -= Fy
            r[o + 2] -= Fz
            r[o + 3] += -x0 + y0 - Mx
            r[o + 4] += -x1 + y1 - My
            r[o + 5] += -x2 + y2 - Mz
        if b < nb:
            o = 6 * b
            x0, x1, x2 = _cross(Rb0, Rb1, Rb2, Fx, Fy, Fz)
            y0, y1, y2 = _cross(ubm0, ubm1, ubm2, p0, p1, p2)
            r[o] += Fx
            r[o + 1] += Fy
            r[o + 2] += Fz
            r[o + 3] += x0 - y0 + Mx
            r[o + 4] += x1 - y1 + My
            r[o + 5] += x2 - y2 + Mz
        if not jacobian:
            continue
        # dF/dx_A = [Kt, -Kt [a~]], dF/dx_B = [-Kt, Kt [b~]]; the arm update adds [dF~] terms
        s0, s1, s2 = mov * (Fx - p0), mov * (Fy - p1), mov * (Fz - p2)
        _times_skew(W, KSA, KT, ra0, ra1, ra2)
        _times_skew(W, KSB, KT, rb0, rb1, rb2)
        if a < nb:
            oa = 6 * a
            _skew_times(W, SRAKT, Ra0, Ra1, Ra2, KT)
            _skew_times(W, SRAKSA, Ra0, Ra1, Ra2, KSA)
            _skew_skew(W, SDFSA, s0, s1, s2, ra0, ra1, ra2)
            for p in range(3):
                for q in range(3):
                    J[oa + p, oa + q] -= W[KT, p, q]
                    J[oa + p, oa + 3 + q] += W[KSA, p, q]
                    J[oa + 3 + p, oa + q] -= W[SRAKT, p, q]
                    J[oa + 3 + p, oa + 3 + q] += W[SRAKSA, p, q] - W[SDFSA, p, q] - W[KR, p, q]
            J[oa + 3, oa + 1] += -s2
            J[oa + 3, oa + 2] += s1
            J[oa + 4, oa + 0] += s2
            J[oa + 4, oa + 2] += -s0
            J[oa + 5, oa + 0] += -s1
            J[oa + 5, oa + 1] += s0
        if b < nb:
            ob = 6 * b
            _skew_times(W, SRBKT, Rb0, Rb1, Rb2, KT)
            _skew_times(W, SRBKSB, Rb0, Rb1, Rb2, KSB)
            _skew_skew(W, SDFSB, s0, s1, s2, rb0, rb1, rb2)
            for p in range(3):
                for q in range(3):
                    J[ob + p, ob + q] -= W[KT, p, q]
                    J[ob + p, ob + 3 + q] += W[KSB, p, q]
                    J[ob + 3 + p, ob + q] -= W[SRBKT, p, q]
                    J[ob + 3 + p, ob + 3 + q] += W[SRBKSB, p, q] + W[SDFSB, p, q] - W[KR, p, q]
            J[ob + 3, ob + 1] -= -s2
            J[ob + 3, ob + 2] -= s1
            J[ob + 4, ob + 0] -= s2
            J[ob + 4, ob + 2] -= -s0
            J[ob + 5, ob + 0] -= -s1
            J[ob + 5, ob + 1] -= s0
            if a < nb:
                _skew_times(W, SRAKSB, Ra0, Ra1, Ra2, KSB)
                _skew_times(W, SRBKSA, Rb0, Rb1, Rb2, KSA)
                for p in range(3):
                    for q in range(3):
                        J[oa + p, ob + q] += W[KT, p, q]  # rows of A, columns of B
                        J[oa + p, ob + 3 + q] -= W[KSB, p, q]
                        J[oa + 3 + p, ob + q] += W[SRAKT, p, q]
                        J[oa + 3 + p, ob + 3 + q] += W[KR, p, q] - W[SRAKSB, p, q]
                        J[ob + p, oa + q] += W[KT, p, q]  # rows of B, columns of A
                        J[ob + p, oa + 3 + q] -= W[KSA, p, q]
                        J[ob + 3 + p, oa + q] += W[SRBKT, p, q]
                        J[ob + 3 + p, oa + 3 + q] += W[KR, p, q] - W[SRBKSA, p, q]
    if start:  # kept for the design's next case
        memo_d[0] = d
        for i in range(n):
            memo_r[i] = r[i]
            for j in range(n):
                memo_J[i, j] = J[i, j]
        for i in range(6 * nc):
            memo_e[i] = e[i]
            memo_seg[i] = seg[i]
        for c in range(nc):
            for i in range(3):
                memo_F[c, i] = F[c, i]
                memo_M[c, i] = M[c, i]
    for i in range(n):  # the loads last, as the numpy residual adds them
        r[i] += ext[i]


_newton = newton_driver(evaluate)


@kernel
def solve_rows(r0, r1, nb, nc, ia, ib, A, arm_a, arm_b, geometry_of, moving, e0, F0, scale, loads, weight,
               design, breakpoints, origins, coefficients, low, high,
               X, E, F, M, seg, status, iterations, max_residual, unstable, extrapolated, small_angle):
    """Rows r0 .. r1-1 on this thread: Newton from the static equilibrium (x = 0), then the
    outputs of ``batch.solve_designs`` (SI; the caller converts to mm and deg) into the given
    arrays, and the flags: unstable (converged rows; the scaled symmetric part of K = -J at
    the answer, ``modes.is_stable``), extrapolated (a deflection beyond a curve's data),
    small_angle (a body turned more than SMALL_ANGLE_LIMIT_DEG).  ``status`` is the driver's:
    the outputs of a row that is not CONVERGED are left for the numpy path."""
    n = 6 * nb
    work = compiled.workspace(n)
    J = work[1]
    W = np.empty((SLOTS, 3, 3))
    K = np.empty((n, n))
    S = np.empty((n, n))
    ext = np.empty(n)
    Fw = np.empty((nc, 3))
    Mw = np.empty((nc, 3))
    memo_d = np.full(1, -1, dtype=np.int64)  # the design whose x = 0 evaluation the memo arrays hold
    memo_r = np.empty(n)
    memo_J = np.empty((n, n))
    memo_e = np.empty(6 * nc)
    memo_F = np.empty((nc, 3))
    memo_M = np.empty((nc, 3))
    memo_seg = np.empty(6 * nc, dtype=np.int64)
    for row in range(r0, r1):
        d = design[row]
        g = geometry_of[d]
        for i in range(n):  # every body's weight and the case's load (paper.ExternalLoads)
            ext[i] = weight[d, i]
        for i in range(6):
            ext[i] += loads[row, i]
        problem = (nb, nc, ia, ib, A[g], arm_a[g], arm_b[g], moving, e0[d], F0[d], scale[d], ext,
                   breakpoints, origins, coefficients, W, E[row], Fw, Mw, seg[row],
                   d, memo_d, memo_r, memo_J, memo_e, memo_F, memo_M, memo_seg)
        x = X[row]
        for i in range(n):
            x[i] = 0.0
        st, it, worst = _newton(problem, x, work, MAX_NEWTON_ITERATIONS, NEWTON_STALL)
        status[row] = st
        iterations[row] = it
        max_residual[row] = worst
        if st != CONVERGED:
            continue
        for c in range(nc):  # reactions on the supported body
            for i in range(3):
                F[row, c, i] = -Fw[c, i]
                M[row, c, i] = -Mw[c, i]
        beyond = False
        for i in range(6 * nc):
            v = E[row, i]
            if v < low[i] or v > high[i]:
                beyond = True
        extrapolated[row] = beyond
        turn = 0.0
        for b in range(nb):
            o = 6 * b + 3
            turn = max(turn, math.sqrt(x[o] * x[o] + x[o + 1] * x[o + 1] + x[o + 2] * x[o + 2]))
        small_angle[row] = turn / DEG > SMALL_ANGLE_LIMIT_DEG
        for i in range(n):
            for j in range(n):
                K[i, j] = -J[i, j]
        unstable[row] = not compiled.stable(K, S)


@kernel(parallel=True)
def solve_rows_parallel(chunks, nb, nc, ia, ib, A, arm_a, arm_b, geometry_of, moving, e0, F0, scale, loads, weight,
                        design, breakpoints, origins, coefficients, low, high,
                        X, E, F, M, seg, status, iterations, max_residual, unstable, extrapolated, small_angle):
    """``solve_rows`` of every row, the rows cut into ``chunks`` pieces run on numba's threads."""
    R = design.shape[0]
    for ch in prange(chunks):
        solve_rows(ch * R // chunks, (ch + 1) * R // chunks, nb, nc, ia, ib, A, arm_a, arm_b, geometry_of, moving,
                   e0, F0, scale, loads, weight, design, breakpoints, origins, coefficients, low, high,
                   X, E, F, M, seg, status, iterations, max_residual, unstable, extrapolated, small_angle)


@dataclass
class KernelRows:
    """What the kernel gives for R rows, SI (the arrays of ``batch.solve_designs``'s rows).

    Attributes:
        finished: (R,) the kernel converged on the row (its other fields are final); the
            rest are for ``solver.solve_step``.
        x: (R, n) the answer, m and rad.
        e: (R, 6 nc) deflections (translational, then rotational), m and rad.
        F, M: (R, nc, 3) reactions on the supported body (PCS), N and N m.
        segments: (R, 6 nc) 0-based segments (add the laws' range_base to report).
        iterations: (R,) Newton iterations.
        max_residual: (R,) largest equilibrium residual at x, N or N m.
        unstable, extrapolated, small_angle_exceeded: (R,) the flags.
    """

    finished: np.ndarray
    x: np.ndarray
    e: np.ndarray
    F: np.ndarray
    M: np.ndarray
    segments: np.ndarray
    iterations: np.ndarray
    max_residual: np.ndarray
    unstable: np.ndarray
    extrapolated: np.ndarray
    small_angle_exceeded: np.ndarray


def solve(asm, geo, static, eff, loads: np.ndarray, design: np.ndarray, threads: int = 1) -> KernelRows:
    """Rows (``loads`` (R, 6), ``design`` (R,)) of designs without mechanism modes through the
    kernel (``asm``, ``geo``, ``static``, ``eff``: the assembly, geometry, static steps and
    effects of ``batch.solve_designs``); ``threads`` > 1 runs the parallel variant on numba's
    threads."""
    R, n, nc = design.size, asm.n, len(asm.conns)
    nb = n // 6
    G = geo.A.shape[0]
    geometry_of = np.zeros(eff.spring_scale.shape[0], dtype=np.int64) if G == 1 else np.arange(G, dtype=np.int64)
    packed = asm.springs.packed
    ia = np.where(asm.body_a < 0, nb, asm.body_a).astype(np.int64)
    ib = np.where(asm.body_b < 0, nb, asm.body_b).astype(np.int64)
    F0 = np.einsum("dcji,dcj->dci", geo.A[geometry_of], static.f0[:, :3 * nc].reshape(-1, nc, 3))  # A^T f0, PCS
    out = KernelRows(np.zeros(R, dtype=bool), np.zeros((R, n)), np.zeros((R, 6 * nc)), np.zeros((R, nc, 3)),
                     np.zeros((R, nc, 3)), np.zeros((R, 6 * nc), dtype=np.int64), np.zeros(R, dtype=np.int64),
                     np.zeros(R), np.zeros(R, dtype=bool), np.zeros(R, dtype=bool), np.zeros(R, dtype=bool))
    status = np.zeros(R, dtype=np.int64)
    args = (nb, nc, ia, ib, np.ascontiguousarray(geo.A), np.ascontiguousarray(geo.arm_a),
            np.ascontiguousarray(geo.arm_b), geometry_of, np.ascontiguousarray(1.0 - asm.fixed_arm),
            np.ascontiguousarray(static.e0), np.ascontiguousarray(F0), np.ascontiguousarray(eff.spring_scale, dtype=float),
            np.ascontiguousarray(loads, dtype=float), np.ascontiguousarray(static.weight),
            np.ascontiguousarray(design, dtype=np.int64),
            np.ascontiguousarray(packed.breakpoints), np.ascontiguousarray(packed.origins),
            np.ascontiguousarray(packed.coefficients), asm.springs.data_low, asm.springs.data_high,
            out.x, out.e, out.F, out.M, out.segments, status, out.iterations, out.max_residual, out.unstable,
            out.extrapolated, out.small_angle_exceeded)
    with compiled.first_run():
        if threads > 1:
            solve_rows_parallel(8 * threads, *args)
        else:
            solve_rows(0, R, *args)
    out.finished[:] = status == CONVERGED
    return out


def solve_batch(asm, geo, static, eff, loads: np.ndarray, design: np.ndarray) -> dict:
    """``solve`` as the arrays of ``batch.solve_designs``'s numpy rows (X, converged,
    iterations, max_residual, e, F, M, j, the flags, messages), with ``fallback`` (R,): the
    rows the kernel did not finish, for the numpy path."""
    p = solve(asm, geo, static, eff, loads, design)
    R = design.size
    return {"X": p.x, "converged": p.finished.copy(), "iterations": p.iterations, "max_residual": p.max_residual,
            "e": p.e, "F": p.F, "M": p.M, "j": p.segments + asm.springs.range_base, "extrapolated": p.extrapolated,
            "unstable": p.unstable, "small_angle_exceeded": p.small_angle_exceeded,
            "ill_posed": np.zeros(R, dtype=bool), "messages": {}, "fallback": ~p.finished}
