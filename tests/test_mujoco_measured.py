"""MuJoCo on measured curves: the same spring law reaches the callback through the MJCF,
MuJoCo carries the weight on the curves with its own Newton on its own site Jacobians, and
the cross-check agrees to the usual tolerances; an extrapolation is visible on both sides."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pms_analytic.model import tolerances as tol
from pms_analytic.statics.analysis import analyse
from pms_analytic.model.curves import Pchip
from pms_analytic.model.model import LoadCase, connections
from pms_analytic.model.reader import read_model
from pms.cli.main import main
from pms.checks.statics import crosscheck
from pms_mujoco.preload import static_preload
from pms_mujoco.statics import inverse_residual
from pms_mujoco.system import build_system, origin_slopes, site_pairs

MODEL_PATH = Path(__file__).resolve().parents[1] / "models" / "transverse_3mount_measured.toml"
CONFIGS = [("generic", "all"), ("simplified", "none")]


@pytest.fixture(scope="module")
def model():
    return read_model(MODEL_PATH)


@pytest.fixture(scope="module")
def systems(model):
    return {cfg: build_system(model, strut=cfg[0], rotational=cfg[1]) for cfg in CONFIGS}


def test_the_mjcf_carries_the_same_spring_laws(model, systems):
    s = systems[("generic", "all")]
    for conn, mj in zip(connections(model), s.connections):
        for a, b in zip((*conn.mount.translational, *conn.mount.rotational), (*mj.translational, *mj.rotational)):
            assert type(a) is type(b) and a == b
            for x in np.linspace(-0.015, 0.008, 47):
                assert a.force(x) == b.force(x) and a.tangent(x) == b.tangent(x)
    assert isinstance(s.connections[0].translational[2], Pchip)


@pytest.mark.parametrize("config", CONFIGS)
def test_mujoco_carries_the_weight_on_the_curves(model, systems, config):
    """MuJoCo's preload (its own Newton on its site Jacobians) is the analytic static step on
    the curves, and differs from the origin-slope solve by far more than the tolerance."""
    s = systems[config]
    res = analyse(model, [], strut=config[0], rotational=config[1])
    assert res.static.converged and res.static.iterations > 0
    for c, m in zip(s.connections, res.static.mounts):
        assert np.abs(np.array(c.preload[:3]) * 1e3 - m.deflection_mm).max() <= tol.CROSSCHECK_MM
        assert np.abs(np.degrees(c.preload[3:]) - m.rotation_deg).max() <= tol.CROSSCHECK_DEG
    kt, kr = origin_slopes(s)
    linear_only = static_preload(s.model, site_pairs(s), kt, kr, s.body_ids[0], s.powertrain_mass)
    engine_w = [c.preload[2] for c in s.connections][0]
    assert abs(linear_only.translational[0, 2] - engine_w) * 1e3 > 100 * tol.CROSSCHECK_MM
    curves = [(*c.translational, *c.rotational) for c in s.connections]
    on_curves = static_preload(s.model, site_pairs(s), kt, kr, s.body_ids[0], s.powertrain_mass, "m", curves)
    assert on_curves.converged and on_curves.max_residual < tol.RESIDUAL_TOL and on_curves.iterations > 0


@pytest.mark.parametrize("config", CONFIGS)
def test_the_preload_forces_on_the_curves_balance_the_weight_by_hand(systems, config):
    """The preload read back from the MJCF, through the curves, LCS matrices and mount points
    alone (numpy), balances the weight on the powertrain: forces and moments about the CG."""
    s = systems[config]
    force = np.array([0.0, 0.0, -s.powertrain_mass * s.gravity])
    moment = np.zeros(3)
    for c in s.connections:
        pre = np.array(c.preload)
        f = c.lcs.T @ [cv.force(x) for cv, x in zip(c.translational, pre[:3])]
        mo = c.lcs.T @ [cv.force(x) for cv, x in zip(c.rotational, pre[3:])]
        force -= f
        moment -= np.cross(c.position - s.reference[0], f) + mo
    assert np.abs(force).max() < tol.RESIDUAL_TOL and np.abs(moment).max() < tol.RESIDUAL_TOL
    assert inverse_residual(s, None, None) < tol.RESIDUAL_TOL  # MuJoCo's own check of the same


@pytest.mark.parametrize("config", CONFIGS)
def test_crosscheck_agrees_on_measured_curves(model, config):
    cc = crosscheck(model, strut=config[0], rotational=config[1])
    assert len(cc.cases) == 6 and cc.all_agree
    for c in cc.cases:
        assert c.agree and not c.extrapolated
        for d in (c.settle_vs_exact, c.newton_vs_exact):
            assert max(d.cg_translation_mm, d.mount_deflection_mm) <= tol.CROSSCHECK_MM
            assert max(d.cg_rotation_deg, d.mount_rotation_deg) <= tol.CROSSCHECK_DEG
            assert d.force_N <= tol.CROSSCHECK_N
        assert c.inverse_residual_at_exact <= tol.INVERSE_RESIDUAL


def test_extrapolation_is_visible_in_mujoco_and_in_the_analytic_result(model, tmp_path, capsys):
    """A 3 g upward load pulls the transmission mount past its last measured point (4 mm of
    extension): both sides flag it, naming the mount, the direction and the data's end."""
    lift = LoadCase("lift", np.array([0.0, 0.0, 3 * 140.0 * 9.81]), np.zeros(3))
    cc = crosscheck(replace(model, load_cases=(lift,)))
    c = cc.cases[0]
    assert c.agree and c.extrapolated
    assert [w for w in c.extrapolation if w.startswith("mount 'transmission' translational.w: deflection 4.")
            and "its last point is at 4 mm" in w]
    exact = cc.exact.case("lift")
    assert exact.extrapolated and any("mount 'transmission' translational.w" in w for w in exact.warnings)
    # and as a user sees it
    path = tmp_path / "lift.toml"
    text = MODEL_PATH.read_text().replace('"curves/', f'"{MODEL_PATH.parent.as_posix()}/curves/')
    path.write_text(text[:text.index("[[load_case]]")] + '[[load_case]]\nname = "lift"\nforce = [0, 0, 4120.2]\n')
    assert main(["crosscheck", str(path), "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)["cases"][0]
    assert out["extrapolated"] is True and "mount 'transmission' translational.w" in out["extrapolation"][0]
    assert main(["crosscheck", str(path)]) == 0
    text_out = capsys.readouterr().out
    assert "agree (extrapolated)" in text_out and "lift: MuJoCo: mount 'transmission' translational.w" in text_out
