"""The compiled mount-force callback (pms_mujoco/compiled_forces.py) is the Python one
(pms_mujoco/forces.py MountForces, with the staged harmonic load of pms_mujoco/harmonic.py):
MuJoCo's qfrc_passive to round-off over random poses, velocities, loads and times of the
example models (five-range, linear, tabulated and pchip laws; struts; slope-scaled laws), its
samples equal to the Python ones, and a harmonic run with it equal to one with the Python
callback."""

from __future__ import annotations

import math
import zlib
from contextlib import contextmanager

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from pms_analytic.model.reader import read_model
from pms_mujoco import harmonic
from pms_mujoco.compiled_forces import compiled_mount_forces, supported
from pms_analytic.model.curves import ScaledLaw
from pms_mujoco.forces import deflections, mount_forces, scaled_slopes, spring_law
from pms_mujoco.system import build_system
from tests.conftest import ROOT

MODELS = ["shangguan2011", "longitudinal_4mount", "transverse_3mount_inclined", "transverse_3mount_measured"]
ROUND_OFF = 1e-13  #: relative to the largest |qfrc_passive| component


def _systems():
    for stem in MODELS:
        yield stem, build_system(read_model(ROOT / "models" / f"{stem}.toml"))
    user = read_model(ROOT / "tests" / "data" / "transverse_i4_user.toml")
    mj = build_system(user, strut_mass=0.16)
    yield "user", mj
    factors = np.random.default_rng(7).uniform(0.8, 1.6, (len(mj.connections), 6))
    yield "user, slopes scaled", scaled_slopes(mj, mj.model.qpos0, factors)


SYSTEMS = dict(_systems())


@contextmanager
def _python(system, load, harmonic_load):
    with mount_forces(system, load, damping=True) as cb:
        mujoco.set_mjcb_passive(harmonic._staged(cb, *harmonic_load, *[list(x) for x in load]))
        yield cb


def _random_state(rng, m):
    q = np.array(m.qpos0)
    dq = rng.normal(size=m.nv) * np.tile([2e-3, 2e-3, 2e-3, 2e-2, 2e-2, 2e-2], m.nv // 6)
    mujoco.mj_integratePos(m, q, dq, 1.0)
    return q, rng.normal(size=m.nv) * np.tile([0.05, 0.05, 0.05, 0.5, 0.5, 0.5], m.nv // 6)


@pytest.mark.parametrize("name", list(SYSTEMS))
def test_compiled_callback_gives_the_python_callbacks_forces(name):
    system = SYSTEMS[name]
    m = system.model
    assert supported(system)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    worst = 0.0
    for _ in range(25):
        q, v = _random_state(rng, m)
        load = (rng.normal(size=3) * 2000.0, rng.normal(size=3) * 300.0)
        F = (rng.normal(size=6) + 1j * rng.normal(size=6)) * 50.0
        staged = (F, 2 * math.pi * rng.uniform(1, 300), rng.uniform(0.05, 0.5))
        t = float(rng.uniform(0, 0.6))
        out = []
        for compiled in (False, True):
            d.qpos[:], d.qvel[:], d.time = q, v, t
            ctx = (compiled_mount_forces(system, d, load, damping=True, harmonic=staged) if compiled
                   else _python(system, load, staged))
            with ctx as cb:
                mujoco.mj_forward(m, d)
                if compiled:
                    assert cb.calls == 1
            out.append(d.qfrc_passive.copy())
        scale = np.abs(out[0]).max()
        assert scale > 1.0
        worst = max(worst, float(np.abs(out[1] - out[0]).max() / scale))
        # the sample: each connection's force and moment on B, damping included
        with compiled_mount_forces(system, d, load, damping=True) as cb:
            got = cb.sample(d)
        with mount_forces(system, load, damping=True) as py:
            xpos, xmat = d.site_xpos.tolist(), d.site_xmat.tolist()
            for c, conn in enumerate(system.connections):
                pa, pb, sb = xpos[conn.site_a], xpos[conn.site_b], xmat[conn.site_b]
                _, _, Fs, Ms = spring_law(xmat[conn.site_a], sb, pa, pb, (*conn.translational, *conn.rotational),
                                          conn.preload, True)
                Fs, Ms = py.add_damping(m, d, conn.site_a, conn.site_b, conn.mj_body_b, pa, pb, sb, conn.damping,
                                         Fs, Ms)
                want = np.array([*Fs, *Ms])
                assert np.abs(got[c] - want).max() <= ROUND_OFF * max(np.abs(want).max(), 1.0)
    assert worst <= ROUND_OFF, (name, worst)


def test_scaled_slope_keeps_the_force_and_scales_the_tangent():
    system = SYSTEMS["user"]
    scaled = SYSTEMS["user, slopes scaled"]
    law = scaled.connections[0].translational[2]
    assert isinstance(law, ScaledLaw) and law.slope_factor is not None
    base, x0 = law.base, float(deflections(system, system.model.qpos0)[0, 2])
    assert law.force(x0) == base.force(x0)
    h = 1e-7
    slope = (law.force(x0 + h) - law.force(x0 - h)) / (2 * h)
    assert slope == pytest.approx(law.slope_factor * base.tangent(x0), rel=1e-6)
    assert system.connections[0].translational[2] is base


def test_a_call_for_another_mjdata_adds_nothing_and_raises():
    system = SYSTEMS["shangguan2011"]
    m = system.model
    d, other = mujoco.MjData(m), mujoco.MjData(m)
    with pytest.raises(RuntimeError, match="not installed for"):
        with compiled_mount_forces(system, d):
            mujoco.mj_forward(m, other)
    assert mujoco.get_mjcb_passive() is None


def test_harmonic_run_compiled_equals_python():
    """One frequency of the user's model (struts, loss factors, slope factors): the run with
    the compiled callback is the run with the Python one (same steps, amplitudes to 1e-9)."""
    system = SYSTEMS["user"]
    factors = np.full((len(system.connections), 6), 1.3)
    eta = np.full((len(system.connections), 6), np.nan)
    eta[0, :3] = 0.12
    runs = [harmonic.harmonic_response(system, 40.0, np.array([0, 0, 30.0, 0, 2.0, 0]), loss_factor=eta,
                                       slope_factors=factors, callback=cb) for cb in ("compiled", "python")]
    a, b = runs
    assert a.settled and b.settled and a.steps == b.steps and a.dt == b.dt
    ref = np.concatenate([b.cg_translation, b.cg_rotation, b.transmitted.reshape(-1)])
    got = np.concatenate([a.cg_translation, a.cg_rotation, a.transmitted.reshape(-1)])
    diffs = harmonic.relative_differences(ref, got, b.names)
    assert max(diffs.values()) <= 1e-9, diffs
