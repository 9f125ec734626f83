"""The validation report's section on frequency-dependent mounts (pms/report/dynamic_mounts.py),
built for models/transverse_3mount_hydraulic.toml (a hydraulic engine mount, a tabulated
transmission mount) into a temporary folder:

- the Maxwell series fitted to the table (3 branches, ``pms fit-dynamic``'s fit) is within
  FIT_ERROR of the table at its points and between them (measured 1.06 % at most, at 10 Hz);
- the notch and the peak: undamped at sqrt(k2 / m_f) and sqrt((k1 + k2) / m_f) (the fluid
  path's zero and pole) and the whole mount's zero at sqrt((k2 + k_r k1 / (k_r + k1)) / m_f)
  (k_r = tangent - k1 k2 / (k1 + k2)), and with the model's damping the least and largest
  |K*| of the lumped formula written out here;
- MuJoCo: ``pms frf --crosscheck`` within tolerances.FRF_REL; the hydraulic direction read
  off its runs and the fitted Maxwell series' run within RIG of the laws' closed forms (RK4's
  budget, 50 (w h)^4 / 120 at 75 steps a period and more: 2e-5; measured 1.9e-7 at worst),
  and MuJoCo against the table differs by the fit's error;
- the figures are PNGs with something drawn; a model without such laws gets no section.
"""

from __future__ import annotations

import io
import math
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from pms_analytic.model import tolerances as tol
from pms_analytic.model.dynamic import DynamicTable, Hydraulic
from pms_analytic.model.reader import read_model
from pms.checks.statics import crosscheck
from pms.report import dynamic_mounts as dm
from pms.report.validation import ModelRun
from tests.conftest import ROOT

pytest.importorskip("mujoco")

MODEL = ROOT / "models" / "transverse_3mount_hydraulic.toml"
FIT_ERROR = 0.011  #: the 3-branch fit against the table (measured 1.06 % at 10 Hz)
RIG = 1e-5  #: MuJoCo's K* read as a rig against the law's closed form (measured 1.9e-7 at worst)
CLOSED_FORM = 1e-7  #: a notch or a peak found by the search against its closed form, relative (round-off)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The section and its figures of the hydraulic model, written into a temporary folder:
    (run, lines, out folder)."""
    model = read_model(MODEL)
    run = ModelRun(MODEL.stem, MODEL, model, "", {dm.CONFIG: crosscheck(model, strut="generic", rotational="all")})
    lines = dm.dynamic_mounts_section(run)
    out = tmp_path_factory.mktemp("dynamic_mounts")
    for name, png in dm.figures(run).items():
        (out / name).write_bytes(png)
    (out / "section.md").write_text("\n".join(lines), encoding="utf-8")
    return run, lines, out


def _springs(run):
    dr = dm.dynamic_run(run)
    hyd = next(v for v in dr.springs if isinstance(v.law, Hydraulic))
    tab = next(v for v in dr.springs if isinstance(v.law, DynamicTable))
    return dr, hyd, tab


def test_the_fit_is_within_its_measured_error_of_the_table(built):
    run, lines, _ = built
    dr, _, tab = _springs(run)
    tf = dr.fits[tab.label]
    assert len(tf.fit.law.branches) == dm.BRANCHES and tf.fit.frequency_Hz.size == 9
    at_points = float(tf.fit.relative_error.max())
    between = max(e for _, _, e in tf.ranges)
    print(f"fit error: at the points {100 * at_points:.3g} %, per third of the band "
          + ", ".join(f"{a:.3g}-{b:.3g} Hz {100 * e:.3g} %" for a, b, e in tf.ranges))
    assert at_points <= FIT_ERROR and between <= FIT_ERROR
    assert between >= at_points - 1e-12  # the interpolation passes through the points: never less
    assert at_points > 1e-3  # a constant loss angle is not a Maxwell series: the fit cannot be exact
    text = "\n".join(lines)
    assert f"{100 * at_points:.3g} %" in text  # the report prints it


def test_notch_and_peak_undamped_and_with_the_models_damping(built):
    run, _, _ = built
    dr, hyd, _ = _springs(run)
    law, kt = hyd.law, hyd.tangent
    k1, k2, mf, cf, cr = law.k1, law.k2, law.fluid_mass, law.fluid_damping, law.rubber_damping
    undamped = dm.notch_and_peak(replace(law, fluid_damping=0.0, rubber_damping=0.0), kt)
    notch, peak = math.sqrt(k2 / mf) / (2 * math.pi), math.sqrt((k1 + k2) / mf) / (2 * math.pi)
    kr = kt - k1 * k2 / (k1 + k2)
    zero = math.sqrt((k2 + kr * k1 / (kr + k1)) / mf) / (2 * math.pi)
    print(f"undamped: notch {notch:.6g} Hz, peak {peak:.6g} Hz, the whole mount's zero {zero:.6g} Hz")
    for got, want in ((undamped.path_notch_Hz, notch), (undamped.path_peak_Hz, peak),
                      (undamped.mount_notch_Hz, zero), (undamped.mount_peak_Hz, peak)):
        assert abs(got / want - 1.0) < CLOSED_FORM
    m = dr.marks[hyd.label]
    assert (m.notch_Hz, m.peak_Hz) == pytest.approx((notch, peak), rel=1e-12)

    def K(f):  # the lumped formula, written out
        w = 2 * math.pi * np.asarray(f, float)
        D = k2 + 1j * w * cf - w * w * mf
        return kt + k1 * D / (D + k1) - k1 * k2 / (k1 + k2) + 1j * w * cr

    print(f"damped: the whole mount's least |K*| {m.mount_notch / 1e3:.4g} N/mm at {m.mount_notch_Hz:.6g} Hz, "
          f"largest {m.mount_peak / 1e3:.4g} N/mm at {m.mount_peak_Hz:.6g} Hz; the fluid path's "
          f"{m.path_notch_Hz:.6g} and {m.path_peak_Hz:.6g} Hz")
    grid = np.geomspace(0.1 * notch, 10 * peak, 200001)
    k = np.abs(K(grid))
    assert m.mount_notch == pytest.approx(k.min(), rel=1e-6) and m.mount_peak == pytest.approx(k.max(), rel=1e-6)
    assert abs(m.mount_notch_Hz / grid[np.argmin(k)] - 1) < 2e-5 and abs(m.mount_peak_Hz / grid[np.argmax(k)] - 1) < 2e-5
    assert abs(K(m.mount_notch_Hz)) == pytest.approx(m.mount_notch, rel=1e-12)
    # the damping moves them off the undamped values, but not far (measured 3.4 % and 0.7 %)
    assert 0.0 < abs(m.path_notch_Hz / notch - 1) < 0.05 and 0.0 < abs(m.path_peak_Hz / peak - 1) < 0.05
    assert m.path_notch_Hz < m.mount_notch_Hz < m.mount_peak_Hz


def test_mujoco_against_the_formula_and_table_vs_fit_vs_mujoco(built):
    run, lines, _ = built
    dr, hyd, tab = _springs(run)
    assert dr.check is not None and dr.check.time_domain_laws and dr.check.constant_factor
    assert [r.frequency_Hz for r in dr.check.rows] == pytest.approx(
        [hyd.law.notch_Hz, hyd.law.peak_Hz, 3 * hyd.law.peak_Hz], rel=1e-12)
    for r in dr.check.rows:
        assert r.mujoco.settled and r.agree and max(r.differences.values()) <= tol.FRF_REL
    rig = dr.hydraulic_rig[hyd.label]
    for r in rig:
        print(f"hydraulic at {r.frequency_Hz:.4g} Hz: MuJoCo vs formula {r.difference:.1e}")
        assert r.agree and r.difference <= RIG
        assert abs(r.law / hyd.tangent - 1) > 0.1  # the fluid path matters there: a constant tangent is far off
    tf = dr.fits[tab.label]
    rows = dr.maxwell_rig[tab.label]
    assert len(rows) == dm.TABLE_CHECKS
    assert rows[0].frequency_Hz == tab.law.band_Hz[0] and rows[-1].frequency_Hz == tab.law.band_Hz[1]
    for r in rows:
        fit_vs_table = abs(r.law - r.table) / abs(r.table)
        mj_vs_table = abs(r.mujoco - r.table) / abs(r.table)
        print(f"{tab.label} at {r.frequency_Hz:.4g} Hz: fit vs table {fit_vs_table:.3e}, MuJoCo vs fit "
              f"{r.difference:.1e}, MuJoCo vs table {mj_vs_table:.3e}")
        assert r.agree and r.difference <= RIG
        assert fit_vs_table <= FIT_ERROR and abs(mj_vs_table - fit_vs_table) <= RIG
        w = 2 * math.pi * r.frequency_Hz
        assert r.law == pytest.approx(complex(tf.fit.law.value(w).stiffness[0]), rel=1e-14)
    assert dm.failures(run) == []
    text = "\n".join(lines)
    assert "DISAGREE" not in text and "Table vs fit vs MuJoCo" in text


def test_the_constant_factor_response_differs_where_the_laws_do(built):
    run, _, _ = built
    dr, hyd, _ = _springs(run)
    f = dr.laws.response.frequencies_Hz
    c = list(dr.laws.lin.names).index(hyd.name)
    a = np.linalg.norm(np.abs(dr.laws.response.transmitted[:, c, :3]), axis=1)
    b = np.linalg.norm(np.abs(dr.constant.response.transmitted[:, c, :3]), axis=1)
    low = (f > 0) & (f < 1.0)
    near = (f > hyd.law.notch_Hz) & (f < 2 * hyd.law.peak_Hz)
    # well below the notch the hydraulic element adds almost nothing (the table's 5 Hz value is
    # held below its band: 190 against the tangent's 180 N/mm), around it the response differs by a factor
    assert np.abs(a[low] / b[low] - 1).max() < 0.05
    assert np.abs(np.log(a[near] / b[near])).max() > math.log(2.0)


def test_the_figures_are_drawn(built):
    import matplotlib.image

    _, lines, out = built
    for key in dm.FIGURE_TEXT:
        path = out / f"{MODEL.stem}_{key}.png"
        data = path.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        img = matplotlib.image.imread(io.BytesIO(data), format="png")[..., :3]
        dark = (img.mean(axis=2) < 0.5).mean()
        assert img.shape[0] > 300 and img.shape[1] > 500 and 0.005 < dark < 0.5, (path.name, img.shape, dark)
        assert f"]({path.name})" in "\n".join(lines)


def test_a_model_without_laws_gets_no_section():
    model = read_model(ROOT / "models" / "longitudinal_4mount.toml")
    run = SimpleNamespace(model=model, stem="longitudinal_4mount")
    assert not dm.has_laws(model)
    assert dm.dynamic_mounts_section(run) == [] and dm.figures(run) == {} and dm.failures(run) == []
