"""The compiled spring law (pms_analytic.statics.compiled.driver.spring) gives bit for bit what the numpy
packed form (curves.PackedLaws) gives, for every kind of law in one table."""

import numpy as np

from pms_analytic.model.curves import CurveSet, five_range, linear, pchip, tabulated


def test_compiled_spring_equals_packed_numpy_evaluation():
    from pms_analytic.statics.compiled.driver import spring

    cs = CurveSet([five_range((500, 250, 70, 250, 500), (-8, -3, 3, 8)), linear(15.0),
                   tabulated([[-1, -10], [0, 0], [2, 40]]), pchip([[-2, -30], [-1, -10], [0, 0], [1, 12], [3, 80]])])
    p = cs.packed
    x = np.random.default_rng(0).uniform(-10, 10, (300, 4))
    x[0] = [-8.0, 0.0, 2.0, -1.0]  # on breakpoints: the segment on the left
    f, k, j = p.evaluate(x)
    got = np.array([[spring(x[r, i], i, p.breakpoints, p.origins, p.coefficients) for i in range(4)]
                    for r in range(len(x))])
    assert np.array_equal(got[..., 0], f)
    assert np.array_equal(got[..., 1], k)
    assert np.array_equal(got[..., 2].astype(int), j)


def test_compiled_spring_on_long_tables_finds_the_same_segments():
    """A measured curve of many points (the segment found by bisection, not by counting)."""
    from pms_analytic.statics.compiled.driver import SHORT_TABLE, spring

    xs = np.linspace(-10, 6, 80)
    pts = np.column_stack([xs, 20 * xs + 3 * xs * np.abs(xs)])
    cs = CurveSet([pchip(pts), tabulated(pts[::3]), linear(15.0), five_range((500, 250, 70, 250, 500), (-8, -3, 3, 8))])
    p = cs.packed
    assert p.breakpoints.shape[1] > SHORT_TABLE
    x = np.random.default_rng(1).uniform(-12, 8, (400, 4))
    x[0, :2] = xs[10], xs[30]  # on breakpoints: the segment on the left
    f, k, j = p.evaluate(x)
    got = np.array([[spring(x[r, i], i, p.breakpoints, p.origins, p.coefficients) for i in range(4)]
                    for r in range(len(x))])
    assert np.array_equal(got[..., 0], f)
    assert np.array_equal(got[..., 1], k)
    assert np.array_equal(got[..., 2].astype(int), j)
