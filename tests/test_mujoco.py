"""The MuJoCo side (pms_mujoco): MJCF, preload, callback hygiene, statics, dynamics, CLI."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np
import pytest

from pms_analytic.model import ModelError, connections
from pms_analytic.reader import read_model
from pms_mujoco.dynamics import history_csv, simulate
from pms_mujoco.forces import mount_forces
from pms_mujoco.mjcf import generate_mjcf
from pms_mujoco.preload import static_preload
from pms_mujoco.statics import inverse_residual, mount_states, newton_static, settle
from pms_mujoco.system import build_system, load_system, origin_slopes, site_pairs

MODEL_PATH = Path(__file__).resolve().parents[1] / "models" / "shangguan2011.toml"
CONFIGS = [("generic", "all"), ("generic", "strut-mount1"), ("simplified", None)]


@pytest.fixture(scope="module")
def model():
    return read_model(MODEL_PATH)


@pytest.fixture(scope="module")
def systems(model):
    return {(s, r): build_system(model, s, r) for s, r in CONFIGS}


@pytest.fixture(autouse=True)
def no_callback_left():
    assert mujoco.get_mjcb_passive() is None
    yield
    assert mujoco.get_mjcb_passive() is None, "a test left the passive callback installed"


def _inertia_from_mj(m, body: int) -> np.ndarray:
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, m.body_iquat[body])
    r = rot.reshape(3, 3)
    return r @ np.diag(m.body_inertia[body]) @ r.T


# --- MJCF -----------------------------------------------------------------------------------


def test_mjcf_compiles_with_the_model_masses_and_inertia(model):
    xml = generate_mjcf(model)
    m = mujoco.MjModel.from_xml_string(xml)
    pt = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "powertrain")
    st = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "strut0")
    assert m.body_mass[pt] == model.powertrain.mass
    np.testing.assert_allclose(_inertia_from_mj(m, pt), model.powertrain.inertia, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(m.body_ipos[pt], 0.0)
    assert m.body_mass[st] == pytest.approx(1e-3 * model.powertrain.mass, rel=1e-15)
    assert m.body_gravcomp[st] == 1.0 and m.body_gravcomp[pt] == 0.0
    np.testing.assert_array_equal(m.opt.gravity, [0.0, 0.0, -model.gravity])
    assert m.nq == 14 and m.nv == 12 and m.nsite == 8
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)
    # the strut's reference point is the midpoint of P1 P2 (PCS)
    s = model.struts[0]
    np.testing.assert_allclose(m.body_pos[st], s.centre - model.powertrain.cg, rtol=0, atol=1e-15)
    # strut mass option, and the simplified model has no strut body
    m2 = mujoco.MjModel.from_xml_string(generate_mjcf(model, strut_mass=0.5))
    assert m2.body_mass[st] == 0.5
    m3 = mujoco.MjModel.from_xml_string(generate_mjcf(model, "simplified", None))
    assert m3.nbody == 2 and m3.nv == 6


def test_mjcf_is_deterministic_and_round_trips_exactly(model):
    for strut, rot in CONFIGS:
        xml = generate_mjcf(model, strut, rot)
        assert xml == generate_mjcf(model, strut, rot)
        s = load_system(xml)
        conns = connections(model, strut, rot or "all")
        assert [c.name for c in s.connections] == [c.name for c in conns]
        for a, b in zip(s.connections, conns):
            assert a.translational == b.mount.translational and a.rotational == b.mount.rotational
            np.testing.assert_array_equal(a.lcs, b.mount.orientation)
            np.testing.assert_array_equal(a.position, b.position)
            assert (a.body_a, a.body_b) == (b.body_a, b.body_b)
        # the preload read back is bit for bit the one MuJoCo's Jacobians give for this model
        kt, kr = origin_slopes(s)
        pre = static_preload(s.model, site_pairs(s), kt, kr, s.body_ids[0], s.powertrain_mass)
        np.testing.assert_array_equal(s.preload, np.hstack([pre.translational, pre.rotational]))
        assert [c.name for c in s.load_cases] == [c.name for c in model.load_cases]
        for a, b in zip(s.load_cases, model.load_cases):
            np.testing.assert_array_equal(a.force, b.force)
            np.testing.assert_array_equal(a.moment, b.moment)
        assert s.gravity == model.gravity and s.powertrain_mass == model.powertrain.mass
        np.testing.assert_array_equal(s.inertia, model.powertrain.inertia)
        assert (s.strut, s.rotational) == (strut, rot or "none")
        assert s.body_labels == (("powertrain", "torque_strut") if strut == "generic" else ("powertrain",))


def test_load_system_rejects_other_mjcf():
    with pytest.raises(ModelError, match="not a pms MJCF"):
        load_system("<mujoco><worldbody><body><freejoint/><inertial pos='0 0 0' mass='1' "
                    "diaginertia='1 1 1'/></body></worldbody></mujoco>")


def test_placeholder_inertia_and_ill_posed_roll_are_warned(model):
    no_inertia = dataclasses.replace(model, powertrain=dataclasses.replace(model.powertrain, inertia=None))
    with pytest.warns(UserWarning, match="placeholder"):
        s = load_system(generate_mjcf(no_inertia))
    assert any("placeholder" in w for w in s.warnings)
    with pytest.warns(UserWarning, match="ill-posed"):
        s = load_system(generate_mjcf(model, "generic", "none"))
    assert any("ill-posed" in w for w in s.warnings)


# --- preload and the reference equilibrium --------------------------------------------------


def test_preload_gives_the_static_sag(systems):
    s = systems[("generic", "all")]
    kt, kr = origin_slopes(s)
    q = static_preload(s.model, site_pairs(s), kt, kr, s.body_ids[0], s.powertrain_mass).q
    # the paper-step static sag (linear springs, small angles); printed: (0.1711, 0.009x,
    # -4.385) mm, (0.0048, 0.0268, 0.0152) deg.  The y value is 0.00935 mm.
    np.testing.assert_allclose(q[:3] * 1e3, [0.1711, 0.00935, -4.3854], rtol=0, atol=5e-5)
    np.testing.assert_allclose(np.degrees(q[3:6]), [0.0048, 0.0268, 0.0152], rtol=0, atol=5e-5)


@pytest.mark.parametrize("config", CONFIGS)
def test_reference_pose_is_an_equilibrium_under_the_weight(systems, config):
    s = systems[config]
    assert inverse_residual(s, None, None) < 1e-9
    # a displaced pose is not
    poses = np.zeros((s.nb, 6))
    poses[0, 2] = 1e-4
    assert inverse_residual(s, poses, None) > 1.0
    res = settle(s, None)
    assert res.converged, res.message
    assert np.max(np.abs(res.poses)) < 1e-12
    # at the reference the deflections are the preload and the reactions carry the weight
    states = mount_states(s)
    for st, c in zip(states, s.connections):
        np.testing.assert_allclose(st.deflection_mm, np.array(c.preload[:3]) * 1e3, rtol=0, atol=1e-12)
    on_pt = [st for st, c in zip(states, s.connections) if c.body_a == 0]
    total = np.sum([st.force_N for st in on_pt], axis=0)
    np.testing.assert_allclose(total, [0.0, 0.0, s.powertrain_mass * s.gravity], rtol=0, atol=1e-9)


# --- callback hygiene -----------------------------------------------------------------------


def test_callback_removed_when_the_block_raises(systems):
    s = systems[("generic", "all")]
    with pytest.raises(ValueError):
        with mount_forces(s):
            assert mujoco.get_mjcb_passive() is not None
            raise ValueError("boom")
    assert mujoco.get_mjcb_passive() is None


class _Exploding:
    """A curve whose force raises (a callback that fails inside mj_step)."""

    is_zero = False
    slopes = (1.0,)
    origin_slope = 1.0

    def force(self, x):
        raise ZeroDivisionError("exploding curve")


def test_callback_removed_when_a_step_raises(model):
    s = build_system(model)
    bad = dataclasses.replace(s.connections[0], translational=(_Exploding(),) * 3)
    broken = dataclasses.replace(s, connections=(bad,) + s.connections[1:])
    d = mujoco.MjData(broken.model)
    with pytest.raises(Exception, match="exploding|Python exception"):
        with mount_forces(broken):
            mujoco.mj_step(broken.model, d)
    assert mujoco.get_mjcb_passive() is None
    # and stepping a model the callback was not installed for fails loudly, then cleans up
    other = build_system(model, "simplified")
    with pytest.raises(Exception, match="not installed for|Python exception"):
        with mount_forces(s):
            mujoco.mj_step(other.model, mujoco.MjData(other.model))
    assert mujoco.get_mjcb_passive() is None


def test_nesting_is_refused(systems):
    a, b = systems[("generic", "all")], systems[("simplified", None)]
    with mount_forces(a):
        with pytest.raises(RuntimeError, match="already installed"):
            with mount_forces(b):
                pass
        assert mujoco.get_mjcb_passive() is not None  # the outer one is still in place
        with pytest.raises(RuntimeError, match="callback is installed"):
            load_system(a.xml)  # compiling while installed is refused clearly


# --- statics --------------------------------------------------------------------------------


def _balance(s, res, load):
    """Force and moment sums on the powertrain and on every strut at the result pose."""
    poses = res.poses
    cg = poses[0, :3]
    f_pt = np.array(load[0]) + [0.0, 0.0, -s.powertrain_mass * s.gravity]
    m_pt = np.array(load[1], dtype=float)
    strut_f = np.zeros((s.nb, 3))
    strut_m = np.zeros((s.nb, 3))
    d = mujoco.MjData(s.model)
    d.qpos[:] = s.qpos_from_poses(poses)
    mujoco.mj_kinematics(s.model, d)
    for st, c in zip(res.mounts, s.connections):
        f, mo = np.array(st.force_N), np.array(st.moment_Nm)
        pa = d.site_xpos[c.site_a]
        if c.body_a == 0:
            f_pt += f
            m_pt += np.cross(pa - cg, f) + mo
        else:
            strut_f[c.body_a] += f
            strut_m[c.body_a] += np.cross(pa, f) + mo
        if c.body_b > 0:
            strut_f[c.body_b] -= f
            strut_m[c.body_b] -= np.cross(pa, f) + mo
    return f_pt, m_pt, strut_f, strut_m


@pytest.mark.parametrize("config", CONFIGS)
def test_settle_and_newton_agree_for_the_paper_cases(model, systems, config):
    s = systems[config]
    for case in model.load_cases:
        a, b = settle(s, case.name), newton_static(s, case)
        assert a.converged, a.message
        assert b.converged, b.message
        assert a.max_residual < 1e-6 and b.max_residual < 1e-8
        assert np.max(np.abs(a.poses[:, :3] - b.poses[:, :3])) * 1e3 < 1e-3
        assert np.degrees(np.max(np.abs(a.poses[:, 3:] - b.poses[:, 3:]))) < 1e-4
        for x, y in zip(a.mounts, b.mounts):
            assert x.name == y.name
            assert np.max(np.abs(np.subtract(x.force_N, y.force_N))) < 0.05
            assert np.max(np.abs(np.subtract(x.moment_Nm, y.moment_Nm))) < 0.05
            assert np.max(np.abs(np.subtract(x.deflection_mm, y.deflection_mm))) < 1e-3
        # the reported reactions balance the load and the weight (mount_states agrees with
        # the forces MuJoCo integrated)
        f, mo, sf, sm = _balance(s, b, (case.force, case.moment))
        assert np.max(np.abs(f)) < 1e-6 and np.max(np.abs(mo)) < 1e-6
        assert np.max(np.abs(sf)) < 1e-6 and np.max(np.abs(sm)) < 1e-6
        assert b.cg_translation_mm == pytest.approx(tuple(b.poses[0, :3] * 1e3))
        assert a.wall_s > 0 and b.wall_s > 0


def test_the_load_moves_the_powertrain(systems):
    s = systems[("generic", "all")]
    res = newton_static(s, "lateral")
    assert res.cg_translation_mm[1] > 5.0  # 5 g lateral pushes it several mm along +Y
    assert inverse_residual(s, res.poses, "lateral") < 1e-8
    assert inverse_residual(s, res.poses, None) > 100.0


def test_instability_and_step_limit_are_reported(systems, tmp_path, monkeypatch):
    s = systems[("generic", "all")]
    monkeypatch.chdir(tmp_path)
    res = settle(s, "lateral", dt=0.05)
    assert not res.converged
    assert "unstable" in res.message or "diverged" in res.message
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()  # MuJoCo's warning went into the message
    assert mujoco.get_mju_user_warning() is None
    res = settle(s, "lateral", max_steps=20)
    assert not res.converged and "step limit" in res.message
    # the model's own settings are restored afterwards
    assert s.model.opt.timestep == 2e-3 and np.all(s.model.dof_damping == 0.0)
    assert s.model.body_mass[s.body_ids[1]] == pytest.approx(s.strut_mass, rel=1e-15)


def test_two_models_in_one_process_do_not_interfere(model, systems):
    a = systems[("generic", "all")]
    b = systems[("simplified", None)]
    stiff = dataclasses.replace(model, powertrain=dataclasses.replace(model.powertrain, mass=80.0))
    c = build_system(stiff)
    ra1 = newton_static(a, "vertical")
    rb = newton_static(b, "vertical")
    rc = settle(c, "vertical")
    ra2 = newton_static(a, "vertical")
    np.testing.assert_array_equal(ra1.poses, ra2.poses)
    assert np.max(np.abs(ra1.poses[0] - rb.poses[0])) > 1e-5
    assert rc.converged and abs(rc.cg_translation_mm[2] - ra1.cg_translation_mm[2]) > 0.01


# --- dynamics and CLI -----------------------------------------------------------------------


def test_simulate_records_a_ramp(systems):
    s = systems[("generic", "all")]
    hist = simulate(s, "vertical", ramp_s=0.02, duration_s=0.04)
    n = len(hist.t)
    assert hist.t[0] == 0.0 and hist.t[-1] == pytest.approx(0.04, abs=hist.dt)
    assert hist.force_N.shape == (n, 4, 3) and hist.cg_mm.shape == (n, 3)
    assert hist.load_scale[0] == 0.0 and hist.load_scale[-1] == 1.0
    assert np.all(np.isfinite(hist.force_N))
    assert hist.cg_mm[-1, 2] > 1.0  # 5 g upward lifts the CG
    text = history_csv(hist)
    assert text.splitlines()[0].startswith("t_s,load_scale,cg_x_mm")
    assert len(text.splitlines()) == n + 1
    with pytest.raises(ModelError):
        simulate(s, "vertical", ramp_s=0.0, duration_s=-1.0)


def test_cli_mjcf_and_simulate(tmp_path, model):
    from pms.cli import main

    out = tmp_path / "m.xml"
    assert main(["mjcf", str(MODEL_PATH), "-o", str(out)]) == 0
    from pms_mujoco.dynamics import stable_timestep

    written = out.read_text()
    dt = stable_timestep(load_system(written))
    assert 1e-6 < dt < 1e-3  # the stiff strut modes: far below the generic 2 ms
    assert written == generate_mjcf(model).replace('timestep="0.002"', f'timestep="{dt!r}"')
    csv = tmp_path / "lt.csv"
    assert main(["simulate", str(MODEL_PATH), "--case", "large_torque", "--strut", "simplified",
                 "--duration", "0.02", "-o", str(csv)]) == 0
    assert csv.exists() and (tmp_path / "lt.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["simulate", str(MODEL_PATH), "--case", "nope", "-o", str(csv)]) == 2
    assert main(["mjcf", str(MODEL_PATH), "--strut-mass", "0", "-o", str(out)]) == 2
