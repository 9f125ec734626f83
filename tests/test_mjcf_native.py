"""The MJCF stands alone: its native springs (spatial tendons, the mount law linearised at the
operating point) hold the powertrain at its equilibrium in plain MuJoCo, with no pms callback;
pms switches them off when it loads the file (``load_system``), so its checks are unchanged.

The bounds, and why:
- At rest under the weight.  The tendons' rest lengths are chosen so that at the reference pose
  (the operating point: the static equilibrium under gravity, with the preload on MuJoCo's own
  kinematics) they give each mount's preload force and moment exactly; the linearisation error
  is zero at the point of linearisation, so the plain model's force residual there is the
  preload's own (below ``PRELOAD_CONVERGED``, measured 2e-10 to 5e-10 N) and the rest pose lies
  within K^-1 x that residual of the reference, about 1e-14 m.  Asserted: 1e-9 m, 1e-9 rad and
  1e-9 m/s or rad/s after 2 s of ``mj_step`` (room for round-off in the 10 m tendons' lengths).
- The tangent stiffness.  The pair along each axis has the tangent stiffness there and about the
  axis after next; opposed tendons cancel the transverse geometric stiffness T / l of a tendon
  under tension T, so what is left is second order: the finite-difference stiffness of the
  plain model matches the callback's (``modal.linearize_at``) to 1e-5 of its largest entry
  (measured 1e-7 to 1.3e-6: the central difference's own error).
- Under a load.  Away from the operating point the native springs are linear in the tendon
  lengths while the curves are not: the plain model's answer under 1 % of a load case differs
  from the callback's exact Newton answer by the curves' curvature over that deflection, asserted
  below 1e-3 of the displacement (measured 4.2e-6 on the measured-curve model).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from pms_analytic.model.reader import read_model
from pms_mujoco import modal
from pms_mujoco.mjcf import NATIVE_PREFIX, generate_mjcf
from pms_mujoco.statics import inverse_residual, newton_static
from pms_mujoco.system import load_system
from pms_mujoco.tolerances import PRELOAD_CONVERGED

MODELS = Path(__file__).resolve().parents[1] / "models"
REST = 1e-9  #: m, rad, m/s, rad/s: at rest at the reference pose (module docstring)


@pytest.fixture(autouse=True)
def no_callback_left():
    assert mujoco.get_mjcb_passive() is None
    yield
    assert mujoco.get_mjcb_passive() is None


def _plain(xml_path: Path):
    m = mujoco.MjModel.from_xml_path(str(xml_path))
    return m, mujoco.MjData(m)


def _written(pms, tmp_path: Path, name: str) -> Path:
    out = tmp_path / f"{name}.xml"
    code, _, err = pms("mjcf", MODELS / f"{name}.toml", "-o", out)
    assert code == 0, err
    return out


def _generalized_force(m, d, qpos) -> np.ndarray:
    d.qpos[:] = qpos
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)
    return (d.qfrc_passive - d.qfrc_bias).copy()


@pytest.mark.parametrize("name", ["longitudinal_4mount", "shangguan2011"])  # four mounts; a strut
def test_plain_mujoco_rests_at_the_equilibrium(pms, tmp_path, name):
    m, d = _plain(_written(pms, tmp_path, name))
    assert mujoco.get_mjcb_passive() is None and m.ntendon > 0
    assert np.abs(_generalized_force(m, d, m.qpos0)).max() < PRELOAD_CONVERGED
    mujoco.mj_resetData(m, d)
    for _ in range(int(round(2.0 / m.opt.timestep))):
        mujoco.mj_step(m, d)
    drift = d.qpos[:3] - m.qpos0[:3]
    turn = np.zeros(3)
    mujoco.mju_quat2Vel(turn, d.qpos[3:7], 1.0)  # the powertrain's rotation from the reference
    assert np.abs(drift).max() < REST and np.abs(turn).max() < REST
    assert np.abs(d.qvel).max() < REST


def test_a_kick_dies_out_at_the_same_rest(pms, tmp_path):
    """The native tendons' damping (the mounts' translational damping) brings a kicked
    powertrain back to the reference pose: a stable equilibrium, not just a balanced one."""
    m, d = _plain(_written(pms, tmp_path, "longitudinal_4mount"))
    d.qvel[:6] = [0.05, -0.05, 0.05, 0.2, 0.1, -0.2]
    peak = 0.0
    for _ in range(int(round(6.0 / m.opt.timestep))):
        mujoco.mj_step(m, d)
        peak = max(peak, float(np.abs(d.qpos[:3] - m.qpos0[:3]).max()))
    assert peak > 1e-4  # it did move (m)
    assert np.abs(d.qpos[:3] - m.qpos0[:3]).max() < REST and np.abs(d.qvel).max() < REST


@pytest.mark.parametrize("name", ["transverse_3mount_measured", "shangguan2011"])
def test_native_stiffness_is_the_callbacks_at_the_operating_point(name):
    xml = generate_mjcf(read_model(MODELS / f"{name}.toml"))
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    h, K = 1e-6, np.zeros((m.nv, m.nv))
    for j in range(m.nv):
        e = np.zeros(m.nv)
        e[j] = h
        qp, qm = m.qpos0.copy(), m.qpos0.copy()
        mujoco.mj_integratePos(m, qp, e, 1)
        mujoco.mj_integratePos(m, qm, -e, 1)
        K[:, j] = -(_generalized_force(m, d, qp) - _generalized_force(m, d, qm)) / (2 * h)
    Kc = modal.linearize_at(load_system(xml)).stiffness
    assert np.abs(K - Kc).max() < 1e-5 * np.abs(Kc).max()


def test_under_a_small_load_within_the_linearisation_error(pms, tmp_path):
    path = _written(pms, tmp_path, "transverse_3mount_measured")
    m, d = _plain(path)
    case = read_model(MODELS / "transverse_3mount_measured.toml").load_cases[0]
    force, moment = 0.01 * np.asarray(case.force), 0.01 * np.asarray(case.moment)
    exact = np.array(newton_static(load_system(path), (force, moment)).cg_translation_m)
    pt = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "powertrain")
    d.xfrc_applied[pt] = [*force, *moment]  # at the CG, world axes, as the callback's load
    for _ in range(int(round(8.0 / m.opt.timestep))):
        mujoco.mj_step(m, d)
    assert np.abs(d.qvel).max() < REST
    native = d.qpos[:3] - m.qpos0[:3]
    assert np.linalg.norm(exact) > 1e-5  # 10 um and more: a real deflection
    assert np.linalg.norm(native - exact) < 1e-3 * np.linalg.norm(exact)


def test_pms_switches_the_native_springs_off(tmp_path):
    model = read_model(MODELS / "shangguan2011.toml")
    xml = generate_mjcf(model)
    assert "NATIVE SPRINGS (plain MuJoCo)" in xml and "PMS CALLBACK DATA" in xml
    system = load_system(xml)
    m = system.model
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_TENDON, t) for t in range(m.ntendon)]
    assert names and all(n.startswith(NATIVE_PREFIX) for n in names)
    assert not m.tendon_stiffness.any() and not m.tendon_damping.any()
    plain = mujoco.MjModel.from_xml_string(xml)
    assert plain.tendon_stiffness.all()
    # with the springs off and no callback the powertrain carries nothing: the full weight
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    weight = system.powertrain_mass * system.gravity
    assert abs((d.qfrc_bias - d.qfrc_passive)[2] - weight) < 1e-9 * weight
    # and with the callback it is at rest at the reference (the callback alone carries it)
    assert inverse_residual(system) < PRELOAD_CONVERGED
