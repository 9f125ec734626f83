"""The paper's example: the equilibrium checks the paper makes for every case, the simplified
rows' inconsistency re-done from the printed numbers alone, and the solvers' agreement.
Every published table entry (Tables 7-10, 12-19) is held in test_paper_tables.py."""

import numpy as np
import pytest

from pms.report.paper import load
from pms_analytic.model import tolerances as tol
from pms_analytic.statics.analysis import analyse
from pms_analytic.model.units import DEG, MM

OPTIONS = [dict(strut="generic", rotational="all"), dict(strut="generic", rotational="strut-mount1"),
           dict(strut="generic", rotational="none"), dict(strut="simplified")]
TABLES = load()


@pytest.fixture(scope="module")
def results(paper_model):
    return {(o["strut"], o.get("rotational")): analyse(paper_model, **o) for o in OPTIONS}


@pytest.mark.parametrize("case", TABLES.cases)
def test_simplified_rows_deviate_as_the_data_explains(results, paper_model, case):
    """The printed simplified rows (Tables 7-10, 12-16) are not a self-consistent model: with
    the fixed arms of the simplified model their reactions and the load moment leave about
    -22.5 N m unbalanced about Yp in every case, while this solver's simplified answer
    balances. The deviation is reported, not tuned away."""
    row = TABLES.row(case, "simplified")
    cg = paper_model.powertrain.cg
    pos = {"engine": paper_model.mounts[0].position, "transmission": paper_model.mounts[1].position,
           "torque_strut": paper_model.struts[0].simplified.position}
    load_moment = np.array(paper_model.case(case).moment, dtype=float)
    printed_moment = sum(np.cross(pos[m.name] - cg, m.force_N) for m in row.mounts) + load_moment
    assert printed_moment[1] == pytest.approx(-22.46, abs=0.05)
    assert abs(printed_moment[0]) < 0.05 and abs(printed_moment[2]) < 0.05
    c = results[("simplified", None)].case(case)
    assert c.converged
    ours = sum(np.cross(pos[m.name] - cg, m.force_N) for m in c.mounts) + load_moment  # fixed arms
    assert np.abs(ours).max() < 1e-6  # the reactions' moments balance the load
    dev = max(abs(a - b) for m in c.mounts for a, b in zip(m.deflection_mm, row.mount(m.name).deflection_mm))
    assert dev > 1.0  # the dead-weight part built into the printed rows (strut w: about 4 mm)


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
        assert not [w for w in c.warnings if not w.endswith(": extrapolated")]  # only past-the-data notes


def test_reported_rotation_is_what_the_mounts_see(results):
    """Ordinary mounts are fixed to the ground: their rotational deflection increment is the
    powertrain rotation (eq 4), here with the LCS parallel to the PCS."""
    res = results[("generic", "all")]
    st = res.static.mount("engine").rotation_deg
    for c in res.cases:
        inc = np.subtract(c.mount("engine").rotation_deg, st)
        assert np.allclose(inc, c.cg_rotation_deg, atol=1e-9)
