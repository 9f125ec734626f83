"""The static step of many designs, compiled (``Options.engine == "compiled"``): what
``batch.static_steps`` does for a design without mechanism modes, in one call.

Per design (docs/method.md section 7.1): the paper's k3 system K q = W (every spring at its
slope at zero, fixed arms, eq 8-11), then Newton on the curves themselves from there
(``assembly.carry_on_curves``: the tangent system solved, each step cut back to the lowest
potential energy along it, ``assembly._line_step``, whose zero of the energy's slope is found
here by a bracketed regula falsi to the numpy bisection's accuracy in a few evaluations
instead of sixty) until the residual is below
STATIC_TARGET or stops falling.  A design the kernel does not take is marked for the numpy
``static_steps``: one whose k3 or tangent stiffness is not certainly far from singular
(``MECHANISM_RCOND``: a mechanism, or a slope of zero, solved minimum-norm there), or whose
state is not finite.  The certificate: s_min >= 1 / |K^-1|_F, s_max <= |K|_F, and with
K = P^T L U (the factors the solve uses) |K^-1|_F = |U^-1 L^-1|_F <= |U^-1|_F |L^-1|_F, so
|K|_F |U^-1|_F |L^-1|_F <= 1 / MECHANISM_RCOND proves that no singular value is below
MECHANISM_RCOND s_max (the numpy path's cut), and the two paths then solve the same
full-rank systems.  The two triangular inverses cost a sixth of the n solves that
|K^-1|_F itself takes (the static step of 2000 designs of the paper model: 7.2 ms instead
of 11.3); the bound is looser, by 2.4 to 5.4 times on the k3 systems of the six example
models, which it still puts 6e-4 or less of the way to the cut.

Importing this module imports numba: only ``batch.solve_designs`` does, for the compiled
engine.
"""

from __future__ import annotations

import math

import numpy as np

from pms_analytic.statics.compiled.driver import first_run, kernel, spring
from pms_analytic.model.tolerances import (MAX_NEWTON_ITERATIONS, MECHANISM_RCOND, STATIC_BISECTIONS, STATIC_STALL,
                                           STATIC_TARGET)

EPS = 2.0**-52  #: the line step's zero is found to this relative bracket (the numpy bisection's accuracy)
DONE = 0  #: the kernel's static step is final
NUMPY = 1  #: the design is left to the numpy ``static_steps``


@kernel(helper=True)
def _residual(B, q, w, scale, breakpoints, origins, coefficients, e, f, k, r):
    """r = w - B^T F(B q) at q (``assembly.static_residual``), with the deflections e, the
    forces f and the slopes k (scaled) it leaves."""
    m, n = B.shape
    for i in range(m):
        s = 0.0
        for j in range(n):
            s += B[i, j] * q[j]
        e[i] = s
        fi, ki, _ = spring(s, i, breakpoints, origins, coefficients)
        f[i] = fi * scale[i]
        k[i] = ki * scale[i]
    worst = 0.0
    for j in range(n):
        s = 0.0
        for i in range(m):
            s += B[i, j] * f[i]
        r[j] = w[j] - s
        v = abs(r[j])
        worst = math.nan if (math.isnan(v) or math.isnan(worst)) else max(worst, v)
    return worst


@kernel(inline=True)
def _stiffness(B, k, K):
    """K = B^T diag(k) B (``assembly.stiffness_matrix``)."""
    m, n = B.shape
    for a in range(n):
        for b in range(n):
            K[a, b] = 0.0
    for i in range(m):
        ki = k[i]
        for a in range(n):
            bi = ki * B[i, a]
            if bi != 0.0:
                for b in range(n):
                    K[a, b] += bi * B[i, b]


@kernel(inline=True)
def _substitute(LU, piv, b, x):
    """x = K^-1 b from the factors of ``_certain_solve`` (row swaps ``piv``)."""
    n = b.shape[0]
    for i in range(n):
        x[i] = b[i]
    for k in range(n):  # the row swaps first: the factorisation swapped whole rows, multipliers too
        p = piv[k]
        if p != k:
            t = x[k]
            x[k] = x[p]
            x[p] = t
    for k in range(n):
        for i in range(k + 1, n):
            x[i] -= LU[i, k] * x[k]
    for i in range(n - 1, -1, -1):
        v = x[i]
        for j in range(i + 1, n):
            v -= LU[i, j] * x[j]
        x[i] = v / LU[i, i]


@kernel(helper=True)
def _certain_solve(K, rhs, dx, LU, piv, col):
    """dx = K^-1 rhs when K is certainly far from singular (|K|_F |U^-1|_F |L^-1|_F <= 1 /
    MECHANISM_RCOND, from the triangular inverses of K's factors); False otherwise.  One LU
    factorisation with partial pivoting (multipliers kept below the diagonal), then
    substitutions."""
    n = K.shape[0]
    norm_k = 0.0
    for a in range(n):
        for b in range(n):
            LU[a, b] = K[a, b]
            norm_k += K[a, b] * K[a, b]
    for k in range(n):
        p = k
        big = abs(LU[k, k])
        for i in range(k + 1, n):
            if abs(LU[i, k]) > big:
                big = abs(LU[i, k])
                p = i
        if big == 0.0:
            return False
        piv[k] = p
        if p != k:
            for j in range(n):
                t = LU[k, j]
                LU[k, j] = LU[p, j]
                LU[p, j] = t
        for i in range(k + 1, n):
            m = LU[i, k] / LU[k, k]
            LU[i, k] = m
            if m != 0.0:
                for j in range(k + 1, n):
                    LU[i, j] -= m * LU[k, j]
    # |K^-1|_F = |U^-1 L^-1 P|_F <= |U^-1|_F |L^-1|_F, each from its triangular inverse
    # (column a of L^-1 by forward substitution, of U^-1 by back substitution)
    norm_l = 0.0
    for a in range(n):
        for b in range(a):
            col[b] = 0.0
        col[a] = 1.0
        for b in range(a + 1, n):
            v = 0.0
            for j in range(a, b):
                v -= LU[b, j] * col[j]
            col[b] = v
        for b in range(a, n):
            norm_l += col[b] * col[b]
    norm_u = 0.0
    for a in range(n):
        col[a] = 1.0 / LU[a, a]
        for b in range(a - 1, -1, -1):
            v = 0.0
            for j in range(b + 1, a + 1):
                v -= LU[b, j] * col[j]
            col[b] = v / LU[b, b]
        for b in range(a + 1):
            norm_u += col[b] * col[b]
    if not math.sqrt(norm_k) * math.sqrt(norm_l) * math.sqrt(norm_u) <= 1.0 / MECHANISM_RCOND:
        return False
    _substitute(LU, piv, rhs, dx)
    for b in range(n):
        if not math.isfinite(dx[b]):
            return False
    return True


@kernel(helper=True)
def _slope(Bq, Bdq, dq_w, t, scale, breakpoints, origins, coefficients):
    """-dq . r(q + t dq) = -dq . w + (B dq) . F(B q + t B dq): the potential energy's slope
    along dq (``assembly._line_step``), from the deflections B q and their rates B dq.  A
    helper, not inlined at its two call sites: 1 s less of cold compilation, the same run
    time."""
    s = -dq_w
    for i in range(Bq.shape[0]):
        f, _, _ = spring(Bq[i] + t * Bdq[i], i, breakpoints, origins, coefficients)
        s += Bdq[i] * (f * scale[i])
    return s


@kernel
def static_designs(B, geometry_of, origin_slopes, scale, weight, breakpoints, origins, coefficients,
                   q, e0, f0, k0, worst, iterations, status):
    """The static step of every design d (B (G, 6 nc, n) per geometry, ``geometry_of`` (D,)
    the geometry of each design, ``scale`` (D, 6 nc) the force factors, ``weight`` (D, n),
    N): q (D, n), e0, f0, k0 (D, 6 nc), the largest residual and the Newton iterations on
    the curves, and ``status`` DONE or NUMPY."""
    D = scale.shape[0]
    m, n = B.shape[1], B.shape[2]
    K = np.empty((n, n))
    LU = np.empty((n, n))
    w = np.empty(n)
    r = np.empty(n)
    dq = np.empty(n)
    col = np.empty(n)
    Bdq = np.empty(m)
    piv = np.empty(n, dtype=np.int64)
    k3 = np.empty(m)
    e = np.empty(m)
    f = np.empty(m)
    k = np.empty(m)
    for d in range(D):
        Bd = B[geometry_of[d]]
        s = scale[d]
        x = q[d]
        for j in range(n):  # every body's weight (assembly.design_weights)
            w[j] = weight[d, j]
        for i in range(m):
            k3[i] = origin_slopes[i] * s[i]
        _stiffness(Bd, k3, K)  # eq 8-11, fixed arms
        status[d] = NUMPY
        if not _certain_solve(K, w, x, LU, piv, col):
            continue
        # Newton on the curves from the k3 solution (assembly.carry_on_curves)
        big = _residual(Bd, x, w, s, breakpoints, origins, coefficients, e, f, k, r)
        best, stalled, it = big, 0, 0
        ok = True
        while big > STATIC_TARGET and it < MAX_NEWTON_ITERATIONS and stalled < STATIC_STALL:
            _stiffness(Bd, k, K)
            if not _certain_solve(K, r, dq, LU, piv, col):
                ok = False
                break
            descent = 0.0
            for j in range(n):
                descent += dq[j] * r[j]
            if not descent > 0.0:
                break  # no descent direction: the curves cannot carry the weight any further
            dq_w = 0.0
            for j in range(n):
                dq_w += dq[j] * w[j]
            for i in range(m):  # e = B q is at hand; B dq
                v = 0.0
                for j in range(n):
                    v += Bd[i, j] * dq[j]
                Bdq[i] = v
            t = 1.0
            s_hi = _slope(e, Bdq, dq_w, 1.0, s, breakpoints, origins, coefficients)
            if s_hi > 0.0:  # the zero of the slope in (0, 1): Illinois' regula falsi, bracketed
                lo, hi, s_lo, side = 0.0, 1.0, -descent, 0
                for _ in range(STATIC_BISECTIONS):
                    mid = (lo * s_hi - hi * s_lo) / (s_hi - s_lo)
                    if not lo < mid < hi:
                        mid = 0.5 * (lo + hi)
                    v = _slope(e, Bdq, dq_w, mid, s, breakpoints, origins, coefficients)
                    if v > 0.0:
                        hi, s_hi = mid, v
                        if side == 1:
                            s_lo *= 0.5
                        side = 1
                    else:
                        lo, s_lo = mid, v
                        if side == -1:
                            s_hi *= 0.5
                        side = -1
                    if v == 0.0 or hi - lo <= 4.0 * EPS * hi:
                        break
                t = hi if lo == 0.0 else lo
            for j in range(n):
                x[j] += t * dq[j]
            it += 1
            big = _residual(Bd, x, w, s, breakpoints, origins, coefficients, e, f, k, r)
            if not math.isfinite(big):
                big = math.inf
            stalled = 0 if big < best else stalled + 1
            best = min(best, big)
        if not ok:
            continue
        for i in range(m):  # the last residual was at the final x: its deflections, forces and slopes
            e0[d, i] = e[i]
            f0[d, i] = f[i]
            k0[d, i] = k[i]
        finite = True
        for i in range(m):
            finite = finite and math.isfinite(e0[d, i]) and math.isfinite(f0[d, i])
        if not finite:
            continue
        worst[d] = big
        iterations[d] = it
        status[d] = DONE


def solve(B: np.ndarray, geometry_of: np.ndarray, springs, scale: np.ndarray,
          weight: np.ndarray) -> tuple[np.ndarray, ...]:
    """The static step of D designs through the kernel: (q, e0, f0, k0, worst, iterations,
    done), with ``done`` (D,) False for the designs left to the numpy path.  ``springs`` is
    the assembly's ``CurveSet``; the other arguments as ``static_designs`` takes them."""
    D, m, n = scale.shape[0], B.shape[1], B.shape[2]
    q, e0, f0, k0 = np.zeros((D, n)), np.zeros((D, m)), np.zeros((D, m)), np.zeros((D, m))
    worst, iterations, status = np.zeros(D), np.zeros(D, dtype=np.int64), np.zeros(D, dtype=np.int64)
    p = springs.packed
    with first_run():
        static_designs(np.ascontiguousarray(B), geometry_of.astype(np.int64), springs.origin_slopes,
                       np.ascontiguousarray(scale, dtype=float), np.ascontiguousarray(weight), p.breakpoints,
                       p.origins, p.coefficients, q, e0, f0, k0, worst, iterations, status)
    return q, e0, f0, k0, worst, iterations, status == DONE
