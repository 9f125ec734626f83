"""Solving the load step: globalized Newton on the whole piecewise system, or the paper's
range iteration (section 3.4, steps 3-8) for comparison.

Newton works on a batch of load cases at once (one vectorized evaluation serves them all,
each case with its own step length and its own stop).  Both methods stop on a bounded
number of iterations and a wall-clock limit, and both judge convergence the same way: the
largest equilibrium residual of the final state, re-evaluated with every spring on the
segment its deflection is actually on, must be below ``tolerances.RESIDUAL_TOL`` (N and
N m).  A case that fails says so, with the residual and what was tried.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from pms_analytic.model import tolerances as tol
from pms_analytic.model.tolerances import (ARMIJO, FD_STEP, FIRST_LOAD_STEP, LSTSQ_RCOND, MIN_LOAD_STEP, MIN_STEP,
                                           NEWTON_STALL, STEP_ITERATIONS, WATCHDOG)
from pms_analytic.statics.paper import Kinematics
from pms_analytic.model.rotations import principal_rotation_vector

METHODS: tuple[str, ...] = ("newton", "range-iteration")


@dataclass
class Outcome:
    """What a solve of one load step ended with.

    Attributes:
        x: (n,) final unknowns (SI).
        converged: True only when max_residual < RESIDUAL_TOL on the final state.
        iterations: Newton iterations (newton) or range updates (range-iteration).
        max_residual: largest equilibrium residual at x, N or N m.
        message: '' when converged; otherwise what stopped it and what was tried.
        strategy: how the answer was reached ('newton', 'load stepping (k increments)',
            'range iteration').
    """

    x: np.ndarray
    converged: bool
    iterations: int
    max_residual: float
    message: str = ""
    strategy: str = ""


def numerical_jacobian(kin: Kinematics, x: np.ndarray, rows: np.ndarray, r: np.ndarray | None = None,
                       segments: np.ndarray | None = None, *, central: bool = False) -> np.ndarray:
    """Finite-difference Jacobian (B, n, n) of the residual at x (B, n) (eq 30-31).

    Forward differences from the residual ``r`` at x (evaluated here when None), or central
    ones with ``central``; every perturbed column of every case goes into ONE stacked
    residual call, so the cost is one evaluation of B n (or 2 B n) rows."""
    B, n = x.shape
    h = FD_STEP * np.maximum(1.0, np.abs(x))  # (B, n): the step of each column
    cols = np.arange(n)
    signs = (1.0, -1.0) if central else (1.0,)
    xs = np.repeat(x[:, None, None, :], len(signs), axis=1).repeat(n, axis=2)  # (B, s, n, n)
    for k, sign in enumerate(signs):
        xs[:, k, cols, cols] += sign * h
    m = len(signs) * n
    seg = None if segments is None else np.repeat(segments, m, axis=0)
    rs = kin.residual(xs.reshape(B * m, n), np.repeat(rows, m), seg, jacobian=False)[0].reshape(B, len(signs), n, -1)
    if central:
        d = (rs[:, 0] - rs[:, 1]) / (2.0 * h[:, :, None])
    else:
        if r is None:
            r = kin.residual(x, rows, segments, jacobian=False)[0]
        d = (rs[:, 0] - r[:, None, :]) / h[:, :, None]
    return np.swapaxes(d, 1, 2)  # (B, rows of r, columns of x)


def _evaluate(kin: Kinematics, x, rows, segments, jacobian: bool = True):
    r, J = kin.residual(x, rows, segments, jacobian=jacobian)
    if jacobian and J is None:
        J = numerical_jacobian(kin, x, rows, r, segments)
    return r, J


def _directions(J: np.ndarray, r: np.ndarray, singular: bool) -> np.ndarray:
    """Newton directions (B, n); minimum-norm (least squares) where the system has a mechanism
    or a Jacobian is singular."""
    if not singular:
        try:
            dx = np.linalg.solve(J, -r[..., None])[..., 0]
        except np.linalg.LinAlgError:  # some Jacobian is exactly singular: solve those apart
            sign, _ = np.linalg.slogdet(J)
            dx = np.full(r.shape, np.nan)
            good = np.flatnonzero(sign != 0)
            if good.size:
                dx[good] = np.linalg.solve(J[good], -r[good, :, None])[..., 0]
        bad = np.flatnonzero(~np.isfinite(dx).all(axis=1))  # only these rows take the minimum-norm step
        for i in bad:
            dx[i] = np.linalg.lstsq(J[i], -r[i], rcond=LSTSQ_RCOND)[0]
        return dx
    return np.stack([np.linalg.lstsq(Ji, -ri, rcond=LSTSQ_RCOND)[0] for Ji, ri in zip(J, r)])


def _damping_factors() -> tuple[float, ...]:
    """The damping factors mu of ``_levenberg_marquardt`` in the order they are tried: 1e-6
    raised tenfold while below 1e12 (as the repeated products round them)."""
    mus, mu = [], 1e-6
    while mu < 1e12:
        mus.append(mu)
        mu *= 10.0
    return tuple(mus)


_LM_MUS = _damping_factors()
#: trials of one case evaluated in one residual call: the line search's and the damping's
_TRIALS_PER_CALL = 8
#: the most trial rows (all cases) in one residual call of the line search
_TRIAL_ROWS = 256


def _levenberg_marquardt(kin, x, row, r, J, segments):
    """A damped Gauss-Newton step (J^T J + mu diag) dx = -J^T r for one case, mu raised
    tenfold from 1e-6 until the merit drops; None if no mu below 1e12 does.  The trials are
    evaluated a few at a time in one stacked solve and one residual call (the first mu that
    lowers the merit is taken, as trying them one by one would)."""
    phi = 0.5 * r @ r
    JtJ = J.T @ J
    g = J.T @ r
    D = np.diag(np.maximum(np.diag(JtJ), 1e-12 * max(np.diag(JtJ).max(), 1.0)))
    seg = None if segments is None else segments[None]
    for start in range(0, len(_LM_MUS), _TRIALS_PER_CALL):
        mus = np.array(_LM_MUS[start : start + _TRIALS_PER_CALL])
        xt = x + np.linalg.solve(JtJ + mus[:, None, None] * D, -g[None, :, None])[..., 0]
        rows = np.full(len(mus), row)
        rt = kin.residual(xt, rows, None if seg is None else np.repeat(seg, len(mus), axis=0), jacobian=False)[0]
        for k in range(len(mus)):
            if np.isfinite(rt[k]).all() and 0.5 * rt[k] @ rt[k] < phi:
                return xt[k]
    return None


def newton(kin: Kinematics, x0: np.ndarray, rows: np.ndarray | None = None, *,
           segments: np.ndarray | None = None, singular: bool = False,
           max_iterations: int = tol.MAX_NEWTON_ITERATIONS, deadline: float | None = None,
           stall: int | None = None) -> list[Outcome]:
    """Globalized Newton on a batch x0 (B, n).

    Globalization by a watchdog (Chamberlain, Powell et al. 1982): full Newton steps are taken
    while the merit 0.5 |r|^2 reaches a new low at least every ``WATCHDOG`` steps (a full step
    on a piecewise-linear curve often raises the residual once, then lands); a case that stops
    making progress goes back to its best point and continues with Armijo backtracking, and
    where backtracking finds no decrease, with a Levenberg-Marquardt step.  With ``stall``
    (``solve_step`` gives NEWTON_STALL at the full load), a case whose residual |r| has not
    halved over ``stall`` iterations stops there (full steps that cycle through the same
    kinks, backtracking that creeps along one): not converged, for the load stepping to take.

    ``rows`` names the load case of each row (default 0..B-1); ``segments`` (B, 6 nc) holds
    every spring on a fixed segment (a fixed-range system); ``singular`` asks for
    minimum-norm steps (a known mechanism).  Stops at ``max_iterations`` or ``deadline``
    (time.perf_counter()) at the latest.  Without a ``deadline`` every case has its own
    budget of ``MAX_SOLVE_SECONDS``: each iteration's time is charged to the cases still
    iterating, shared equally, so that a large batch is never cut off as a whole (which would
    send every case to the one-by-one fallback)."""
    per_case = deadline is None
    deadline = deadline if deadline is not None else time.perf_counter() + tol.MAX_SOLVE_SECONDS
    x = np.array(x0, dtype=float, ndmin=2)
    B = x.shape[0]
    rows = np.arange(B) if rows is None else np.asarray(rows)

    def seg(idx):
        return None if segments is None else segments[idx]

    r, J = _evaluate(kin, x, rows, segments)
    phi = 0.5 * np.einsum("bi,bi->b", r, r)
    best_x, best_phi = x.copy(), phi.copy()
    since_best = np.zeros(B, dtype=int)
    careful = np.zeros(B, dtype=bool)  # True once a case has left the watchdog's full steps
    iterations = np.zeros(B, dtype=int)
    recent = np.full((stall or 1, B), np.inf)  # each case's merit of the last ``stall`` iterations, a ring
    done = np.zeros(B, dtype=bool)
    converged = np.zeros(B, dtype=bool)
    messages = [""] * B
    used_lm = np.zeros(B, dtype=bool)
    # per-case budgets: each iteration's time is shared equally by the cases still iterating,
    # and a case never rejoins them, so every active case has been charged the same: one number
    spent = 0.0
    clock = time.perf_counter()

    def stop(idx, it: int, why: str = "") -> None:
        for i in np.atleast_1d(idx):
            done[i], iterations[i], converged[i] = True, it, not why
            tried = "Newton" + (" with backtracking" if careful[i] else "") + (
                ", then Levenberg-Marquardt" if used_lm[i] else "")
            messages[i] = f"{why} ({tried})" if why else ""

    def commit(idx, xt, rt, Jt):
        x[idx], r[idx], J[idx] = xt, rt, Jt
        phi[idx] = 0.5 * np.einsum("bi,bi->b", rt, rt)

    for it in range(max_iterations + 1):
        worst = np.max(np.abs(r), axis=1)
        ok = ~done & (worst < tol.RESIDUAL_TOL)
        done[ok], converged[ok], iterations[ok] = True, True, it
        stop(np.flatnonzero(~done & ~np.isfinite(worst) & careful), it, "the residual is not finite (NaN or inf)")
        now = time.perf_counter()
        n_active = B - int(np.count_nonzero(done))
        if per_case and n_active:
            spent += (now - clock) / n_active
        clock = now
        stalled = np.zeros(B, dtype=bool)
        if stall:  # |r| not halved in ``stall`` iterations
            stalled = ~done & (phi > 0.25 * recent[it % stall])
            recent[it % stall] = phi
        if it == max_iterations:
            stop(np.flatnonzero(~done), it, f"no convergence in {max_iterations} iterations")
        elif stalled.any():
            stop(np.flatnonzero(stalled), it, f"stalled: |r| did not halve in {stall} iterations")
        elif per_case:
            if spent > tol.MAX_SOLVE_SECONDS:
                stop(np.flatnonzero(~done), it, f"time limit of {tol.MAX_SOLVE_SECONDS:g} s reached")
        elif now > deadline:
            stop(np.flatnonzero(~done), it, f"time limit of {tol.MAX_SOLVE_SECONDS:g} s reached")
        active = ~done
        if not active.any():
            break
        # the watchdog: a new low resets the count; a case without one for WATCHDOG steps
        # (or with a non-finite residual) goes back to its best point and turns careful
        improved = active & (phi < best_phi)
        best_x[improved], best_phi[improved] = x[improved], phi[improved]
        since_best[improved] = 0
        since_best[active & ~improved] += 1
        relapse = np.flatnonzero(active & ~careful & ((since_best > WATCHDOG) | ~np.isfinite(phi)))
        if relapse.size:
            careful[relapse] = True
            commit(relapse, best_x[relapse], *_evaluate(kin, best_x[relapse], rows[relapse], seg(relapse)))
        active = np.flatnonzero(active)
        dx = _directions(J[active], r[active], singular)
        bold = ~careful[active]
        if bold.any():  # full steps, no test
            idx = active[bold]
            xt = x[idx] + dx[bold]
            commit(idx, xt, *_evaluate(kin, xt, rows[idx], seg(idx)))
        pending = np.flatnonzero(~bold)
        t = np.ones(active.size)
        phi_start = phi[active]
        while pending.size:  # Armijo backtracking for the careful cases
            # each case's next trial steps t, t/2, t/4, ... (down to MIN_STEP) in one residual
            # call: the first that passes is the one trying them one by one would take
            idx = active[pending]
            per = max(1, min(_TRIALS_PER_CALL, _TRIAL_ROWS // pending.size))
            ts = t[pending, None] * 0.5 ** np.arange(per)  # exact: powers of two
            valid = ts >= MIN_STEP
            xt = x[idx, None, :] + ts[:, :, None] * dx[pending, None, :]
            # the trials' residuals alone (most trials are rejected); the Jacobian only where accepted
            counts = valid.sum(axis=1)
            rv = kin.residual(xt[valid], np.repeat(rows[idx], counts),
                              None if segments is None else np.repeat(segments[idx], counts, axis=0), jacobian=False)[0]
            phit = np.full(ts.shape, np.nan)
            phit[valid] = 0.5 * np.einsum("bi,bi->b", rv, rv)
            passed = valid & np.isfinite(phit) & (phit <= phi_start[pending, None] * (1.0 - 2.0 * ARMIJO * ts))
            ok = passed.any(axis=1)
            acc = idx[ok]
            if acc.size:
                first = np.argmax(passed[ok], axis=1)
                xa = xt[ok, first]
                commit(acc, xa, *_evaluate(kin, xa, rows[acc], seg(acc)))
            t[pending[~ok]] = ts[~ok, -1] * 0.5
            pending = pending[~ok]
            for p in pending[t[pending] < MIN_STEP]:  # no decrease along the step: damped Gauss-Newton
                i = active[p]
                used_lm[i] = True
                xi = _levenberg_marquardt(kin, x[i], rows[i], r[i], J[i], seg(i))
                if xi is None:
                    stop(i, it, "no step reduces the residual")
                    continue
                commit(np.array([i]), xi[None], *_evaluate(kin, xi[None], rows[i : i + 1],
                                                           None if segments is None else segments[i][None]))
            pending = pending[t[pending] >= MIN_STEP]
    worst = np.max(np.abs(r), axis=1)
    return [Outcome(x[i].copy(), bool(converged[i]), int(iterations[i]), float(worst[i]), messages[i]) for i in range(B)]


def range_iteration(kin: Kinematics, x0: np.ndarray, row: int, *, singular: bool = False,
                    max_iterations: int = tol.MAX_RANGE_ITERATIONS) -> Outcome:
    """The paper's procedure (section 3.4) for one case: assume each spring's range, solve the
    fixed-range system, recompute the ranges from the deflections, and repeat until they stop
    changing (steps 3-8).  A range set seen before (a cycle) or ``max_iterations`` stops it."""
    deadline = time.perf_counter() + tol.MAX_SOLVE_SECONDS
    rows = np.array([row])
    x = np.array(x0, dtype=float)[None]
    seg = kin.segments(x)  # step 3: the ranges the static deflections are in
    seen = {seg.tobytes()}

    def worst_at(y):
        return float(np.max(np.abs(kin.residual(y, rows, jacobian=False)[0])))

    for it in range(1, max_iterations + 1):
        inner = newton(kin, x, rows, segments=seg, singular=singular, deadline=deadline)[0]  # steps 6-7
        x = inner.x[None]
        new = kin.segments(x)  # steps 4, 5 and 8
        if np.array_equal(new, seg):
            worst = worst_at(x)
            if worst < tol.RESIDUAL_TOL:
                return Outcome(x[0], True, it, worst)
            return Outcome(x[0], False, it, worst, f"ranges settled but the residual is {worst:.3g} "
                                                 f"({inner.message or 'fixed-range solve'})")
        if new.tobytes() in seen:
            return Outcome(x[0], False, it, worst_at(x), "the range iteration cycles between range sets "
                                                        "(the non-convergence the paper warns of)")
        seen.add(new.tobytes())
        seg = new
    return Outcome(x[0], False, max_iterations, worst_at(x),
                   f"ranges still changing after {max_iterations} range iterations")


def load_stepping_rows(kin: Kinematics, x0: np.ndarray, rows: np.ndarray, *, singular: bool = False,
                       deadline: float | None = None) -> list[Outcome]:
    """Continuation in the load factor for several cases at once (x0 (B, n): each case's
    equilibrium at no load, ``rows`` (B,) its row in ``kin``): the load is applied in
    increments, each solved by Newton from the secant predictor (the line through the last
    two equilibria, the first increment from x0, extended to the increment's load factor:
    where the path bends at a kink it still starts nearer than the last equilibrium); an increment that fails
    is halved (the increment tried: the last one is cut to reach the full load), one that
    converges lets the next one double.  A case stops when its full load
    converges, its increment falls below ``MIN_LOAD_STEP`` or its time runs out.

    Every case has its own load factor, increment and stop: each round solves the next
    increment of every case still stepping in ONE batched Newton (``newton`` treats its rows
    independently), so a case's answer is what it gets stepping alone.  The time of a round
    is charged to the cases in it, shared equally (each has ``MAX_SOLVE_SECONDS``), unless
    ``deadline`` (time.perf_counter()) is given: then it stops every case still stepping."""
    x = np.array(x0, dtype=float, ndmin=2).copy()
    rows = np.asarray(rows, dtype=int).reshape(-1)
    B = rows.size
    scale = kin.ext.scale
    full = scale[rows].copy()
    lam = np.zeros(B)
    x_prev, lam_prev = x.copy(), np.zeros(B)
    step = np.full(B, FIRST_LOAD_STEP)
    total = np.zeros(B, dtype=int)
    steps = np.zeros(B, dtype=int)
    last_message = [""] * B
    last_residual = np.zeros(B)
    outcome: list[Outcome | None] = [None] * B
    spent = np.zeros(B)
    per_case = deadline is None

    def out_of_time(i: int | np.integer) -> bool:
        return bool(spent[i] > tol.MAX_SOLVE_SECONDS) if deadline is None else time.perf_counter() > deadline

    try:
        while True:
            active = np.flatnonzero([o is None for o in outcome])
            if not active.size:
                break
            target = np.minimum(1.0, lam[active] + step[active])
            scale[rows[active]] = full[active] * target
            clock = time.perf_counter()
            # no round outlasts the case with the most time left (its share of the round)
            until = clock + float(np.max(tol.MAX_SOLVE_SECONDS - spent[active])) * active.size if per_case \
                else deadline
            # the secant predictor: the path through the last two equilibria extended to the target
            gone = lam[active] - lam_prev[active]
            w = np.where(gone > 0, (target - lam[active]) / np.where(gone > 0, gone, 1.0), 0.0)
            start = x[active] + w[:, None] * (x[active] - x_prev[active])
            res = newton(kin, start, rows[active], singular=singular, max_iterations=STEP_ITERATIONS,
                         deadline=until)
            spent[active] += (time.perf_counter() - clock) / active.size
            for a, i in enumerate(active):
                o = res[a]
                total[i] += o.iterations
                last_message[i], last_residual[i] = o.message, o.max_residual
                if o.converged:
                    x_prev[i], lam_prev[i] = x[i], lam[i]
                    lam[i], x[i], steps[i] = target[a], o.x, steps[i] + 1
                    step[i] *= 2.0
                    if lam[i] >= 1.0:
                        outcome[i] = Outcome(x[i].copy(), True, int(total[i]), float(o.max_residual), "",
                                             f"load stepping ({steps[i]} increments)")
                    continue
                # halve the increment that failed (the one tried may have been cut to the full load:
                # halving the nominal one would retry the same increment)
                step[i] = 0.5 * min(step[i], 1.0 - lam[i])
                late = out_of_time(i)
                if step[i] < MIN_LOAD_STEP or late:
                    why = "time limit reached" if late else f"increment below {MIN_LOAD_STEP:g}"
                    outcome[i] = Outcome(x[i].copy(), False, int(total[i]), float("nan"),
                                         f"load stepping stalled at {lam[i]:.4g} of the load ({why}; last: "
                                         f"{o.message}): no equilibrium found beyond it - a limit point (e.g. "
                                         "a strut buckling) or a load the mount curves cannot carry")
    finally:
        scale[rows] = full
    return outcome  # type: ignore[return-value]


def load_stepping(kin: Kinematics, x0: np.ndarray, row: int, *, singular: bool = False,
                  deadline: float | None = None) -> Outcome:
    """``load_stepping_rows`` for one case (x0 (n,): its equilibrium at no load, ``row`` its
    row in ``kin``): continuation in the load factor; stops when the full load converges,
    the increment falls below ``MIN_LOAD_STEP`` or the time (``MAX_SOLVE_SECONDS``, or
    ``deadline``) runs out."""
    return load_stepping_rows(kin, np.asarray(x0, dtype=float)[None], np.array([row]), singular=singular,
                              deadline=deadline)[0]


def solve_step(kin: Kinematics, x0: np.ndarray, method: str = "newton", *, singular: bool = False) -> list[Outcome]:
    """Solve the load step of every case of ``kin`` (x0: (B, n)) by ``method``, then re-check
    the equilibrium of each final state independently of how it was reached.

    'newton': globalized Newton at the full load for the whole batch; the cases where it
    fails are solved again by load stepping from the static equilibrium, all at once
    (``load_stepping_rows``).  'range-iteration': the
    paper's procedure, case by case, with no fallback (it reports its failures)."""
    x0 = np.array(x0, dtype=float, ndmin=2)
    if method == "newton":
        outs = newton(kin, x0, singular=singular, stall=NEWTON_STALL)
        for o in outs:
            o.strategy = "newton"
        hard = np.array([i for i, o in enumerate(outs) if not o.converged], dtype=int)
        if hard.size:  # every failed case stepped at once, each with its own load factor
            retries = load_stepping_rows(kin, x0[hard], hard, singular=singular)
            for i, retry in zip(hard, retries):
                if retry.converged:
                    retry.iterations += outs[i].iterations
                    outs[i] = retry
                else:
                    outs[i].message = f"{outs[i].message}; then {retry.message}"
    elif method == "range-iteration":
        outs = [range_iteration(kin, x0[i], i, singular=singular) for i in range(len(x0))]
        for o in outs:
            o.strategy = "range iteration"
    else:
        raise ValueError(f"method must be one of {', '.join(METHODS)}: '{method}'")
    X = np.array([o.x for o in outs])
    if kin.name == "exact" and X.size:
        # Newton adds its steps to the rotation vectors, which may so pass a whole turn (an
        # answer of 111 deg reached as 831 deg): the same pose, reported at the principal value
        nb = kin.n // 6
        X = X.reshape(len(outs), nb, 6)
        X[:, :, 3:] = principal_rotation_vector(X[:, :, 3:])
        X = X.reshape(len(outs), kin.n)
        for o, x in zip(outs, X):
            o.x = x.copy()
    worst = np.max(np.abs(kin.residual(X, np.arange(len(outs)), jacobian=False)[0]), axis=1)
    for o, w in zip(outs, worst):  # the final state, free ranges
        if o.converged and not w < tol.RESIDUAL_TOL:
            o.converged = False
            o.message = "the final state fails the equilibrium check"
        o.max_residual = float(w)
    return outs
