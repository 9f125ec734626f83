"""Fitting the paper's five-range curve to measured points (pms_analytic.model.fit, pms fit-curve)."""

import re
from pathlib import Path

import numpy as np
import pytest

from pms_analytic.model.curves import five_range
from pms_analytic.model.fit import basis, fit_five_range, stiffness_for
from pms_analytic.model.reader import parse_model
from tests.conftest import run_pms

ROOT = Path(__file__).resolve().parents[1]
ENGINE_CSV = ROOT / "models" / "curves" / "engine_mount_w.csv"
LOOP_CSV = ROOT / "models" / "curves" / "transmission_mount_w_loop.csv"


def pms(*args, cwd=None):
    """Run ``pms`` as a user would (in the test process: ``run_pms`` of tests/conftest.py);
    returns (exit status, stdout, stderr), never a traceback."""
    return run_pms(*args, cwd=cwd)


def test_the_basis_is_the_five_range_law():
    rng = np.random.default_rng(7)
    for _ in range(20):
        t = np.sort(rng.uniform(-10, 10, 4))
        t[1], t[2] = -abs(t[1]) - 0.1, abs(t[2]) + 0.1
        t = np.sort(t)
        if not (t[1] <= 0 <= t[2]):
            continue
        k = rng.uniform(0, 900, 5)
        x = rng.uniform(-20, 20, 50)
        np.testing.assert_allclose(basis(x, t) @ k, [five_range(k, t).force(v) for v in x], rtol=1e-12, atol=1e-9)


def test_a_sampled_five_range_curve_is_recovered():
    k, t = (800.0, 300.0, 60.0, 300.0, 800.0), (-14.0, -9.0, 2.0, 5.0)
    law = five_range(k, t)
    x = np.linspace(-20, 10, 121)
    fit = fit_five_range(np.c_[x, [law.force(v) for v in x]])
    np.testing.assert_allclose(fit.stiffness, k, rtol=1e-6)
    np.testing.assert_allclose(fit.tuning, t, atol=1e-6)
    assert fit.rms < 1e-6 and fit.max_error < 1e-5 and fit.points == 121


def test_the_fit_of_the_example_is_a_least_squares_minimum():
    """No nearby set of tuning points (each moved by 0.05 mm) fits the engine mount's data
    better, and the stiffnesses are the best for the tuning points found."""
    from pms_analytic.model.measured import curve_points, parse_csv

    pts = np.array(curve_points(parse_csv(ENGINE_CSV.read_text()), None))
    pts[:, 1] -= np.interp(0.0, pts[:, 0], pts[:, 1])  # the rig's zero offset
    fit = fit_five_range(pts)
    a, b, c, d = fit.tuning
    assert a < b <= 0 <= c < d and min(fit.stiffness) >= 0
    x, f = pts.T
    best = stiffness_for(x, f, fit.tuning)[1]
    assert fit.rms == pytest.approx(np.sqrt(best / len(x)), rel=1e-9)
    for i in range(4):
        for step in (-0.05, 0.05):
            t = list(fit.tuning)
            t[i] += step
            if t[0] < t[1] <= 0 <= t[2] < t[3]:
                assert stiffness_for(x, f, t)[1] >= best * (1 - 1e-9)
    # a five-range curve is piecewise linear: on this progressive curve it misses by a few
    # percent of the largest force (11.4 kN), not more
    assert fit.max_error < 0.05 * np.abs(f).max() and fit.rms < 0.02 * np.abs(f).max()


def test_pms_fit_curve_prints_a_line_the_reader_takes(tmp_path):
    png = tmp_path / "fit.png"
    rc, out, err = pms("fit-curve", ENGINE_CSV, "--zero", "subtract", "--plot", png)
    assert rc == 0, err
    line = next(l for l in out.splitlines() if l.startswith("{ stiffness = ["))
    rms, worst = map(float, re.search(r"RMS force error ([\d.e+-]+) N; largest ([\d.e+-]+) N", out).groups())
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    model = parse_model(f"[powertrain]\nmass = 1.0\ncg = [0, 0, 0]\n[[mount]]\nname = \"m\"\nposition = [0, 0, 0]\n"
                        f"translational.u = {{ linear = 1 }}\ntranslational.v = {{ linear = 1 }}\n"
                        f"translational.w = {line}\n", "fit.toml")
    law = model.mounts[0].translational[2]  # SI: m -> N
    from pms_analytic.model.measured import curve_points, parse_csv

    pts = np.array(curve_points(parse_csv(ENGINE_CSV.read_text()), None))
    pts[:, 1] -= np.interp(0.0, pts[:, 0], pts[:, 1])
    err_n = np.array([law.force(x * 1e-3) for x in pts[:, 0]]) - pts[:, 1]
    assert np.sqrt(np.mean(err_n**2)) == pytest.approx(rms, rel=1e-3)  # the errors of the numbers printed
    assert np.abs(err_n).max() == pytest.approx(worst, rel=1e-3)


def test_pms_fit_curve_takes_a_branch_of_a_loop_and_rotational_units(tmp_path):
    rc, out, err = pms("fit-curve", LOOP_CSV, "--zero", "subtract")
    assert rc == 2 and "a loop (a rising and a falling branch)" in err and "--branch" in err and len(err.splitlines()) == 1
    rc, out, err = pms("fit-curve", LOOP_CSV, "--zero", "subtract", "--branch", "mean")
    assert rc == 0 and "57 points" in out
    rot = tmp_path / "rot.csv"
    rot.write_text("angle_deg,moment_Nm\n-10,-8\n-5,-2.5\n0,0\n5,2.5\n10,8\n")
    rc, out, _ = pms("fit-curve", rot, "--direction", "rotational")
    assert rc == 0 and "N m/deg" in out and "tuning points in deg" in out and "N m (at" in out


@pytest.mark.parametrize("content, message", [
    (None, "cannot read the file"),
    ("", "no data rows"),
    ("0,0\n", "at least two points"),
    ("0,0\n1,nan\n", "line 2: the force 'nan' is not a finite number"),
    ("0,0\n1,5\n2,4\n", "line 3: the force 4 is below 5 (line 2)"),
    ("-1,-5\n0,3\n1,5\n", "it gives 3 at 0"),
])
def test_pms_fit_curve_bad_input(tmp_path, content, message):
    path = tmp_path / "rig.csv"
    if content is not None:
        path.write_text(content)
    rc, out, err = pms("fit-curve", path)
    assert rc == 2 and message in err and str(path) in err and len(err.splitlines()) == 1 and not out
