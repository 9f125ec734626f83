"""The static step on the full curves (docs/method.md section 7.1): the dead weight carried on
the curves themselves by Newton from the k3 solution; exactly the paper's step where every
static deflection lies in the linear range; a verified equilibrium where it does not."""

import json
from pathlib import Path

import numpy as np
import pytest

from pms_analytic.model import tolerances as tol
from pms_analytic.statics.analysis import analyse
from pms_analytic.statics.assembly import assemble, static_step
from pms_analytic.model.model import connections
from pms_analytic.model.reader import read_model
from pms_analytic.model.units import MM

from .conftest import PAPER_MODEL, run_pms
from .equilibrium import assert_verified

ROOT = Path(__file__).resolve().parents[1]
MODELS = sorted((ROOT / "models").glob("*.toml"))
CONFIGS = [("generic", "all"), ("generic", "strut-mount1"), ("generic", "none"), ("simplified", "none")]
PAPER_TEXT = PAPER_MODEL.read_text()
ENGINE_W = "translational.w = { stiffness = [800, 300, 60, 300, 800], tuning = [-14, -9, 2, 5] }"


def static_imbalance(model, res) -> float:
    """Largest unbalanced force or moment (N, N m) of any body at the static state, from the
    reported static reactions at their Table 2 arms (fixed arms, eq 4): the powertrain under
    its weight, each strut under its two mounts."""
    st = res.static
    cg = model.powertrain.cg
    worst = []
    force = np.array([0.0, 0.0, -model.powertrain.mass * model.gravity])
    moment = np.zeros(3)
    on_pt = [(m.name, m.position) for m in model.mounts]
    if res.options.strut == "generic":
        on_pt += [(f"{s.name}/mount1", s.mount1.position) for s in model.struts]
    else:
        on_pt += [(s.name, s.simplified.position) for s in model.struts]
    for name, p in on_pt:
        m = st.mount(name)
        force = force + m.force_N
        moment = moment + np.cross(p - cg, m.force_N) + m.moment_Nm
    worst += [np.abs(force).max(), np.abs(moment).max()]
    if res.options.strut == "generic":
        for s in model.struts:
            m1, m2 = st.mount(f"{s.name}/mount1"), st.mount(f"{s.name}/mount2")
            f1, c1 = -np.array(m1.force_N), -np.array(m1.moment_Nm)
            f2, c2 = np.array(m2.force_N), np.array(m2.moment_Nm)
            worst.append(np.abs(f1 + f2).max())
            worst.append(np.abs(np.cross(s.mount1.position - s.centre, f1) + c1
                                + np.cross(s.mount2.position - s.centre, f2) + c2).max())
    return float(max(worst))


#: the models whose static deflections all stay in the linear range (the paper's example and
#: the two five-range models): their static step must be the paper's, bit for bit
LINEAR_RANGE_MODELS = ("shangguan2011", "longitudinal_4mount", "transverse_3mount_inclined",
                       "transverse_3mount_hydraulic",  # the inclined layout with dynamic mounts: the same statics
                       "transverse_subframe")


@pytest.mark.parametrize("path", MODELS, ids=[p.stem for p in MODELS])
@pytest.mark.parametrize("strut, rotational", CONFIGS)
def test_inside_the_linear_range_it_is_exactly_the_paper_step(path, strut, rotational):
    """K q = W with the slopes at zero, solved here with the same arrays: where its static
    deflections all lie in the linear range it is the answer bit for bit (no Newton step is
    taken, the static forces are k3 times the deflections); elsewhere Newton goes on from it
    on the curves."""
    model = read_model(path)
    if strut == "generic" and rotational != "all" and not model.struts:
        pytest.skip("the rotational sets need a strut")
    asm = assemble(model, strut, rotational)
    st = static_step(asm)
    k0 = asm.springs.origin_slopes
    K = asm.B.T @ (k0[:, None] * asm.B)
    w = asm.gravity_load  # every body's weight (a subframe's too)
    q = np.linalg.lstsq(K, w, rcond=1e-9)[0]
    e_k3 = asm.B @ q
    inside = np.array_equal(asm.springs.segments(e_k3), asm.springs.segments(np.zeros_like(e_k3)))
    assert inside == (path.stem in LINEAR_RANGE_MODELS)
    assert st.converged and st.max_residual < tol.RESIDUAL_TOL
    e = np.concatenate([st.e0_t.reshape(-1), st.e0_r.reshape(-1)])
    f = np.concatenate([st.f0_t.reshape(-1), st.f0_r.reshape(-1)])
    if inside:
        assert st.iterations == 0
        assert np.abs(st.q - q).max() <= 1e-12 * np.abs(q).max()
        assert np.array_equal(f, k0 * e)
    else:
        assert st.iterations > 0 and np.abs(st.q - q).max() > 1e-6 * np.abs(q).max()
        np.testing.assert_allclose(f, [c.force(x) for c, x in zip(asm.springs.curves, e)], rtol=1e-15, atol=0)


def progressive_csv(step_mm=1.0, k0=60.0, x0=4.0, lo=-14.0, hi=6.0, offset=0.0, noise=0.0):
    """A progressive rubber curve F = k0 x (1 + (x/x0)^2) (N, mm) sampled every ``step_mm``."""
    x = np.round(np.arange(lo, hi + 1e-9, step_mm), 10)
    f = k0 * x * (1 + (x / x0) ** 2) + offset
    if noise:
        f = f + noise * np.sin(7.3 * x)  # a small, smooth ripple that keeps it monotone
    assert np.all(np.diff(f) > 0)
    return "# deflection mm, force N\ndeflection,force\n" + "".join(f"{a:.6g},{b:.9g}\n" for a, b in zip(x, f))


def paper_with_engine_w(tmp_path, curve: str, csv: str | None = None) -> Path:
    if csv is not None:
        (tmp_path / "engine_w.csv").write_text(csv)
    text = PAPER_TEXT.replace(ENGINE_W, f"translational.w = {curve}", 1)
    assert text != PAPER_TEXT
    path = tmp_path / "paper_measured.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("interpolation", ["linear", "pchip"])
@pytest.mark.parametrize("kinematics", ["paper", "exact"])
def test_a_finely_sampled_progressive_curve_carries_the_weight(tmp_path, interpolation, kinematics):
    """Once refused ('static deflection -4.277 mm lies outside the linear range (-1, 0] mm'):
    the weight now rests on the measured curve, and every case is a verified equilibrium."""
    path = paper_with_engine_w(tmp_path, f'{{ file = "engine_w.csv", interpolation = "{interpolation}" }}',
                               progressive_csv())
    model = read_model(path)
    res = analyse(model, kinematics=kinematics)
    st = res.static
    assert st.converged and st.iterations > 0 and st.max_residual < tol.RESIDUAL_TOL
    assert static_imbalance(model, res) < 1e-6
    engine = st.mount("engine")
    w = engine.deflection_mm[2]
    assert -14.0 < w < -1.0  # well outside the segment around zero, inside the data
    law = model.mounts[0].translational[2]
    assert engine.range_translational[2] == law.segment(w * MM) + 1 and engine.index_kind[2] == "segment"
    assert -engine.force_N[2] == pytest.approx(law.force(w * MM), rel=1e-12)  # F(d0), not k3 d0
    assert not st.extrapolated
    for case in res.cases:
        assert case.converged, case.message
        assert_verified(model, res, case)


def test_the_static_stiffness_is_the_tangent_at_the_static_deflection(tmp_path):
    model = read_model(paper_with_engine_w(tmp_path, '{ file = "engine_w.csv", interpolation = "pchip" }',
                                           progressive_csv(step_mm=0.5)))
    res = analyse(model, [])
    K = res.static_state.stiffness
    np.testing.assert_allclose(res.tangent_stiffness(), K, rtol=1e-12, atol=1e-9 * np.abs(K).max())
    asm = res.assembly
    e = np.concatenate([res.static_state.e0_t.reshape(-1), res.static_state.e0_r.reshape(-1)])
    k = np.array([c.tangent(x) for c, x in zip(asm.springs.curves, e)])
    np.testing.assert_allclose(K, asm.B.T @ (k[:, None] * asm.B), rtol=1e-12, atol=1e-9 * np.abs(K).max())
    assert k[2] > 60e3 * 1.5  # the engine w tangent at d0 is well above its slope at zero


def test_a_noisy_curve_and_a_zero_offset(tmp_path):
    """A rig's ripple on u (the static u deflection is tiny) and a 3 N zero offset on w."""
    csv = progressive_csv(step_mm=0.25, offset=3.0, noise=0.4)
    rc, _, err = pms("solve", paper_with_engine_w(tmp_path, '{ file = "engine_w.csv" }', csv))
    assert rc == 2 and "engine_w.csv: the curve must pass through the origin; it gives 3 at 0" in err
    path = paper_with_engine_w(tmp_path, '{ file = "engine_w.csv", zero = "subtract" }', csv)
    text = path.read_text().replace(
        "translational.u = { stiffness = [500, 250, 70, 250, 500], tuning = [-8, -3, 3, 8] }",
        'translational.u = { file = "engine_u.csv" }', 1)
    path.write_text(text)
    (tmp_path / "engine_u.csv").write_text(progressive_csv(step_mm=0.1, k0=70.0, x0=6.0, lo=-8, hi=8, noise=0.05))
    model = read_model(path)
    res = analyse(model)
    assert res.static.converged and res.all_converged
    assert static_imbalance(model, res) < 1e-6
    for case in res.cases:
        assert_verified(model, res, case)


def pms(*args):
    """Run ``pms`` as a user would (in the test process: ``run_pms`` of tests/conftest.py)."""
    return run_pms(*args)


def test_a_curve_that_cannot_carry_the_weight_is_flagged_not_silent(tmp_path):
    """Every vertical curve flattens out below its share of the weight (a plateau, then no
    stiffness): no static equilibrium exists; the static step says so and pms exits 3."""
    text = PAPER_TEXT[:PAPER_TEXT.index("[[load_case]]")]
    flat = "{ points = [[-3, -40], [-2, -40], [0, 0], [2, 40]] }"
    for old in ("translational.w = { stiffness = [800, 300, 60, 300, 800], tuning = [-14, -9, 2, 5] }",
                "translational.w = { stiffness = [800, 300, 85, 300, 800], tuning = [-12, -9, 0, 2] }"):
        assert old in text
        text = text.replace(old, "translational.w = " + flat, 1)
    for key in ("[strut.mount1]", "[strut.mount2]"):
        i = text.index("translational.w", text.index(key))
        j = text.index("\n", i)
        text = text[:i] + "translational.w = " + flat + text[j:]
    path = tmp_path / "flat.toml"
    path.write_text(text)
    res = analyse(read_model(path), [])
    assert not res.static.converged and not res.all_converged
    assert res.static.max_residual > 100.0  # the weight is 651.5 N; 4 x 40 N at most
    assert any(w.startswith("NOT CONVERGED: the static step") for w in res.static.warnings)
    rc, out, _ = pms("solve", path, "--format", "json")
    data = json.loads(out)
    assert rc == 3 and data["static"]["converged"] is False
    rc, out, _ = pms("solve", path)
    assert rc == 3 and "(NOT CONVERGED)" in out and "warning: NOT CONVERGED: the static step" in out


def test_an_extrapolated_static_deflection_is_flagged(tmp_path):
    path = paper_with_engine_w(tmp_path, '{ file = "engine_w.csv" }', progressive_csv(lo=-2.0, hi=2.0))
    res = analyse(read_model(path), [])
    assert res.static.converged and res.static.extrapolated
    assert any("mount 'engine' translational.w: deflection" in w and "first point is at -2 mm" in w
               for w in res.static.warnings)
    conns = connections(read_model(path))
    assert conns[0].mount.translational[2].beyond_data(res.static_state.e0_t[0, 2])
