"""Measured curves: a rig's CSV read into a spring law (linear or pchip), its zero offset and
its loops, checked against values worked out by hand and against an independent
implementation of the monotone cubic (Fritsch-Carlson slopes, Hermite cubics)."""

import math

import numpy as np
import pytest

from pms_analytic.model.curves import CurveSet, Pchip, decode, five_range, linear, pchip, tabulated
from pms_analytic.model.measured import CurveDataError, curve_points, parse_csv, rows_from_points, split_loop
from pms_analytic.model.reader import parse_model, read_model

#: the small rig file of these tests: deflection mm, force N
CSV = """# engine mount w, quasi-static rig, 2 mm/min
deflection_mm,force_N
-2, -50
-1, -10
0, 0     # the free mount
1, 8
3, 40
"""
X = [-2.0, -1.0, 0.0, 1.0, 3.0]
F = [-50.0, -10.0, 0.0, 8.0, 40.0]


def hand_pchip_slopes(x, f):
    """The monotone slopes of Fritsch & Carlson (1980) with the three-point ends of Fritsch &
    Butland (1984), written out here: at an interior point the weighted harmonic mean of the
    neighbouring secants (0 where they differ in sign), at an end the one-sided three-point
    slope, limited to keep its sign and to 3 times the end secant."""
    h = np.diff(x)
    s = np.diff(f) / h
    d = np.zeros(len(x))
    for k in range(1, len(x) - 1):
        if s[k - 1] * s[k] <= 0:
            continue
        w1, w2 = 2 * h[k] + h[k - 1], h[k] + 2 * h[k - 1]
        d[k] = (w1 + w2) / (w1 / s[k - 1] + w2 / s[k])

    def end(h0, h1, s0, s1):
        e = ((2 * h0 + h1) * s0 - h0 * s1) / (h0 + h1)
        if np.sign(e) != np.sign(s0):
            return 0.0
        if np.sign(s0) != np.sign(s1) and abs(e) > 3 * abs(s0):
            return 3 * s0
        return e

    d[0] = end(h[0], h[1], s[0], s[1])
    d[-1] = end(h[-1], h[-2], s[-1], s[-2])
    return d


def hand_hermite(x, f, d, t):
    """The cubic Hermite interpolant through (x, f) with slopes d at t; straight beyond the
    ends with the end slopes."""
    if t <= x[0]:
        return f[0] + d[0] * (t - x[0])
    if t >= x[-1]:
        return f[-1] + d[-1] * (t - x[-1])
    k = int(np.searchsorted(x, t)) - 1
    h = x[k + 1] - x[k]
    u = (t - x[k]) / h
    h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
    return h00 * f[k] + h10 * h * d[k] + h01 * f[k + 1] + h11 * h * d[k + 1]


def test_hand_slopes_of_the_small_file():
    # worked out by hand: secants 40, 10, 8, 16 over h = 1, 1, 1, 2
    d = hand_pchip_slopes(np.array(X), np.array(F))
    assert d[0] == pytest.approx((3 * 40 - 10) / 2)  # 55
    assert d[1] == pytest.approx(6 / (3 / 40 + 3 / 10))  # 16
    assert d[2] == pytest.approx(6 / (3 / 10 + 3 / 8))  # 80/9
    assert d[3] == pytest.approx(9 / (5 / 8 + 4 / 16))  # 72/7
    assert d[4] == pytest.approx(((2 * 2 + 1) * 16 - 2 * 8) / 3)  # 64/3


def test_pchip_law_is_the_monotone_cubic_worked_out_by_hand():
    law = pchip(list(zip(X, F)))
    d = hand_pchip_slopes(np.array(X), np.array(F))
    # F(0.5) by hand: Hermite on [0, 1] with slopes 80/9 and 72/7
    assert law.force(0.5) == pytest.approx(4 + 0.125 * (80 / 9 - 72 / 7), rel=1e-14)
    assert law.force(4.0) == pytest.approx(40 + 64 / 3, rel=1e-14)  # straight on, end slope
    assert law.force(-3.0) == pytest.approx(-50 - 55, rel=1e-14)
    for t in np.linspace(-4.0, 5.0, 181):
        assert law.force(t) == pytest.approx(hand_hermite(X, F, d, t), rel=1e-13, abs=1e-12)
    for xk, fk, dk in zip(X, F, d):  # through every point, with its slope
        assert law.force(xk) == pytest.approx(fk, abs=1e-12)
        assert law.tangent(xk) == pytest.approx(dk, rel=1e-13)
    # the slope is continuous at every knot (left and right slopes meet)
    for xk in X:
        assert law.tangent(xk - 1e-9) == pytest.approx(law.tangent(xk + 1e-9), rel=1e-6)


def test_pchip_segments_extrapolation_and_slopes():
    law = pchip(list(zip(X, F)))
    assert law.data_range == (-2.0, 3.0) and law.knots == tuple(X)
    assert law.evaluate(-2.5)[2] == 1 and law.evaluate(-2.0)[2] == 1 and law.evaluate(-1.5)[2] == 2
    assert law.evaluate(0.5)[2] == 4 and law.evaluate(3.0)[2] == 5 and law.evaluate(3.1)[2] == 6
    assert law.index_name == "segment" and law.beyond_data(3.1) and not law.beyond_data(3.0)
    assert law.origin_slope == pytest.approx(80 / 9)
    grid = np.linspace(-3, 4, 7001)
    slopes = [law.tangent(t) for t in grid]
    assert min(slopes) >= 0.0  # monotone data, monotone law
    assert max(slopes) <= law.max_slope * (1 + 1e-12) and max(slopes) >= law.max_slope * (1 - 1e-4)
    assert not law.is_zero and pchip([(-1, 0), (0, 0), (1, 0)]).is_zero


def test_pchip_encode_decode_scaled():
    law = pchip(list(zip(X, F)), measured=list(zip(X, F)))
    back = decode(law.encode())
    assert isinstance(back, Pchip) and back == law
    assert all(back.force(t) == law.force(t) for t in np.linspace(-3, 4, 71))
    si = law.scaled(1e-3, 1.0)  # mm -> m
    for t in (-2.5, -1.2, 0.3, 2.0, 3.5):
        assert si.force(t * 1e-3) == pytest.approx(law.force(t), rel=1e-12)
        assert si.tangent(t * 1e-3) == pytest.approx(law.tangent(t) * 1e3, rel=1e-12)
    np.testing.assert_allclose(si.measured[0], (-2e-3, -50.0), rtol=1e-15)
    with pytest.raises(ValueError):
        decode(law.encode()[:-1])


def test_curve_set_of_mixed_laws_equals_scalar_evaluation():
    curves = [pchip(list(zip(X, F))), five_range((800, 300, 60, 300, 800), (-14, -9, 2, 5)), linear(15.0),
              tabulated(list(zip(X, F))), pchip([(-1, -3), (0, 0), (2, 9)])]
    cs = CurveSet(curves)
    x = np.random.default_rng(3).uniform(-6, 6, size=(40, len(curves)))
    f, k, r = cs.evaluate(x)
    seg = cs.segments(x)
    for i in range(40):
        for j, c in enumerate(curves):
            assert (f[i, j], k[i, j], r[i, j]) == c.evaluate(float(x[i, j]))  # the same arithmetic
            assert seg[i, j] == c.segment(float(x[i, j]))
    # held on a segment: the cubic of that interval, continued
    hold = np.full((1, len(curves)), 3)
    fh, kh = cs.evaluate_in(np.full((1, len(curves)), 2.5), hold)
    c3, c2, c1, c0 = curves[0].coefficients[3]  # interval (0, 1], t from 0
    assert fh[0, 0] == pytest.approx(((c3 * 2.5 + c2) * 2.5 + c1) * 2.5 + c0)
    assert kh[0, 0] == pytest.approx((3 * c3 * 2.5 + 2 * c2) * 2.5 + c1)


def test_csv_rows_comments_header_and_lines():
    rows = parse_csv(CSV)
    assert [(r.deflection, r.force) for r in rows] == list(zip(X, F))
    assert [r.where for r in rows] == ["line 3", "line 4", "line 5", "line 6", "line 7"]
    assert len(parse_csv("0,0\n1,5\n")) == 2  # no header
    with pytest.raises(CurveDataError, match="line 3: the force 'x' is not a number"):
        parse_csv("d,f\n0,0\n1,x\n")
    with pytest.raises(CurveDataError, match="line 2: too many columns"):
        parse_csv("0,0\n1,5,7\n")
    with pytest.raises(CurveDataError, match="line 1: the deflection 'nan' is not a finite number"):
        parse_csv("nan,0\n1,5\n")
    with pytest.raises(CurveDataError, match="no data rows"):
        parse_csv("# nothing\nd,f\n")


LOOP = [(-2, -40), (0, 0), (2, 30), (4, 80), (3, 50), (1, 10), (-1, -25)]  # up to 4, back to -1


def test_loops_and_their_branches_by_hand():
    rows = rows_from_points(LOOP)
    loading, unloading = split_loop(rows)
    assert [r.deflection for r in loading] == [-2, 0, 2, 4]
    assert [r.deflection for r in unloading] == [-1, 1, 3, 4]
    assert curve_points(rows, "loading") == [(-2, -40), (0, 0), (2, 30), (4, 80)]
    assert curve_points(rows, "unloading") == [(-1, -25), (1, 10), (3, 50), (4, 80)]
    # the mean at every deflection of either branch in the common range [-1, 4], each branch
    # straight between its points: at -1 loading -20, at 0 unloading -7.5, ...
    mean = curve_points(rows, "mean")
    by_hand = [(-1, (-20 - 25) / 2), (0, (0 - 7.5) / 2), (1, (15 + 10) / 2), (2, (30 + 30) / 2),
               (3, (55 + 50) / 2), (4, (80 + 80) / 2)]
    np.testing.assert_allclose(mean, by_hand, rtol=1e-15)
    with pytest.raises(CurveDataError, match="a loop .*branch") as e:
        curve_points(rows, None)
    assert e.value.key is None
    with pytest.raises(CurveDataError, match="not a loop") as e:
        curve_points(rows_from_points([(0, 0), (1, 1)]), "mean")
    assert e.value.key == "branch"
    with pytest.raises(CurveDataError, match=r"points\[3\]: the deflection 1.5 rises again after turning at 2 \(points\[1\]\)"):
        curve_points(rows_from_points([(0, 0), (2, 1), (1, 0.5), (1.5, 0.7)]), "loading")


MODEL = """
[powertrain]
mass = 40.0
cg = [0, 0, 0]

[[mount]]
name = "left"
position = [0, 300, 100]
translational.u = { linear = 100 }
translational.v = { linear = 100 }
translational.w = CURVE

[[mount]]
name = "right"
position = [0, -300, 100]
translational.u = { linear = 100 }
translational.v = { linear = 100 }
translational.w = { linear = 100 }

[[mount]]
name = "rear"
position = [400, 0, 100]
translational.u = { linear = 100 }
translational.v = { linear = 100 }
translational.w = { linear = 100 }
"""


def model_with(tmp_path, curve: str, csv_text: str = CSV, name: str = "rig.csv"):
    (tmp_path / "curves").mkdir(exist_ok=True)
    (tmp_path / "curves" / name).write_text(csv_text)
    path = tmp_path / "m.toml"
    path.write_text(MODEL.replace("CURVE", curve))
    return read_model(path)


def w_curve(model):
    return model.mounts[0].translational[2]


def test_file_linear_and_pchip_in_si(tmp_path):
    lin = w_curve(model_with(tmp_path, '{ file = "curves/rig.csv" }'))
    assert lin.kind == "tabulated"
    np.testing.assert_allclose(lin.data_range, (-2e-3, 3e-3), rtol=1e-15)
    # by hand, N and m: straight lines between the points, straight on past the ends
    for x_mm, f in ((-1.5, -30.0), (0.5, 4.0), (2.0, 24.0), (4.0, 56.0), (-3.0, -90.0)):
        assert lin.force(x_mm * 1e-3) == pytest.approx(f, rel=1e-12)
    np.testing.assert_allclose(lin.measured, [(x * 1e-3, f) for x, f in zip(X, F)], rtol=1e-15)
    cub = w_curve(model_with(tmp_path, '{ file = "curves/rig.csv", interpolation = "pchip" }'))
    assert isinstance(cub, Pchip)
    assert cub.force(0.5e-3) == pytest.approx(4 + 0.125 * (80 / 9 - 72 / 7), rel=1e-12)
    assert cub.tangent(0.0) == pytest.approx(80 / 9 * 1e3, rel=1e-12)  # N/m


def test_zero_offset_is_subtracted(tmp_path):
    shifted = CSV.replace("-50", "-47").replace("-10", "-7").replace("0, 0", "0, 3").replace("1, 8", "1, 11")
    shifted = shifted.replace("3, 40", "3, 43")
    with pytest.raises(Exception, match=r"rig.csv: the curve must pass through the origin; it gives 3 at 0.*subtract"):
        model_with(tmp_path, '{ file = "curves/rig.csv" }', shifted)
    for interp in ("linear", "pchip"):
        law = w_curve(model_with(tmp_path, f'{{ file = "curves/rig.csv", zero = "subtract", interpolation = "{interp}" }}',
                                 shifted))
        ref = w_curve(model_with(tmp_path, f'{{ file = "curves/rig.csv", interpolation = "{interp}" }}'))
        for t in np.linspace(-4e-3, 5e-3, 37):
            assert law.force(t) == pytest.approx(ref.force(t), abs=1e-12)
        assert law.measured[2] == (0.0, 3.0)  # the rig's points as read, offset kept
    # an offset between points: F(0) interpolated, 2 N here
    law = w_curve(model_with(tmp_path, '{ points = [[-1, -8], [1, 12]], zero = "subtract" }'))
    assert law.force(0.0) == pytest.approx(0.0, abs=1e-12) and law.force(1e-3) == pytest.approx(10.0)


def test_loop_file_branches(tmp_path):
    text = "d,f\n" + "\n".join(f"{x},{f}" for x, f in LOOP) + "\n"
    for branch, at_2mm in (("loading", 30.0), ("unloading", 30.0), ("mean", 30.0)):
        law = w_curve(model_with(tmp_path, f'{{ file = "curves/rig.csv", branch = "{branch}", zero = "subtract" }}',
                                 text))
        assert law.force(2e-3) - law.force(0.0) == pytest.approx(at_2mm - {"loading": 0, "unloading": -7.5,
                                                                             "mean": -3.75}[branch])
    law = w_curve(model_with(tmp_path, '{ file = "curves/rig.csv", branch = "loading" }', text))
    np.testing.assert_allclose(law.data_range, (-2e-3, 4e-3), rtol=1e-15)
    assert len(law.measured) == len(LOOP)


def test_parse_model_reads_files_relative_to_base(tmp_path):
    (tmp_path / "c.csv").write_text(CSV)
    m = parse_model(MODEL.replace("CURVE", '{ file = "c.csv" }'), "text.toml", base=tmp_path)
    assert w_curve(m).force(1e-3) == pytest.approx(8.0)
    assert math.isclose(w_curve(m).origin_slope, 10000.0)  # at a point: the segment on its left, N/m
