"""The MuJoCo side (pms_mujoco): MJCF, preload, callback hygiene, statics, dynamics, CLI."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np
import pytest

from pms_analytic.model import tolerances as tol
from pms_analytic.statics.assembly import assemble, static_step
from pms_analytic.model.model import ModelError, connections
from pms_analytic.model.reader import read_model
from pms_mujoco.dynamics import dynamic_matrices, history_csv, simulate
from pms_mujoco.forces import mount_forces
from pms_mujoco.linear import STABILITY_SAFETY, damped_modes, largest_stable_step, spectral_radius
from pms_mujoco.mjcf import generate, generate_mjcf
from pms_mujoco.preload import static_preload
from pms_mujoco.statics import NEWTON_RESIDUAL_TOL, SETTLE_RESIDUAL_TOL, inverse_residual, mount_states, newton_static, settle
from pms_mujoco.system import build_system, load_system, origin_slopes, site_pairs

MODEL_PATH = Path(__file__).resolve().parents[1] / "models" / "shangguan2011.toml"
CONFIGS = [("generic", "all"), ("generic", "strut-mount1"), ("simplified", None)]


@pytest.fixture(scope="module")
def model():
    return read_model(MODEL_PATH)


@pytest.fixture(scope="module")
def systems(model):
    return {(s, r): build_system(model, strut=s, rotational=r) for s, r in CONFIGS}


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
    native = sum(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SITE, i).startswith("pms_native_") for i in range(m.nsite))
    assert m.nq == 14 and m.nv == 12 and m.nsite - native == 8 and native == 2 * m.ntendon  # + the native springs' ends
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)
    # the strut's reference point is the midpoint of P1 P2 (PCS)
    s = model.struts[0]
    np.testing.assert_allclose(m.body_pos[st], s.centre - model.powertrain.cg, rtol=0, atol=1e-15)
    # strut mass option, and the simplified model has no strut body
    m2 = mujoco.MjModel.from_xml_string(generate_mjcf(model, strut_mass=0.5))
    assert m2.body_mass[st] == 0.5
    m3 = mujoco.MjModel.from_xml_string(generate_mjcf(model, strut="simplified"))
    assert m3.nbody == 2 and m3.nv == 6


def test_mjcf_is_deterministic_and_round_trips_exactly(model):
    for strut, rot in CONFIGS:
        xml = generate_mjcf(model, strut=strut, rotational=rot)
        assert xml == generate_mjcf(model, strut=strut, rotational=rot)
        s = load_system(xml)
        conns = connections(model, strut, rot or "all")
        assert [c.name for c in s.connections] == [c.name for c in conns]
        for a, b in zip(s.connections, conns):
            assert a.translational == b.mount.translational and a.rotational == b.mount.rotational
            np.testing.assert_array_equal(a.lcs, b.mount.orientation)
            np.testing.assert_array_equal(a.position, b.position)
            assert (a.body_a, a.body_b) == (b.body_a, b.body_b)
        assert [c.name for c in s.load_cases] == [c.name for c in model.load_cases]
        for a, b in zip(s.load_cases, model.load_cases):
            np.testing.assert_array_equal(a.force, b.force)
            np.testing.assert_array_equal(a.moment, b.moment)
        assert s.gravity == model.gravity and s.powertrain_mass == model.powertrain.mass
        np.testing.assert_array_equal(s.inertia, model.powertrain.inertia)
        # the rotational set took effect: simplified has no rotational stiffness; set II keeps
        # it only at each strut's mount 1
        for c in s.connections:
            held = not all(cv.is_zero for cv in c.rotational)
            assert held == (strut == "generic" and (rot == "all" or c.name.endswith("/mount1"))), c.name
        assert s.body_labels == (("powertrain", "torque_strut") if strut == "generic" else ("powertrain",))


def test_load_system_rejects_other_mjcf():
    with pytest.raises(ModelError, match="not a pms MJCF"):
        load_system("<mujoco><worldbody><body><freejoint/><inertial pos='0 0 0' mass='1' "
                    "diaginertia='1 1 1'/></body></worldbody></mujoco>")


def test_load_system_takes_a_path_or_xml_text(tmp_path, model):
    xml = generate_mjcf(model)
    f = tmp_path / "pt.xml"
    f.write_text(xml, encoding="utf-8")
    from_text, from_path, from_str = load_system(xml), load_system(f), load_system(str(f))
    for s in (from_path, from_str):
        assert s.xml == xml
        np.testing.assert_array_equal(s.preload, from_text.preload)
        np.testing.assert_array_equal(s.model.qpos0, from_text.model.qpos0)
        assert s.model.opt.timestep == from_text.model.opt.timestep
    assert load_system("\n  " + xml).model.nv == from_text.model.nv  # leading blanks: still text


@pytest.mark.parametrize("source, message", [
    ("models/shangguan2011.toml", "expected MJCF text .* or the path of an .xml file"),
    ("pt", "expected MJCF text"),
    ("missing.xml", "missing.xml: no such file"),
    (Path("missing.xml"), "missing.xml: no such file"),
    (b"<mujoco/>", "got bytes"),
    (None, "got NoneType"),
])
def test_load_system_says_what_it_wants(tmp_path, monkeypatch, source, message):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ModelError, match=message):
        load_system(source)


def test_placeholder_inertia_and_ill_posed_roll_are_warned(model):
    no_inertia = dataclasses.replace(model, powertrain=dataclasses.replace(model.powertrain, inertia=None))
    with pytest.warns(UserWarning, match="placeholder"):
        s = load_system(generate_mjcf(no_inertia))
    assert any("placeholder" in w for w in s.warnings)
    with pytest.warns(UserWarning, match="ill-posed"):
        s = load_system(generate_mjcf(model, strut="generic", rotational="none"))
    assert any("ill-posed" in w for w in s.warnings)


# --- preload and the reference equilibrium --------------------------------------------------


@pytest.mark.parametrize("config", CONFIGS)
def test_preload_is_the_analytic_k3_static_sag(model, systems, config):
    """MuJoCo's static step (site Jacobians) against pms_analytic's (its own B matrices): the
    same linear k3 problem built two independent ways."""
    s = systems[config]
    kt, kr = origin_slopes(s)
    q = static_preload(s.model, site_pairs(s), kt, kr, s.body_ids[0], s.powertrain_mass).q
    qa = static_step(assemble(model, config[0], config[1] or "none")).q
    for b in range(s.nb):  # per body: translation (m), rotation (rad)
        a = s.dof_adr[b]
        assert np.abs(q[a:a + 3] - qa[6 * b:6 * b + 3]).max() * 1e3 <= tol.CROSSCHECK_MM
        assert np.degrees(np.abs(q[a + 3:a + 6] - qa[6 * b + 3:6 * b + 6]).max()) <= tol.CROSSCHECK_DEG
    assert q[2] * 1e3 < -1.0  # it does sag: about 4 mm under the weight


@pytest.mark.parametrize("config", CONFIGS)
def test_preload_springs_carry_the_weight_by_hand(systems, config):
    """The preload read back from the MJCF, through the origin slopes, LCS matrices and mount
    points alone (numpy, no MuJoCo), balances the weight on the powertrain (force and moment
    about the CG) and leaves every (gravity-compensated) strut body in balance."""
    s = systems[config]
    force = np.zeros((s.nb, 3))
    moment = np.zeros((s.nb, 3))
    force[0, 2] = -s.powertrain_mass * s.gravity
    kt, kr = origin_slopes(s)
    for c, k_t, k_r in zip(s.connections, kt, kr):
        pre = np.array(c.preload)
        f_on_b = c.lcs.T @ (k_t * pre[:3])  # spring force on B, world axes
        m_on_b = c.lcs.T @ (k_r * pre[3:])
        for body, sign in ((c.body_a, -1.0), (c.body_b, 1.0)):
            if body < 0:
                continue
            arm = c.position - s.reference[body]
            force[body] += sign * f_on_b
            moment[body] += sign * (np.cross(arm, f_on_b) + m_on_b)
    assert np.abs(force).max() < 1e-9 * s.powertrain_mass * s.gravity
    assert np.abs(moment).max() < 1e-9 * s.powertrain_mass * s.gravity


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
    other = build_system(model, strut="simplified")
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
        assert inverse_residual(s, a.poses, case) < SETTLE_RESIDUAL_TOL  # checked afresh, not as reported
        assert inverse_residual(s, b.poses, case) < NEWTON_RESIDUAL_TOL
        assert np.max(np.abs(a.poses[:, :3] - b.poses[:, :3])) * 1e3 <= tol.CROSSCHECK_MM
        assert np.degrees(np.max(np.abs(a.poses[:, 3:] - b.poses[:, 3:]))) <= tol.CROSSCHECK_DEG
        for x, y in zip(a.mounts, b.mounts):
            assert x.name == y.name
            assert np.max(np.abs(np.subtract(x.force_N, y.force_N))) <= tol.CROSSCHECK_N
            assert np.max(np.abs(np.subtract(x.moment_Nm, y.moment_Nm))) <= tol.CROSSCHECK_N
            assert np.max(np.abs(np.subtract(x.deflection_mm, y.deflection_mm))) <= tol.CROSSCHECK_MM
            assert np.max(np.abs(np.subtract(x.rotation_deg, y.rotation_deg))) <= tol.CROSSCHECK_DEG
        # the reported reactions balance the load and the weight (mount_states agrees with
        # the forces MuJoCo integrated)
        f, mo, sf, sm = _balance(s, b, (case.force, case.moment))
        assert np.max(np.abs(f)) < 1e-6 and np.max(np.abs(mo)) < 1e-6
        assert np.max(np.abs(sf)) < 1e-6 and np.max(np.abs(sm)) < 1e-6


def test_the_load_moves_the_powertrain(systems):
    s = systems[("generic", "all")]
    res = newton_static(s, "lateral")
    assert res.cg_translation_mm[1] > 5.0  # 5 g lateral pushes it several mm along +Y
    assert inverse_residual(s, res.poses, "lateral") < NEWTON_RESIDUAL_TOL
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
    # the model's own settings are restored afterwards (also after an unstable run)
    assert s.model.opt.timestep == _written_timestep(s) and np.all(s.model.dof_damping == 0.0)
    assert s.model.body_mass[s.body_ids[1]] == pytest.approx(s.strut_mass, rel=1e-15)


def _written_timestep(system) -> float:
    """The <option timestep> of the system's MJCF text, compiled afresh."""
    return float(mujoco.MjModel.from_xml_string(system.xml).opt.timestep)


def test_settle_newton_and_simulate_leave_the_users_timestep(model):
    s = build_system(model)
    written = _written_timestep(s)
    assert written == generate(model).timestep
    res = settle(s, "typical1")
    assert res.converged and res.dt != written  # settle ran at its own step...
    assert s.model.opt.timestep == written  # ...and left the user's
    assert newton_static(s, "typical1").converged and s.model.opt.timestep == written
    simulate(s, "typical1", ramp_s=0.0, duration_s=0.002, dt=1e-5)
    assert s.model.opt.timestep == written and np.all(s.model.dof_damping == 0.0)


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


# --- dynamics, the written timestep, the MJCF command ---------------------------------------


def test_simulate_records_a_ramp(systems):
    s = systems[("generic", "all")]
    hist = simulate(s, "vertical", ramp_s=0.02, duration_s=0.04)
    n = len(hist.t)
    assert hist.t[0] == 0.0 and hist.t[-1] == pytest.approx(0.04, abs=hist.dt)
    assert hist.force_N.shape == (n, 4, 3) and hist.cg_mm.shape == (n, 3)
    assert hist.deflection_mm.shape == (n, 4, 3) and hist.rotation_deg.shape == (n, 4, 3)
    assert hist.load_scale[0] == 0.0 and hist.load_scale[-1] == 1.0
    assert np.all(np.isfinite(hist.force_N))
    assert hist.cg_mm[-1, 2] > 1.0  # 5 g upward lifts the CG
    # at rest at the reference the deflections are the static preload of the MJCF
    np.testing.assert_allclose(hist.deflection_mm[0], s.preload[:, :3] * 1e3, rtol=0, atol=1e-12)
    np.testing.assert_allclose(hist.rotation_deg[0], np.degrees(s.preload[:, 3:]), rtol=0, atol=1e-12)
    text = history_csv(hist)
    head = text.splitlines()[0].split(",")
    assert head[:3] == ["t_s", "load_scale", "cg_x_mm"] and len(head) == 8 + 4 * 12
    assert head[8:20] == [f"engine:{k}" for k in ("Fx_N", "Fy_N", "Fz_N", "Mx_Nm", "My_Nm", "Mz_Nm", "u_mm",
                                                   "v_mm", "w_mm", "ru_deg", "rv_deg", "rw_deg")]
    assert len(text.splitlines()) == n + 1
    with pytest.raises(ModelError):
        simulate(s, "vertical", ramp_s=0.0, duration_s=-1.0)
    with pytest.raises(ModelError, match="longer than the duration"):
        simulate(s, "vertical", ramp_s=0.04, duration_s=0.02)
    with pytest.raises(ModelError, match="exceed the limit"):
        simulate(s, "vertical", ramp_s=0.0, duration_s=1.0, max_steps=100)


def test_damped_modes_of_one_oscillator():
    """A hand-made oscillator: omega 10 rad/s, 7 % damping."""
    w, z = 10.0, 0.07
    modes = damped_modes(np.eye(1), np.array([[w * w]]), np.array([[2 * z * w]]))
    assert modes.damping_ratio == pytest.approx([z], rel=1e-12)
    assert modes.decay == pytest.approx([z * w], rel=1e-12)
    assert modes.frequency_hz == pytest.approx([w * np.sqrt(1 - z * z) / (2 * np.pi)], rel=1e-12)
    # semi-implicit Euler on it: the step matrix has trace 2 - h^2 w^2 - h c and determinant
    # 1 - h c (c = 2 z w); Jury's condition 1 + trace + det >= 0 gives w^2 h^2 + 2 c h <= 4,
    # h_max = 2 (sqrt(1 + z^2) - z) / w
    h = largest_stable_step(np.eye(1), np.array([[w * w]]), np.array([[2 * z * w]]))
    assert h == pytest.approx(2.0 * (np.sqrt(1.0 + z * z) - z) / w, rel=1e-9)


def test_default_damping_gives_the_documented_modal_damping(systems):
    """The dynamics docstring and the simulate help say 5.7-14 % for the paper's model."""
    zeta = damped_modes(*dynamic_matrices(systems[("generic", "all")], "origin")).damping_ratio
    assert len(zeta) == 12  # six powertrain and six strut modes, all underdamped
    assert 5.7 <= round(100 * zeta.min(), 1) and round(100 * zeta.max(), 1) <= 14.0


def test_written_timestep_is_half_the_largest_stable_step(systems):
    for config, s in systems.items():
        dt = _written_timestep(s)
        M, K, C = dynamic_matrices(s, "max")
        assert spectral_radius(M, K, C, dt / STABILITY_SAFETY * (1 - 1e-9)) <= 1.0 + 1e-12, config
        assert spectral_radius(M, K, C, dt / STABILITY_SAFETY * (1 + 1e-6)) > 1.0 + 1e-12, config


def _plain_loop(system, load, steps: int, dt: float | None = None, qvel: float = 0.0):
    """What a user writes: mj_step in a loop inside mount_forces(damping=True).  Returns
    (bad-acceleration warnings, all finite, peak |pose| per body row (nb, 6))."""
    m, d = system.model, mujoco.MjData(system.model)
    written = m.opt.timestep
    bad = int(mujoco.mjtWarning.mjWARN_BADQACC)
    peak = np.zeros((system.nb, 6))
    d.qvel[:] = qvel
    try:
        if dt is not None:
            m.opt.timestep = dt
        with mount_forces(system, load, damping=True):
            for _ in range(steps):
                mujoco.mj_step(m, d)
                peak = np.maximum(peak, np.abs(system.poses_from_qpos(d.qpos)))
    finally:
        m.opt.timestep = written
    return d.warning[bad].number, bool(np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))), peak


def test_a_plain_mj_step_loop_is_stable_at_the_written_timestep(systems):
    """A load applied suddenly at the written step: no bad acceleration, and each body's
    motion stays within twice its static displacement under that load (the step-response
    bound of a damped oscillator: the overshoot is below 100 %)."""
    s = systems[("generic", "all")]
    st = newton_static(s, "lateral")
    assert st.converged and st.max_residual < NEWTON_RESIDUAL_TOL
    warnings, finite, peak = _plain_loop(s, s.case("lateral"), 4000)
    assert warnings == 0 and finite
    for b in range(s.nb):
        assert np.abs(peak[b, :3]).max() <= 2.0 * np.abs(st.poses[b, :3]).max()
        assert np.abs(peak[b, 3:]).max() <= 2.0 * np.abs(st.poses[b, 3:]).max()


def test_the_stability_limit_is_where_the_linearisation_puts_it(systems):
    """MuJoCo's own stepping, near the reference (small motion: origin slopes), turns
    unstable just above the largest stable step of the linearisation and not just below;
    the written step (from the stiffest slopes) is below both."""
    s = systems[("generic", "all")]
    M, K0, C = dynamic_matrices(s, "origin")
    limit = largest_stable_step(M, K0, C)
    assert _written_timestep(s) < 0.5 * limit
    below = _plain_loop(s, None, 3000, dt=0.95 * limit, qvel=1e-3)
    above = _plain_loop(s, None, 3000, dt=1.05 * limit, qvel=1e-3)
    assert below[0] == 0 and below[1] and below[2].max() < 1e-3
    assert above[0] > 0  # MuJoCo flagged the instability (and reset the state)


def _count_compiles(monkeypatch) -> list[str]:
    """Count every way of compiling a MuJoCo model from here on."""
    calls: list[str] = []

    def counting(name, original):
        def f(*args, **kw):
            calls.append(name)
            return original(*args, **kw)
        return f

    for name in ("from_xml_string", "from_xml_path", "from_binary_path"):
        monkeypatch.setattr(mujoco.MjModel, name, staticmethod(counting(name, getattr(mujoco.MjModel, name))))
    monkeypatch.setattr(mujoco.MjSpec, "compile", counting("MjSpec.compile", mujoco.MjSpec.compile))
    return calls


def test_cli_mjcf_compiles_once_and_writes_the_api_output(tmp_path, model, monkeypatch, capsys):
    from pms.cli.main import main

    out = tmp_path / "m.xml"
    calls = _count_compiles(monkeypatch)
    assert main(["mjcf", str(MODEL_PATH), "-o", str(out)]) == 0
    assert calls == ["from_xml_string"]  # the draft for the preload and the timestep, nothing else
    del calls[:]
    xml = generate_mjcf(model)
    assert calls == ["from_xml_string"]
    del calls[:]
    build_system(model)
    assert calls == ["from_xml_string", "from_xml_string"]  # the draft, then the final text
    monkeypatch.undo()
    assert out.read_text() == xml  # the command writes what the API gives, stable timestep included
    err = capsys.readouterr().err
    assert f"timestep {_written_timestep(load_system(out)):.3g} s" in err
    assert main(["mjcf", str(MODEL_PATH), "--strut-mass", "0", "-o", str(out)]) == 2
