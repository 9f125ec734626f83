"""The compiled Newton driver (pms_analytic.statics.compiled.driver.newton_driver) takes the steps of
solver.newton: the same iterates and iteration counts on a problem where the watchdog
relapses and the backtracking runs, and the same stop where the residual cannot go down."""

import numpy as np

from pms_analytic.statics.compiled import driver as compiled
from pms_analytic.model.tolerances import NEWTON_STALL
from pms_analytic.statics.newton import newton


@compiled.kernel
def _arctan(problem, x, r, J, jacobian):
    (a,) = problem
    n = x.shape[0]
    for i in range(n):
        r[i] = np.arctan(x[i]) - a[i]
        if jacobian:
            for j in range(n):
                J[i, j] = 0.0
            J[i, i] = 1.0 / (1.0 + x[i] * x[i])


_newton = compiled.newton_driver(_arctan)


@compiled.kernel
def _solve(a, x, max_iterations):
    return _newton((a,), x, compiled.workspace(x.shape[0]), max_iterations, 0)


@compiled.kernel
def _cubic(problem, x, r, J, jacobian):
    (c,) = problem
    r[0] = x[0] ** 3 - 2.0 * x[0] + c[0]
    if jacobian:
        J[0, 0] = 3.0 * x[0] ** 2 - 2.0


_newton_cubic = compiled.newton_driver(_cubic)


@compiled.kernel
def _solve_cubic(c, x, max_iterations, stall):
    return _newton_cubic((c,), x, compiled.workspace(1), max_iterations, stall)


class _Cubic:
    """x^3 - 2 x + c = 0 for solver.newton."""

    analytic_jacobian = True

    def __init__(self, c):
        self.c = c

    def residual(self, x, rows, segments=None, jacobian=True):
        r = x**3 - 2.0 * x + self.c[rows][:, None]
        return r, (3.0 * x**2 - 2.0)[:, :, None] if jacobian else None


class _Arctan:
    """The same residual for solver.newton."""

    analytic_jacobian = True

    def __init__(self, a):
        self.a = a

    def residual(self, x, rows, segments=None, jacobian=True):
        r = np.arctan(x) - self.a[rows]
        J = np.zeros(x.shape + x.shape[-1:])
        idx = np.arange(x.shape[1])
        J[:, idx, idx] = 1.0 / (1.0 + x * x)
        return r, J if jacobian else None


def test_driver_takes_the_steps_of_solver_newton():
    # arctan(x) = a: full Newton steps overshoot for |a| > 1.39 (the watchdog relapses and
    # the backtracking takes over), converge quadratically below
    a = np.array([[0.5, 1.2, 1.5], [1.45, -1.3, 0.1], [0.0, 0.0, 0.0], [1.55, 1.2, -1.5]])
    ref = newton(_Arctan(a), np.zeros_like(a))
    for i, o in enumerate(ref):
        x = np.zeros(3)
        status, iterations, worst = _solve(a[i], x, 50)
        assert status == compiled.CONVERGED and o.converged
        assert iterations == o.iterations
        assert np.max(np.abs(x - o.x)) < 1e-12 and worst == o.max_residual
    assert max(o.iterations for o in ref) > 6  # the hard rows went through the relapse


def test_driver_stops_where_the_residual_stalls_as_solver_newton_does():
    # x^3 - 2x + 2 from 0: full Newton steps cycle 0, 1, 0, 1 (the watchdog relapses), then
    # backtracking creeps towards the merit's local minimum at sqrt(2/3) (|r| = 0.91, no
    # root there): stopped once |r| has not halved in NEWTON_STALL iterations
    c = np.array([2.0, 0.5])
    ref = newton(_Cubic(c), np.zeros((2, 1)), stall=NEWTON_STALL)
    assert not ref[0].converged and ref[0].message.startswith("stalled") and ref[1].converged
    assert ref[0].iterations < 50 and abs(ref[0].x[0] - (2 / 3) ** 0.5) < 0.1
    for i, o in enumerate(ref):
        x = np.zeros(1)
        status, iterations, worst = _solve_cubic(c[i:i + 1], x, 50, NEWTON_STALL)
        assert status == (compiled.CONVERGED if o.converged else compiled.NOT_CONVERGED)
        assert iterations == o.iterations and x[0] == o.x[0] and worst == o.max_residual


def test_driver_stops_on_the_iteration_limit():
    x = np.zeros(3)
    status, iterations, _ = _solve(np.array([1.5, 1.5, 1.5]), x, 3)
    assert status == compiled.NOT_CONVERGED and iterations == 3


def test_every_kernel_cache_is_tied_to_all_kernel_modules():
    """numba checks a cached kernel against its own file only; an entry point that calls the
    driver or the spring law must be recompiled when driver.py changes, too."""
    from pms_analytic.statics.compiled import paper as compiled_paper, static as compiled_static

    for k in (compiled.spring, _solve, compiled_paper.solve_rows, compiled_paper.solve_rows_parallel,
              compiled_static.static_designs):
        stamp = k._cache._cache_file._source_stamp
        assert stamp[1] == compiled.SOURCES_STAMP
    names = [name for name, _, _ in compiled.SOURCES_STAMP]
    assert {"statics/compiled/driver.py", "statics/compiled/paper.py", "statics/compiled/static.py",
            "statics/compiled/exact.py", "model/tolerances.py", "model/units.py"} <= set(names)
