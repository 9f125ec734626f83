"""The paper's example: Tables 7 and 9 (typical1), and the equilibrium checks the paper makes
for every case, re-done here from the printed results alone."""

import numpy as np
import pytest

from pms_analytic import tolerances as tol
from pms_analytic.analysis import analyse
from pms_analytic.reference import CASE, TABLE7, TABLE9
from pms_analytic.units import DEG, MM

OPTIONS = [dict(strut="generic", rotational="all"), dict(strut="generic", rotational="strut-mount1"),
           dict(strut="generic", rotational="none"), dict(strut="simplified")]


@pytest.fixture(scope="module")
def results(paper_model):
    return {(o["strut"], o.get("rotational")): analyse(paper_model, **o) for o in OPTIONS}


def test_typical1_generic_matches_table7(results):
    c = results[("generic", "all")].case(CASE)
    assert c.converged
    ref = TABLE7["generic"]
    assert np.abs(np.subtract(c.cg_translation_mm, ref[:3])).max() <= tol.PAPER_CG_MM
    assert np.abs(np.subtract(c.cg_rotation_deg, ref[3:])).max() <= tol.PAPER_CG_DEG


@pytest.mark.parametrize("mount", list(TABLE9["generic"]))
def test_typical1_generic_matches_table9(results, mount):
    m = results[("generic", "all")].case(CASE).mount(mount)
    defl, force = TABLE9["generic"][mount]
    assert np.abs(np.subtract(m.deflection_mm, defl)).max() <= tol.PAPER_DEFLECTION_MM
    assert np.abs(np.subtract(m.force_N, force)).max() <= tol.PAPER_FORCE_N


def test_simplified_rows_deviate_as_method_md_explains(results, paper_model):
    """The printed simplified rows are not a self-consistent model: their reactions leave
    about -22.5 N m unbalanced about Yp, while this solver's simplified answer balances. The
    deviation is reported, not tuned away."""
    cg = paper_model.powertrain.cg
    pos = {"engine": paper_model.mounts[0].position, "transmission": paper_model.mounts[1].position,
           "torque_strut": paper_model.struts[0].mount1.position}
    printed_moment = sum(np.cross(pos[n] - cg, f) for n, (_, f) in TABLE9["simplified"].items())
    assert printed_moment[1] == pytest.approx(-22.47, abs=0.05)
    c = results[("simplified", None)].case(CASE)
    assert c.converged
    ours = sum(np.cross((pos[m.name] - cg) , m.force_N) for m in c.mounts)  # fixed arms
    assert np.abs(ours).max() < 1e-6  # no load moment: the reactions' moments balance
    dev = max(abs(a - b) for m in c.mounts for a, b in zip(m.deflection_mm, TABLE9["simplified"][m.name][0]))
    assert dev > 1.0  # the dead-weight part built into the printed rows (strut w: -0.55 vs ours)


def _position(model, name):
    for m in model.mounts:
        if m.name == name:
            return m.position
    strut = model.struts[0]
    return strut.mount1.position if name in (strut.name, f"{strut.name}/mount1") else strut.mount2.position


@pytest.mark.parametrize("key", [("generic", "all"), ("generic", "strut-mount1"), ("generic", "none"), ("simplified", None)])
def test_every_case_balances(results, paper_model, key):
    """sum of reactions on the powertrain + load + weight = 0 (forces, and moments with the
    arms the kinematics use), and both strut mounts carry the same force."""
    res = results[key]
    cg = paper_model.powertrain.cg
    weight = np.array([0, 0, -paper_model.powertrain.mass * paper_model.gravity])
    for case in paper_model.load_cases:
        c = res.case(case.name)
        assert c.converged and c.max_residual < tol.RESIDUAL_TOL
        on_pt = [m for m in c.mounts if not m.name.endswith("/mount2")]
        total = sum(np.array(m.force_N) for m in on_pt) + case.force + weight
        assert np.abs(total).max() < 1e-6
        # moments about the CG: static part at the Table 2 arm R, increment at R* = R + U
        # (eq 12, 13), the rotational springs' couples added; the simplified model keeps R
        t, th = np.array(c.cg_translation_mm) * MM, np.array(c.cg_rotation_deg) * DEG
        moment = np.array(case.moment, dtype=float)
        for m in on_pt:
            R = _position(paper_model, m.name) - cg
            F = np.array(m.force_N)
            F0 = np.array(res.static.mount(m.name).force_N)
            Rs = R if key[0] == "simplified" else R + t + np.cross(th, R)
            moment += np.cross(R, F0) + np.cross(Rs, F - F0) + np.array(m.moment_Nm)
        assert np.abs(moment).max() < 1e-6
        if key[0] == "generic":
            m1, m2 = c.mount("torque_strut/mount1"), c.mount("torque_strut/mount2")
            assert np.abs(np.subtract(m1.force_N, m2.force_N)).max() < 1e-6


def test_static_weight_is_carried(results, paper_model):
    st = results[("generic", "all")].static
    fz = sum(m.force_N[2] for m in st.mounts if not m.name.endswith("/mount2"))
    assert fz == pytest.approx(paper_model.powertrain.mass * paper_model.gravity, abs=1e-9)  # 651.5 N


@pytest.mark.parametrize("opts", OPTIONS, ids=lambda o: "-".join(str(v) for v in o.values()))
def test_newton_and_range_iteration_agree(paper_model, opts):
    a = analyse(paper_model, method="newton", **opts)
    b = analyse(paper_model, method="range-iteration", **opts)
    for ca, cb in zip(a.cases, b.cases):
        assert ca.converged and cb.converged
        assert np.abs(np.subtract(ca.cg_translation_mm, cb.cg_translation_mm)).max() < tol.METHODS_AGREE_MM
        assert np.abs(np.subtract(ca.cg_rotation_deg, cb.cg_rotation_deg)).max() < tol.METHODS_AGREE_DEG
        for ma, mb in zip(ca.mounts, cb.mounts):
            assert np.abs(np.subtract(ma.deflection_mm, mb.deflection_mm)).max() < tol.METHODS_AGREE_MM
            assert np.abs(np.subtract(ma.force_N, mb.force_N)).max() < tol.METHODS_AGREE_N
            assert ma.range_translational == mb.range_translational


def test_set_iii_warns_of_the_strut_roll_and_still_converges(results):
    for c in results[("generic", "none")].cases:
        assert c.converged
        assert any("spin freely about P1P2" in w for w in c.warnings)
    for c in results[("generic", "all")].cases:
        assert not c.warnings


def test_reported_rotation_is_what_the_mounts_see(results):
    """Ordinary mounts are fixed to the ground: their rotational deflection increment is the
    powertrain rotation (eq 4), here with the LCS parallel to the PCS."""
    res = results[("generic", "all")]
    st = res.static.mount("engine").rotation_deg
    for c in res.cases:
        inc = np.subtract(c.mount("engine").rotation_deg, st)
        assert np.allclose(inc, c.cg_rotation_deg, atol=1e-9)
