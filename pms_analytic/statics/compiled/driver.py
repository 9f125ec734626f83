"""What every compiled (numba) kernel shares: the one decorator and the packed spring law.

Imported only where a kernel runs (``Options.engine == "compiled"``): importing numba costs
0.5-1.2 s, so ``pms solve``, ``pms modes`` and ``pms frf`` on one model never import this
module.  The kernels are compiled on first use and cached on disk (``cache=True``; numba's
``NUMBA_CACHE_DIR`` is honoured).

The spring law is the packed form of ``curves.PackedLaws`` (every law a padded piecewise
cubic), evaluated with the same arithmetic in the same order as ``PackedLaws.evaluate``, so
that the compiled and the numpy pipelines give the same numbers.

The Newton driver (``newton_driver``) is ``solver.newton`` for one row around any residual
kernel; every compiled kinematics wraps its own residual in it.  Compile-time rules kept
here: a kernel that Python calls (an entry point) is a plain module-level function (a
closure such as the driver is cached only inside the entry point that calls it), there are
as few entry points as variants (each one re-optimises everything it calls), and no slice
assignment in a kernel (its broadcasting checks cost seconds of compilation).  Measured on
the exact kernel (cold cache, 37-42 s of CPU down to about 20): a function that only kernels
call is a ``kernel(helper=True)``, compiled once per argument types (a called ``@kernel`` is
compiled again for every distinct constant integer argument); as few compiled layers as
possible between an entry point and its residual (every separately compiled function links
all it calls, and LLVM optimises and generates code for all of it again: 1.5-2.5 s a layer);
``inline`` only for a function that is small or called once (numba copies the inlined IR per
call site, at a cost that grows faster than its size); and the callers of a helper either all
helpers or all kernels (numba compiles a helper once per set of its caller's compile flags).
numba's cache
checks only the source file of the function it caches; ``kernel`` ties every kernel's cache
to all the kernel modules (``SOURCES_STAMP``), so that an edit of the driver or the spring
law recompiles the entry points that call them.
"""

from __future__ import annotations

import contextlib
import math
import signal
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np
from numba import njit
from numba.core import event
from numba.extending import register_jitable

from pms_analytic.model.tolerances import ARMIJO, MIN_STEP, NEWTON_STALL, RESIDUAL_TOL, STABILITY_TOL, WATCHDOG

__all__ = ["CONVERGED", "FIRST_RUN", "NEEDS_LM", "NEEDS_MIN_NORM", "NOT_CONVERGED", "first_run", "interrupt_held", "kernel", "lu_solve",
           "newton_driver", "spring", "stable", "workspace"]


FIRST_RUN = "compiling the batch kernel, first run only"  #: the one line a cold cache prints


class _FirstRun(event.Listener):
    """Says FIRST_RUN once per process on stderr when a kernel is being compiled (numba's
    compile event fires only when its on-disk cache has no entry for the call)."""

    said = False

    def on_start(self, ev) -> None:
        if not _FirstRun.said:
            _FirstRun.said = True
            print(FIRST_RUN, file=sys.stderr, flush=True)

    def on_end(self, ev) -> None:
        pass


@contextlib.contextmanager
def first_run() -> Iterator[None]:
    """Around a kernel call: the first compilation of a kernel (a cold cache) prints FIRST_RUN,
    and a Ctrl-C is held until the call returns (``interrupt_held``)."""
    with interrupt_held(), event.install_listener("numba:compile", _FirstRun()):
        yield


@contextlib.contextmanager
def interrupt_held() -> Iterator[None]:
    """A Ctrl-C (SIGINT) within it is raised as KeyboardInterrupt when it ends, not inside.

    A compiled kernel runs no Python code, so holding the signal costs nothing once it is
    compiled; while numba compiles it, a KeyboardInterrupt raised inside numba or llvmlite
    can land in a finalizer, where Python drops it ("Exception ignored": the run goes on as
    if no Ctrl-C had come), or leave a half-written cache.  Only where Python's own handler
    is in place, in the main thread; elsewhere it changes nothing."""
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield
        return
    came: list[int] = []
    signal.signal(signal.SIGINT, lambda signum, frame: came.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if came:
        raise KeyboardInterrupt


def kernel(function=None, *, parallel: bool = False, inline: bool = False, helper: bool = False,
           refcounts: bool = True):
    """``numba.njit`` with the project's settings: cached on disk, no Python objects.

    Use it bare (``@kernel``) or as ``@kernel(parallel=True)``.  A serial and a parallel
    variant of one kernel must be two Python functions: numba gives two dispatchers of one
    function one cache entry.  ``inline`` puts a small helper's code into each caller
    (numba's ``inline="always"``) instead of compiling it on its own: every separately
    compiled function costs its own pass through the compiler.  ``helper`` compiles a
    function that only kernels call once per argument types (numba's ``register_jitable``):
    a called ``njit`` dispatcher is compiled once more for each distinct constant integer
    argument (numba specialises on literal integers: ``_mm(W, QQ, RBT, RA)`` with slot
    constants was compiled 25 times), a helper is not; it is cached inside the kernels that
    call it, and Python calls the plain function.  ``refcounts=False`` compiles a kernel
    without numba's reference counts (its ``_nrt=False``): for a function called very often
    that allocates nothing and keeps no array past its return, where every array it takes
    out of a tuple costs an atomic increment and decrement per call (the paper residual,
    called six times a row with 25 arrays in its problem tuple: a tenth of the batch
    kernel's time; numba refuses to compile such a kernel if it allocates)."""
    if helper:  # no Python entry of its own (no wrapper to compile), no cache entry of its own
        register = register_jitable(no_cpython_wrapper=True, no_cfunc_wrapper=True)
        return register if function is None else register(function)
    settings = {"parallel": parallel, "inline": "always" if inline else "never"}
    if not refcounts:
        settings["_nrt"] = False

    def cached(f):
        try:
            dispatcher = njit(cache=True, **settings)(f)
        except RuntimeError:  # no writable cache folder at all (a read-only install, no NUMBA_CACHE_DIR,
            return njit(cache=False, **settings)(f)  # no writable home): compiled in memory, every process
        _tie_to_sources(dispatcher)
        return dispatcher

    return cached if function is None else cached(function)


#: the modules whose constants the kernels compile in (limits, tolerances, units), relative
#: to pms_analytic/
CONSTANT_SOURCES = ("model/tolerances.py", "model/units.py")


def _sources_stamp() -> tuple:
    """(name, mtime, size) of every kernel module of this package (statics/compiled/*.py) and
    of the modules whose constants they use."""
    here = Path(__file__).resolve().parent
    root = here.parents[1]
    paths = sorted(here.glob("*.py")) + [root / name for name in CONSTANT_SOURCES]
    return tuple((str(p.relative_to(root)), p.stat().st_mtime, p.stat().st_size) for p in paths)


SOURCES_STAMP = _sources_stamp()  #: what a cached kernel was compiled from


def _tie_to_sources(dispatcher) -> None:
    """Make the kernel's disk cache stale when any kernel module changes, not only the file
    that defines it (numba checks only that one, so an entry point would keep the old code of
    the driver or the spring law it calls): its index records SOURCES_STAMP beside numba's
    own stamp, and an index with another one is recompiled and overwritten."""
    cache_file = dispatcher._cache._cache_file
    cache_file._source_stamp = (cache_file._source_stamp, SOURCES_STAMP)


SHORT_TABLE = 8  #: up to this many breakpoints a law's segment is found by counting, beyond by bisection


@kernel
def _bisect(x: float, i: int, breakpoints: np.ndarray) -> int:
    """The number of breakpoints of law ``i`` below x, by bisection (a measured curve's
    hundred: 12 ns instead of 35 for 91 points).  A function of its own, not inlined into
    ``spring``: with this loop inlined beside the counting one, the kernels that evaluate
    five-range laws ran 1.7x slower (measured: 33 against 19 us per design-case)."""
    j = 0
    hi = breakpoints.shape[1]
    while j < hi:
        mid = (j + hi) >> 1
        if x > breakpoints[i, mid]:
            j = mid + 1
        else:
            hi = mid
    return j


@kernel(inline=True)
def spring(x: float, i: int, breakpoints: np.ndarray, origins: np.ndarray,
           coefficients: np.ndarray) -> tuple[float, float, int]:
    """Force, slope and 0-based segment of law ``i`` of a ``PackedLaws`` table at deflection
    ``x`` (segments half-open on the left: the number of breakpoints below x; +inf padding
    never counts).  The same Horner arithmetic as ``PackedLaws.evaluate_in``."""
    width = breakpoints.shape[1]
    if width <= SHORT_TABLE:  # a few: counted without a branch
        j = 0  # the number of breakpoints below x (they ascend; the +inf padding never counts)
        for m in range(width):
            j += x > breakpoints[i, m]
    else:
        j = _bisect(x, i, breakpoints)
    c3 = coefficients[i, j, 0]
    c2 = coefficients[i, j, 1]
    c1 = coefficients[i, j, 2]
    c0 = coefficients[i, j, 3]
    t = x - origins[i, j]
    if c3 == 0.0 and c2 == 0.0:  # a straight segment: Horner's form gives exactly this
        return c1 * t + c0, c1, j
    return ((c3 * t + c2) * t + c1) * t + c0, (3.0 * c3 * t + 2.0 * c2) * t + c1, j


# ---------------------------------------------------------------- dense small linear algebra

@kernel(inline=True)
def lu_solve(J: np.ndarray, r: np.ndarray, dx: np.ndarray, LU: np.ndarray) -> bool:
    """The Newton direction dx = -J^-1 r (n,) by Gaussian elimination with partial pivoting
    (what ``np.linalg.solve`` does, LAPACK's getrf order); ``LU`` (n, n) is scratch.  False
    when a pivot is exactly zero or dx is not finite (the numpy path then takes the
    minimum-norm step)."""
    n = r.shape[0]
    for i in range(n):
        dx[i] = -r[i]
        for j in range(n):
            LU[i, j] = J[i, j]
    for k in range(n):
        p = k
        big = abs(LU[k, k])
        for i in range(k + 1, n):
            v = abs(LU[i, k])
            if v > big:
                big = v
                p = i
        if big == 0.0:
            return False
        if p != k:
            for j in range(n):
                t = LU[k, j]
                LU[k, j] = LU[p, j]
                LU[p, j] = t
            t = dx[k]
            dx[k] = dx[p]
            dx[p] = t
        inv = 1.0 / LU[k, k]
        for i in range(k + 1, n):
            m = LU[i, k] * inv
            if m != 0.0:
                for j in range(k + 1, n):
                    LU[i, j] -= m * LU[k, j]
                dx[i] -= m * dx[k]
    for i in range(n - 1, -1, -1):
        s = dx[i]
        for j in range(i + 1, n):
            s -= LU[i, j] * dx[j]
        dx[i] = s / LU[i, i]
    for i in range(n):
        if not math.isfinite(dx[i]):
            return False
    return True


@kernel(inline=True)
def stable(K: np.ndarray, S: np.ndarray) -> bool:
    """``modes.is_stable`` of one tangent stiffness K (m, m): the symmetric part scaled to a
    unit diagonal has no eigenvalue below -STABILITY_TOL, i.e. it plus STABILITY_TOL I is
    positive definite, which a Cholesky factorisation decides (``S`` (m, m) is scratch).  A
    K with a non-finite entry is not judged unstable (False is returned only for a failed
    factorisation of a finite K)."""
    m = K.shape[0]
    for i in range(m):
        for j in range(m):
            if not math.isfinite(K[i, j]):
                return True
    big = 0.0
    for i in range(m):
        big = max(big, abs(K[i, i]))
    floor = 1e-12 * max(big, 1e-300)
    for i in range(m):
        for j in range(m):
            S[i, j] = 0.5 * (K[i, j] + K[j, i])
    for i in range(m):  # S[i, i] <- 1 / sqrt of the clipped diagonal, for the scaling
        S[i, i] = 1.0 / math.sqrt(max(abs(S[i, i]), floor))
    for i in range(m):
        for j in range(m):
            if i != j:
                S[i, j] *= S[i, i] * S[j, j]
    for i in range(m):  # the scaled diagonal: |d| / max(|d|, floor), with the sign of d
        S[i, i] = K[i, i] * S[i, i] * S[i, i] + STABILITY_TOL
    for k in range(m):  # Cholesky, lower triangle in place
        d = S[k, k]
        for j in range(k):
            d -= S[k, j] * S[k, j]
        if not d > 0.0:
            return False
        d = math.sqrt(d)
        S[k, k] = d
        for i in range(k + 1, m):
            v = S[i, k]
            for j in range(k):
                v -= S[i, j] * S[k, j]
            S[i, k] = v / d
    return True


# ---------------------------------------------------------------- the Newton driver

#: what ``newton`` ended with (its first return value)
CONVERGED = 0  #: max |r| < RESIDUAL_TOL at the final x
NOT_CONVERGED = 1  #: the iteration limit, or a non-finite residual after the relapse
NEEDS_MIN_NORM = 2  #: a Jacobian the LU cannot solve: the numpy path's minimum-norm step
NEEDS_LM = 3  #: backtracking found no decrease: the numpy path's Levenberg-Marquardt step

_START, _RELAPSE, _FULL, _TRIAL = range(4)  #: what ``newton``'s next point is


@kernel(inline=True)
def workspace(n: int) -> tuple:
    """The scratch arrays of one ``newton`` call for n unknowns, allocated once per chunk:
    (r, J, LU, dx, best_x, xt, rt, Jt, recent: the merits of the last ``stall`` iterations,
    at most NEWTON_STALL).  After ``newton`` returns, r (n,) and J (n, n) hold the residual and
    Jacobian at the final x."""
    return (np.empty(n), np.empty((n, n)), np.empty((n, n)), np.empty(n), np.empty(n), np.empty(n),
            np.empty(n), np.empty((n, n)), np.empty(NEWTON_STALL))


@kernel(inline=True)
def max_abs(r: np.ndarray) -> float:
    """max |r_i| as ``np.max(np.abs(r))``: NaN when any entry is NaN."""
    worst = 0.0
    for i in range(r.shape[0]):
        v = abs(r[i])
        if math.isnan(v):
            return v
        worst = max(worst, v)
    return worst


@kernel(inline=True)
def copy(src: np.ndarray, dst: np.ndarray) -> None:
    """dst[:] = src for vectors (a loop: slice assignment costs seconds of compilation)."""
    for i in range(src.shape[0]):
        dst[i] = src[i]


@kernel(inline=True)
def copy_matrix(src: np.ndarray, dst: np.ndarray) -> None:
    """dst[:, :] = src for matrices."""
    for i in range(src.shape[0]):
        for j in range(src.shape[1]):
            dst[i, j] = src[i, j]


@kernel(inline=True)
def half_square(r: np.ndarray) -> float:
    """The merit 0.5 |r|^2."""
    s = 0.0
    for i in range(r.shape[0]):
        s += r[i] * r[i]
    return 0.5 * s


def newton_driver(evaluate, inline: bool = True):
    """The globalized Newton of ``solver.newton`` for one row, compiled around a residual.

    ``evaluate(problem, x, r, J, jacobian)`` is a ``@kernel`` that writes the residual (n,)
    at x into r and, when ``jacobian``, its Jacobian dr/dx (n, n) into J; ``problem`` is
    whatever it needs (a tuple of arrays and numbers, passed through untouched).  The
    returned kernel ``newton(problem, x, work, max_iterations, stall) -> (status,
    iterations, worst)`` starts from x (n,) and leaves the final state in x, its residual and Jacobian
    in ``work`` (``workspace(n)``).

    The same steps as ``solver.newton``: full Newton steps while the merit 0.5 |r|^2
    reaches a new low at least every WATCHDOG steps; then a relapse to the best point and
    Armijo backtracking (sufficient decrease ARMIJO) down to a step of MIN_STEP; the stop
    rules (a converged row: max |r| < RESIDUAL_TOL, checked at the top of each iteration on
    the residual of the current x, so the answer is judged on its own final state with every
    spring on the segment its deflection is on; the iteration limit; with ``stall`` > 0
    (at most NEWTON_STALL), |r| not halved over ``stall`` iterations; a non-finite residual
    after the relapse).  What the numpy path does beyond that (the minimum-norm step of a
    singular Jacobian, Levenberg-Marquardt, load stepping) ends the row with status
    NEEDS_MIN_NORM, NEEDS_LM or NOT_CONVERGED for the caller to hand that row to
    ``solver.solve_step``.  No wall-clock limit: the iteration limit and MIN_STEP bound the
    work.  At a CONVERGED return the last evaluation was at the final x, so anything
    ``evaluate`` leaves in ``problem`` is of the final state too.

    ``evaluate`` is called at one place: every point the iteration takes (the start, the
    relapse to the best point, a full step, a trial step) is put into ``xt`` and evaluated
    there, and a point taken swaps its residual and Jacobian into the current state instead
    of copying them.  The residual is so compiled once into the driver, not once per kind of
    point: the paper kernel compiled in 13.6 s instead of 15.1 and ran 2 % faster (same
    numbers, bit for bit).

    Each factory call makes a new kernel; call it once per residual, at import.  With
    ``inline`` (for one call site) it is inlined into the kernel that calls it (compiled once
    there, not once on its own and again in the caller); without, it is a ``helper``:
    compiled once, whatever the number of call sites, and cached inside the entry point
    that calls it.  numba inlines a function by deep-copying its IR, once per call site, at
    a cost that grows faster than its size: the exact kernel (two call sites) compiled in
    37-42 s with the driver inlined, about 20 s without.
    """

    @kernel(inline=inline, helper=not inline)
    def newton(problem, x, work, max_iterations, stall):
        r0, J0, LU, dx, best_x, xt, rt, Jt, recent = work
        r, J = r0, J0  # the current state's residual and Jacobian (swapped with rt, Jt as points are taken)
        swapped = False
        n = x.shape[0]
        for k in range(NEWTON_STALL):
            recent[k] = math.inf
        status = NOT_CONVERGED
        it = 0
        worst = math.inf
        phi = best_phi = t = 0.0
        since_best = 0
        careful = False  # True once the row has left the watchdog's full steps
        step = _START  # what the point xt is: the start, the relapse to the best point, a full step, a trial step
        copy(x, xt)
        while True:
            evaluate(problem, xt, rt, Jt, True)  # the one call: the residual compiled in once, not per kind of point
            phit = half_square(rt)
            if step == _TRIAL and not (math.isfinite(phit) and phit <= phi * (1.0 - 2.0 * ARMIJO * t)):
                t *= 0.5  # Armijo backtracking
                if t < MIN_STEP:
                    status = NEEDS_LM
                    break
                for i in range(n):
                    xt[i] = x[i] + t * dx[i]
                continue
            copy(xt, x)  # xt is taken: it becomes the current state
            r, rt = rt, r
            J, Jt = Jt, J
            swapped = not swapped
            phi = phit
            if step == _START:
                best_phi = phi
                copy(x, best_x)
            if step != _RELAPSE:  # the top of an iteration (a relapse goes on with its own)
                if step != _START:
                    it += 1
                worst = max_abs(r)
                if worst < RESIDUAL_TOL:
                    status = CONVERGED
                    break
                if careful and not math.isfinite(worst):
                    break
                stalled = False
                if stall > 0:  # |r| not halved in ``stall`` iterations
                    stalled = phi > 0.25 * recent[it % stall]
                    recent[it % stall] = phi
                if it == max_iterations or stalled:
                    break
                if phi < best_phi:  # the watchdog: a new low resets the count
                    best_phi = phi
                    copy(x, best_x)
                    since_best = 0
                else:
                    since_best += 1
                if not careful and (since_best > WATCHDOG or not math.isfinite(phi)):
                    careful = True  # back to the best point, from now on with backtracking
                    copy(best_x, xt)
                    step = _RELAPSE
                    continue
            if not lu_solve(J, r, dx, LU):
                status = NEEDS_MIN_NORM
                break
            t = 1.0
            for i in range(n):
                xt[i] = x[i] + dx[i]
            step = _TRIAL if careful else _FULL  # a full step is taken without a test
        if swapped:  # the final residual and Jacobian where the caller reads them
            copy(r, r0)
            copy_matrix(J, J0)
        return status, it, worst

    return newton
