"""The MuJoCo statics (pms_mujoco/statics.py: ``settle``, ``newton_static``,
``inverse_residual``) with the compiled mount-force callback (pms_mujoco/compiled_forces.py,
chosen by ``callbacks.undamped_mount_forces``) give the Python callback's answers: the same
iterations, poses and residuals to round-off, on example models and through Newton's load
stepping (which sets the held load in place); the compiled callback serves the two MjData
``settle`` uses and still refuses a third."""

from __future__ import annotations

import subprocess
import sys
import warnings

import mujoco
import numpy as np
import pytest

from pms_analytic.model.reader import read_model
from pms_mujoco import callbacks, forces, statics
from pms_mujoco.compiled_forces import compiled_mount_forces
from pms_mujoco.system import build_system
from tests.conftest import ROOT

POSE_ROUND_OFF = 1e-12  #: m and rad: the poses of the two callbacks
#: N and N m: residuals of the two callbacks (round-off of mount forces of 1e3-1e4 N: 1e-13 of them)
FORCE_ROUND_OFF = 1e-9

#: cheap cases of the example models (one per model, with and without struts)
CASES = [("shangguan2011", "typical1"), ("longitudinal_4mount", "bump_3g"),
         ("transverse_3mount_inclined", "reverse_max"), ("transverse_3mount_measured", "drive")]


def _system(path):
    model = read_model(path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a placeholder inertia: statics do not depend on it
        return model, build_system(model)


def _python_forces(system, data, load=None, *, also=None, stepping=False):
    """What ``undamped_mount_forces`` gives where the compiled callback does not apply."""
    return forces.mount_forces(system, load, damping=False)


def _no_python_forces(*args, **kwargs):
    raise AssertionError("the Python callback was used where the compiled one applies")


def _both(monkeypatch, run):
    """``run()`` with the compiled callback (the Python one refused), then with the Python one."""
    with monkeypatch.context() as mp:
        mp.setattr(callbacks, "mount_forces", _no_python_forces)  # the name the chooser calls
        compiled = run()
    with monkeypatch.context() as mp:
        mp.setattr(statics, "undamped_mount_forces", _python_forces)
        python = run()
    return compiled, python


def _same(a, b, pose_tol=POSE_ROUND_OFF):
    assert a.converged and b.converged, (a.message, b.message)
    assert a.iterations == b.iterations
    assert np.abs(a.poses - b.poses).max() <= pose_tol
    assert abs(a.max_residual - b.max_residual) <= FORCE_ROUND_OFF
    fa, fb = (np.array([m.force_N for m in x.mounts]) for x in (a, b))
    # at poses that differ by round-off: the mount forces to 1e-12 of the largest
    assert np.abs(fa).max() > 100.0 and np.abs(fa - fb).max() <= 1e-12 * np.abs(fa).max()


@pytest.mark.parametrize("stem, case", CASES)
def test_settle_newton_and_the_residual_compiled_equal_python(monkeypatch, stem, case):
    model, system = _system(ROOT / "models" / f"{stem}.toml")
    assert forces.compiled_supported(system)
    load = model.case(case)
    s, s_py = _both(monkeypatch, lambda: statics.settle(system, load))
    _same(s, s_py)
    assert s.iterations >= 50  # a real settle: its residual checked 5 times or more on the second MjData
    n, n_py = _both(monkeypatch, lambda: statics.newton_static(system, load))
    _same(n, n_py)
    assert n.iterations > 0 and n.stable is n_py.stable is True
    # off the equilibrium: a residual of the size of the load, the same from both
    off = n.poses + 1e-3
    r, r_py = _both(monkeypatch, lambda: statics.inverse_residual(system, off, load))
    assert r > 10.0 and abs(r - r_py) <= FORCE_ROUND_OFF


def test_newton_load_stepping_compiled_equals_python(monkeypatch):
    """whole_turn_rotation c0 needs the continuation (18 iterations); allowed 10, it fails and
    the load stepping solves it, setting the held load of the callback between increments."""
    model, system = _system(ROOT / "tests" / "data" / "whole_turn_rotation.toml")
    load = model.case("c0")
    n, n_py = _both(monkeypatch, lambda: statics.newton_static(system, load, ptc_max_iter=10))
    assert "by load stepping" in n.message and "by load stepping" in n_py.message
    assert n.load == n_py.load == (tuple(load.force), tuple(load.moment))  # the full load restored
    _same(n, n_py, pose_tol=1e-9)  # 321 iterations over a large turn
    assert n.max_residual < statics.NEWTON_RESIDUAL_TOL
    assert np.linalg.norm(n.poses[0, 3:]) > 1.0  # rad: far from the reference


def test_the_held_load_set_in_place_is_the_python_callbacks():
    model, system = _system(ROOT / "models" / "shangguan2011.toml")
    m = system.model
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    mujoco.mj_integratePos(m, d.qpos, np.tile([1e-3, -2e-3, 1e-3, 1e-2, 2e-2, -1e-2], m.nv // 6), 1.0)
    case = model.case("typical1")
    force, moment = [0.3 * x for x in case.force], [-0.7 * x for x in case.moment]
    out = []
    for ctx in (compiled_mount_forces(system, d, case, damping=False), forces.mount_forces(system, case)):
        with ctx as cb:
            assert cb.force == list(case.force) and cb.moment == list(case.moment)
            cb.force, cb.moment = force, moment
            assert cb.force == force and cb.moment == moment
            mujoco.mj_inverse(m, d)
            out.append(d.qfrc_inverse.copy())
    assert np.abs(out[0]).max() > 100.0
    assert np.abs(out[0] - out[1]).max() <= FORCE_ROUND_OFF
    with compiled_mount_forces(system, d) as cb:
        for bad in ([1.0, 2.0], [1.0, float("nan"), 0.0]):
            with pytest.raises(ValueError, match="force must be 3 finite floats"):
                cb.force = bad


def test_the_compiled_callback_serves_a_second_mjdata_and_refuses_a_third():
    _, system = _system(ROOT / "models" / "shangguan2011.toml")
    m = system.model
    d, probe, third = mujoco.MjData(m), mujoco.MjData(m), mujoco.MjData(m)
    for x in (d, probe, third):
        x.qpos[:] = m.qpos0
        x.qpos[2] += 2e-3
    mujoco.mj_forward(m, third)
    own = third.qfrc_passive.copy()  # MuJoCo's own passive forces (the struts' gravcomp)
    with compiled_mount_forces(system, d, also=probe) as cb:
        mujoco.mj_forward(m, d)
        mujoco.mj_forward(m, probe)
        assert cb.calls == 2
    assert np.abs(d.qfrc_passive).max() > 100.0
    assert np.array_equal(probe.qfrc_passive, d.qfrc_passive)
    with pytest.raises(RuntimeError, match="called 1 times for an MjData it was not installed for"):
        with compiled_mount_forces(system, d, also=probe):
            mujoco.mj_forward(m, probe)
            mujoco.mj_forward(m, third)
    assert np.array_equal(third.qfrc_passive, own)  # it added nothing
    with pytest.raises(ValueError, match="another MjData of the same model"):
        with compiled_mount_forces(system, d, also=d):
            pass


@pytest.mark.mujoco  # in a subprocess (the measured markers see no MuJoCo call here)
def test_numba_is_loaded_for_a_settle_not_for_a_lone_newton_solve():
    """A Newton solve or a residual alone keeps the Python callback (loading numba and the
    compiled callback cost more than its few hundred calls: ``pms modes --crosscheck``, the
    end of ``pms dynamic``); a settle loads the compiled one."""
    code = ("import sys, warnings\nwarnings.simplefilter('ignore')\n"
            "from pms_analytic.model.reader import read_model\nfrom pms_mujoco import statics\n"
            "from pms_mujoco.system import build_system\n"
            "model = read_model(sys.argv[1]); mj = build_system(model); case = model.case('typical1')\n"
            "n = statics.newton_static(mj, case); r = statics.inverse_residual(mj, n.poses, case)\n"
            "print(n.converged, n.iterations, r < statics.NEWTON_RESIDUAL_TOL, 'numba' in sys.modules)\n"
            "s = statics.settle(mj, case)\nprint(s.converged, 'numba' in sys.modules)\n")
    p = subprocess.run([sys.executable, "-c", code, str(ROOT / "models" / "shangguan2011.toml")],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split("\n")[:2] == ["True 6 True False", "True True"], p.stdout + p.stderr
