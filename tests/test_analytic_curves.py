"""Table 1 of the paper: the five-range law, written out independently here."""

import numpy as np
import pytest

from pms_analytic.model.curves import CurveSet, five_range, linear, tabulated

K = (800.0, 300.0, 60.0, 300.0, 800.0)
T = (-14.0, -9.0, 2.0, 5.0)  # the engine mount's w curve
#: round-off of a force k x + D computed two ways, N: terms of at most 1e4 N here with a
#: relative error of a few 1e-16 give 1e-12; 1e-9 leaves room and is still far below any
#: force that matters (the paper's tables: 0.1 N)
ROUND_OFF_N = 1e-9


def table1(x, k=K, t=T):
    """Force and range straight from Table 1's k and D columns."""
    k1, k2, k3, k4, k5 = k
    a, b, c, d = t
    if x <= a:
        return k1 * x - k1 * a + k2 * (a - b) + k3 * b, 1
    if x <= b:
        return k2 * x - k2 * b + k3 * b, 2
    if x <= c:
        return k3 * x, 3
    if x <= d:
        return k4 * x + k3 * c - k4 * c, 4
    return k5 * x + k3 * c - k4 * c + k4 * d - k5 * d, 5


@pytest.mark.parametrize("x", [-30.0, -14.0, -13.99, -9.0, -8.5, -1.0, 0.0, 2.0, 2.01, 4.0, 5.0, 5.5, 40.0])
def test_five_range_matches_table1(x):
    curve = five_range(K, T)
    f, slope, rng = curve.evaluate(x)
    f_ref, rng_ref = table1(x)
    assert f == pytest.approx(f_ref, abs=ROUND_OFF_N)
    assert rng == rng_ref
    assert slope == K[rng_ref - 1]


def test_five_range_is_continuous_at_every_tuning_point():
    """The lines of the two segments that meet at a tuning point give the same force there
    (Table 1's D column makes them meet), and the force just past it is on the next one."""
    curve = five_range(K, T)
    for j, p in enumerate(T):
        left = curve.slopes[j] * p + curve.intercepts[j]
        right = curve.slopes[j + 1] * p + curve.intercepts[j + 1]
        assert left == pytest.approx(right, abs=ROUND_OFF_N)
        assert curve.force(p) == pytest.approx(left, abs=ROUND_OFF_N)  # the segment ends at p
        h = 1e-6
        assert curve.force(p + h) == pytest.approx(right + curve.slopes[j + 1] * h, abs=ROUND_OFF_N)


def test_curve_passes_through_origin_with_k3():
    curve = five_range((800, 300, 85, 300, 800), (-12, -9, 0, 2))  # transmission w: c = 0
    assert curve.force(0.0) == 0.0
    assert curve.origin_slope == 85
    assert curve.evaluate(0.0)[2] == 3
    assert curve.evaluate(1e-12)[2] == 4


def test_linear_reports_range_3():
    f, k, rng = linear(15.0).evaluate(-100.0)
    assert (f, k, rng) == (-1500.0, 15.0, 3)


def test_tabulated_curve_interpolates_and_extrapolates():
    c = tabulated([[-5, -1000], [-2, -200], [0, 0], [3, 300], [6, 1500]])
    assert c.force(-1.0) == pytest.approx(-100.0, abs=ROUND_OFF_N)
    assert c.force(4.5) == pytest.approx(900.0, abs=ROUND_OFF_N)
    assert c.force(8.0) == pytest.approx(1500 + 400 * 2, abs=ROUND_OFF_N)  # last segment continued
    assert c.force(-6.0) == pytest.approx(-1000 - 800 / 3 * 1, abs=ROUND_OFF_N)
    # the point at the origin lies on the line from -2 to 3: not a breakpoint
    assert c.breakpoints == (-2.0, 3.0)
    assert c.evaluate(-1.0)[2] == 2 and c.evaluate(-3.0)[2] == 1 and c.evaluate(3.5)[2] == 3


def test_scaled_changes_units_only():
    c = five_range(K, T)
    si = c.scaled(1e-3, 1.0)  # mm -> m, N -> N
    for x in (-20.0, -10.0, 0.5, 3.0, 9.0):
        # the same law: the two forces differ by the round-off of the scaling (a few 1e-16)
        assert si.force(x * 1e-3) == pytest.approx(c.force(x), rel=1e-12)


def test_curve_set_equals_scalar_evaluation():
    curves = [five_range(K, T), linear(15.0), tabulated([[-1, -10], [0, 0], [2, 40]]),
              five_range((500, 250, 70, 250, 500), (-8, -3, 3, 8))]
    cs = CurveSet(curves)
    rng = np.random.default_rng(1)
    x = rng.uniform(-20, 20, size=(50, len(curves)))
    f, k, r = cs.evaluate(x)
    for i in range(50):
        for j, c in enumerate(curves):
            fe, ke, re = c.evaluate(float(x[i, j]))
            assert f[i, j] == pytest.approx(fe, abs=ROUND_OFF_N)
            assert (k[i, j], r[i, j]) == (ke, re)


def test_a_spring_law_that_leaves_out_a_member_cannot_be_built():
    from pms_analytic.model.curves import SpringLaw

    class Half(SpringLaw):  # force and tangent only
        breakpoints = ()

        def force(self, x: float) -> float:
            return 2.0 * x

        def tangent(self, x: float) -> float:
            return 2.0

    with pytest.raises(TypeError, match="abstract"):
        Half()  # type: ignore[abstract]


@pytest.mark.parametrize("slope", [None, 1.7])
def test_one_law_scaled_is_the_set_scaled(slope):
    """ScaledLaw (one law, plain Python) and CurveSet.scaled (numpy) are one view: the same
    numbers, bit for bit, and the scaled law's packed pieces give its forces to round-off."""
    from pms_analytic.model.curves import CurveSet, PackedLaws, ScaledLaw, pchip

    laws = [five_range((500, 250, 70, 250, 500), (-8, -3, 3, 8)), linear(15.0),
            pchip([(-6.0, -900.0), (-2.0, -150.0), (0.0, 0.0), (3.0, 240.0), (7.0, 1300.0)])]
    x = np.array([-9.5, -4.0, -0.3, 0.0, 2.9, 6.2, 11.0])
    force = np.array([1.3, 0.8, 1.1])
    ref_x = np.array([1.0, -2.0, 2.5])
    ref = None if slope is None else np.array([law.force(r) * c for law, r, c in zip(laws, ref_x, force)])
    tangent = None if slope is None else np.full(3, slope)
    cs = CurveSet(laws).scaled(force, tangent, ref)
    for xi in x:
        f, k, j = cs.evaluate(np.full(3, xi))
        for i, law in enumerate(laws):
            one = ScaledLaw(law, float(force[i]), slope, 0.0 if ref is None else float(ref[i]))
            assert one.evaluate(float(xi)) == (f[i], k[i], j[i])
            assert one.force(float(xi)) == f[i] and one.tangent(float(xi)) == k[i]
            packed = PackedLaws([one]).evaluate(np.array([xi]))
            assert packed[0][0] == pytest.approx(f[i], rel=1e-12, abs=1e-9)
            assert packed[1][0] == pytest.approx(k[i], rel=1e-12, abs=1e-9)
    if slope is not None:  # at the operating point the force is kept and the slope scaled
        one = ScaledLaw(laws[0], 1.0, slope, laws[0].force(1.0))
        assert one.force(1.0) == laws[0].force(1.0)
        assert one.tangent(1.0) == slope * laws[0].tangent(1.0)


def test_results_are_si_with_views_in_the_field_units(paper_model):
    from pms_analytic.model.units import DEG, MM
    from pms_analytic.statics.analysis import analyse

    paper_system = analyse(paper_model)
    c = paper_system.cases[0]
    assert c.cg_translation_mm == tuple(v / MM for v in c.cg_translation_m)
    assert c.cg_rotation_deg == tuple(v / DEG for v in c.cg_rotation_rad)
    m = c.mounts[0]
    assert m.deflection_mm == tuple(v / MM for v in m.deflection_m)
    assert m.rotation_deg == tuple(v / DEG for v in m.rotation_rad)
    # the SI numbers are the solver's: the CG of the kinematics at the solution
    t, r = paper_system.kinematics.cg(paper_system.solution(c.name))
    assert c.cg_translation_m == tuple(float(v) for v in t) and c.cg_rotation_rad == tuple(float(v) for v in r)
