"""The hydraulic and Maxwell mounts in the model's own MJCF, stepped in MuJoCo's time domain
(pms_mujoco/mjcf.py ``_time_domain_bodies``, pms_mujoco/time_domain.py, the compiled callback's
``_time_domain``; docs/vibration.md section 8, "In MuJoCo's time domain"):

- the Maxwell branch's update is exact for a deflection cubic over the step (against a fine
  numerical integration) and its phi functions join at z = -1;
- without the flag, or for a model without such laws, the MJCF is the one it was;
- at rest the fluid path adds no static force (the K_h(0) = 0 split): the reference pose is
  MuJoCo's equilibrium with the fluid bodies too, and a load case's equilibrium is the one of
  the MJCF without them; displaced statically, each mount is its static curve (the fluid, the
  branches at rest), and a sudden displacement meets the branches' high-frequency stiffness;
- the compiled callback gives the Python one's forces with the fluid bodies (round-off);
- one mount as a rig reads it from the harmonic check's own run (``harmonic_response``): the
  hydraulic mount at 2 Hz, its notch sqrt(k2/m_f), its peak sqrt((k1+k2)/m_f) and 30 Hz, and
  two Maxwell series (k0 given, a rotational direction) at 2 Hz and their corners, are the
  laws' closed forms K*(w) (and the hydraulic mount's blocked force on the ground) within the
  run's error budget (RK4's step and the settling estimate), and halving the step divides the
  error by 16 (fourth order);
- ``pms frf --crosscheck``'s MuJoCo run (pms/checks/frf.py) reproduces the frequency response
  with those laws within tolerances.FRF_REL, while the constant-factor answer is far off there
  (the check sees the laws).
"""

from __future__ import annotations

import math
from decimal import Decimal, getcontext

import numpy as np
import pytest

from pms_analytic.linear.frf import linearise, solve
from pms_analytic.model import tolerances as tol
from pms_analytic.model.dynamic import Hydraulic, Maxwell
from pms_analytic.model.options import Options
from pms_analytic.model.reader import read_model
from pms_analytic.statics.analysis import analyse
from pms_mujoco.mjcf import generate_mjcf
from pms_mujoco.system import build_system
from tests.conftest import ROOT

mujoco = pytest.importorskip("mujoco")

pytestmark = pytest.mark.mujoco

HYDRAULIC = ROOT / "models" / "transverse_3mount_hydraulic.toml"
ROUND_OFF = 1e-13
VERTICAL = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])


def _exact_dashpot(q0: float, c: list[float], s: float, tau: float) -> float:
    """q(s) of tau q' = e - q for e = c0 + c1 t + c2 t^2 + c3 t^3, in 50-digit decimals: the
    particular solution q_p = e - tau e' + tau^2 e'' - tau^3 e''' plus (q0 - q_p(0)) exp(-s/tau)."""
    getcontext().prec = 50
    C = [Decimal(repr(x)) for x in c]
    S, T = Decimal(repr(s)), Decimal(repr(tau))

    def particular(t: Decimal) -> Decimal:
        d = [C[0] + t * (C[1] + t * (C[2] + t * C[3])), C[1] + t * (2 * C[2] + 3 * t * C[3]), 2 * C[2] + 6 * t * C[3],
             6 * C[3]]
        return d[0] - T * d[1] + T * T * d[2] - T * T * T * d[3]

    return float(particular(S) + (Decimal(repr(q0)) - particular(Decimal(0))) * (-S / T).exp())


def test_dashpot_update_is_exact_for_a_cubic_deflection():
    from pms_mujoco.compiled_forces import _dashpot, _phi

    c = [1e-3, -0.4, 30.0, -900.0]  # e(t) = c0 + c1 t + c2 t^2 + c3 t^3

    def e(t):
        return c[0] + t * (c[1] + t * (c[2] + t * c[3]))

    def de(t):
        return c[1] + t * (2 * c[2] + 3 * t * c[3])

    for tau, s in ((0.02, 1e-3), (1e-4, 2e-3), (5.0, 4e-4), (2e-3, 2e-3), (1e-3, 1e-3)):
        want = _exact_dashpot(2e-3, c, s, tau)
        got = _dashpot(2e-3, e(0.0), de(0.0), e(s), de(s), s, tau)
        assert abs(got - want) < 1e-13 * max(abs(want), 1e-3)
    below, above = np.array(_phi(-1.0 + 1e-12)), np.array(_phi(-1.0 - 1e-12))
    assert np.allclose(below, above, rtol=1e-11)


def test_the_mjcf_is_unchanged_without_time_domain_laws():
    plain = read_model(ROOT / "models" / "shangguan2011.toml")
    assert generate_mjcf(plain, time_domain_mounts=True) == generate_mjcf(plain)
    mj = build_system(read_model(HYDRAULIC))
    assert mj.model.nv == 12 and not any(c.fluid or c.branches for c in mj.connections)


@pytest.fixture(scope="module")
def hydraulic_system():
    model = read_model(HYDRAULIC)
    return model, build_system(model, time_domain_mounts=True)


def test_the_fluid_body_is_at_rest_under_the_dead_weight(hydraulic_system):
    from pms_mujoco.forces import mount_forces
    from pms_mujoco.statics import newton_static
    from pms_mujoco.time_domain import at_rest

    model, mj = hydraulic_system
    law = model.mounts[0].frequency_dependent[2]
    assert isinstance(law, Hydraulic)
    (fluid,) = mj.connections[0].fluid
    assert mj.model.nv == 13 and fluid.direction == 2 and fluid.fluid_mass == 25.0
    assert np.allclose(fluid.axis, model.mounts[0].orientation[2])
    m, d = mj.model, mujoco.MjData(mj.model)
    d.qpos[:] = at_rest(mj, m.qpos0)
    assert d.qpos[fluid.qpos_adr] == pytest.approx(0.0, abs=1e-15)  # qpos0 is the fluid at rest already
    with mount_forces(mj, None):
        mujoco.mj_forward(m, d)
        residual = d.qfrc_passive - d.qfrc_bias
    assert np.abs(residual).max() < 1e-8  # the preload's equilibrium: the fluid path adds no static force
    plain = build_system(model)
    a, b = newton_static(mj, "bump_3g"), newton_static(plain, "bump_3g")
    assert a.converged and b.converged
    assert np.abs(a.poses - b.poses).max() < 1e-9


def test_compiled_fluid_forces_are_the_python_ones(hydraulic_system):
    from pms_mujoco.compiled_forces import compiled_mount_forces
    from pms_mujoco.forces import mount_forces
    from pms_mujoco.time_domain import at_rest

    _, mj = hydraulic_system
    m = mj.model
    rng = np.random.default_rng(20)
    (fluid,) = mj.connections[0].fluid
    for _ in range(4):
        q = at_rest(mj, m.qpos0)
        mujoco.mj_integratePos(m, q, rng.normal(size=m.nv) * 2e-3, 1.0)
        v = rng.normal(size=m.nv) * 0.05
        out = []
        for compiled in (False, True):
            d = mujoco.MjData(m)
            d.qpos[:], d.qvel[:] = q, v
            ctx = compiled_mount_forces(mj, d, None, damping=True) if compiled else mount_forces(mj, None, damping=True)
            with ctx:
                mujoco.mj_forward(m, d)
            out.append(d.qfrc_passive.copy())
        assert np.abs(out[1] - out[0]).max() <= ROUND_OFF * np.abs(out[0]).max()
        assert abs(out[0][fluid.dof_adr]) > 0  # the fluid dof is driven


def _engine(check, model, name="engine"):
    """Per row of the check: (relative difference of MuJoCo's mount force magnitude from the
    frequency response's with the laws, the largest phase difference of its components, deg;
    relative difference of the constant-factor answer's magnitude from MuJoCo's), exact
    kinematics, MuJoCo's strut mass, per unit load."""
    from pms.checks.frf import TIME_DOMAIN_KINDS

    system = analyse(model, [], options=Options(kinematics="exact"))
    c = list(system.assembly.names).index(name)
    freqs = [r.frequency_Hz for r in check.rows]
    strut_mass = check.strut_mass or None
    laws = solve(linearise(system, None, strut_mass=strut_mass, frequency_dependent=TIME_DOMAIN_KINDS), freqs, VERTICAL)
    const = solve(linearise(system, None, strut_mass=strut_mass, frequency_dependent=False), freqs, VERTICAL)
    out = []
    for k, r in enumerate(check.rows):
        h = r.mujoco
        got = h.transmitted[c, :3] / h.load[2]
        want, other = laws.transmitted[k, c, :3], const.transmitted[k, c, :3]
        big = np.abs(want).max()
        keep = np.abs(want) > 1e-3 * big
        phase = float(np.degrees(np.abs(np.angle(got[keep] / want[keep]))).max())
        out.append((float(np.abs(np.abs(got) - np.abs(want)).max() / big), phase,
                    float(np.abs(np.abs(other) - np.abs(got)).max() / np.abs(got).max())))
        print(f"{name} at {r.frequency_Hz:.4g} Hz: force magnitude {out[-1][0]:.2e}, phase {phase:.2e} deg; "
              f"constant-factor answer off by {out[-1][2]:.3g}")
    return out


def _agreeing_engine_mount(check, model) -> list[float]:
    """Every row of ``check`` settled and within FRF_REL, the engine mount's force too (phase
    within 0.05 deg); returns each row's distance of the constant-factor answer (``_engine``)."""
    out = []
    for r, (force, phase, constant) in zip(check.rows, _engine(check, model)):
        assert r.mujoco.settled
        assert max(r.differences.values()) <= tol.FRF_REL
        assert force <= tol.FRF_REL
        assert phase < 0.05 and r.phase_deg < 0.1
        out.append(constant)
    return out


def test_crosscheck_reproduces_the_hydraulic_notch_and_peak():
    from pms.checks.frf import frf_crosscheck

    model = read_model(HYDRAULIC)
    law = model.mounts[0].frequency_dependent[2]
    assert isinstance(law, Hydraulic)
    freqs = [law.notch_Hz, law.peak_Hz]
    check = frf_crosscheck(model, Options(), VERTICAL, frequencies=freqs, dynamic=True)
    assert check.time_domain_laws and check.constant_factor  # the table stays constant-factor
    assert check.all_agree
    for constant in _agreeing_engine_mount(check, model):
        assert constant > 5 * tol.FRF_REL  # the hydraulic law matters there (measured 0.25, 2.0): MuJoCo carries it


MAXWELL_MOUNTS = """[mount.maxwell]
direction = "w"
branches = [[80.0, 0.002], [60.0, 0.02]]
k0 = 250.0

"""
MAXWELL_ROTATIONAL = """[mount.maxwell]
direction = "rv"
branches = [[0.3, 0.005]]

"""


def _maxwell_model(tmp_path):
    text = HYDRAULIC.read_text(encoding="utf-8")
    a = text.index("[mount.hydraulic]")
    text = text[:a] + MAXWELL_MOUNTS + text[text.index("[[mount]]", a):]
    a = text.index("[mount.dynamic_stiffness]")
    text = text[:a] + MAXWELL_ROTATIONAL + text[text.index("[[strut]]", a):]
    path = tmp_path / "maxwell.toml"
    path.write_text(text, encoding="utf-8")
    return read_model(path)


def test_crosscheck_steps_maxwell_branches(tmp_path):
    from pms.checks.frf import frf_crosscheck

    model = _maxwell_model(tmp_path)
    check = frf_crosscheck(model, Options(), VERTICAL, frequencies=[4.0, 12.0], dynamic=True)
    assert check.time_domain_laws and not check.constant_factor
    assert check.all_agree
    for constant in _agreeing_engine_mount(check, model):
        assert constant > 5 * tol.FRF_REL  # k0 and the branches matter (measured 0.035, 0.18)


def test_maxwell_states_must_be_advanced(tmp_path):
    from pms_mujoco.compiled_forces import compiled_mount_forces

    mj = build_system(_maxwell_model(tmp_path), time_domain_mounts=True)
    assert [len(c.branches) for c in mj.connections][:2] == [1, 1]
    m, d = mj.model, mujoco.MjData(mj.model)
    with pytest.raises(RuntimeError, match="advance"):
        with compiled_mount_forces(mj, d, None, damping=True):
            for _ in range(3):
                mujoco.mj_step(m, d)
    d = mujoco.MjData(m)
    with compiled_mount_forces(mj, d, None, damping=True) as cb:
        for _ in range(3):
            mujoco.mj_step(m, d)
            cb.advance(d)
    assert math.isfinite(float(d.qpos[0]))


# -- one mount as a rig measures it: MuJoCo's steady state against the law's K*(w) ----------
#
# The harmonic check's own run (harmonic_response, RK4, its default steps) on the whole model,
# read as a rig reads one mount: the mount's deflection amplitude e along the direction (from
# the CG's translation and rotation: dx + theta x r, and theta, into the ground site's LCS;
# exact to first order in the amplitude) and the force it puts on the ground along it (the
# sampled force of the connection in that LCS).  Nothing of pms_analytic's frequency response
# is used: the answers are the laws' closed forms.
#
# Tolerance per frequency: the run's own error budget, RK4_ALLOWANCE x (w h)^4 / 120 (RK4's
# error on a forced response; near a lightly damped mode it is amplified by the mode's quality
# factor: the fluid mode's Q is about 7 here and at the peak the error measured 16 times
# (w h)^4 / 120) plus what its settling estimate says is left of the transient (relative to
# each quantity's largest component, carried to e and to the force).  Measured: 9e-10 to
# 1.6e-7 (hydraulic), 6e-9 to 2.3e-6 (Maxwell, settle-limited below 10 Hz), budgets 1.2e-6 to
# 4.5e-4 (the closest, 26 times the error).  The step order is tested apart (RK4 and the
# branches' exact update: 4th order).

RK4_ALLOWANCE = 50.0
#: the Maxwell runs' load, N and N m at the CG: vertical, with some pitch for the rv direction
#: (the hydraulic runs: VERTICAL alone, which leaves less of a transient: 1e-9 at 2 Hz, not 2e-6)
LOAD = np.array([0.0, 0.0, 1.0, 0.0, 0.2, 0.0])


def _at_mount(mj, h, c, j):
    """(K, drive, budget) of direction j of connection c from the run h (``read_mount``): K =
    force on the ground per unit deflection (complex), drive the force on the powertrain's
    side per unit deflection, budget the relative error allowed (see above)."""
    from pms_mujoco.harmonic import read_mount

    r = read_mount(mj, h, c, j)
    w = 2 * math.pi * h.frequency_Hz
    budget = RK4_ALLOWANCE * (w * h.dt) ** 4 / 120 + h.transient * r.spread
    return r.stiffness, r.drive, float(budget)


def _tangent(mj, c, j):
    """MuJoCo's own curve's slope at the operating deflection (the static curve, SI)."""
    from pms_mujoco.harmonic import operating_tangent

    return operating_tangent(mj, c, j)


def _close(got, want):
    return abs(got / want - 1.0)


def test_hydraulic_mount_in_the_time_domain_is_its_k_star(hydraulic_system):
    """The engine mount's hydraulic law (k1 150, k2 40 N/mm, m_f 25 kg, c_f 0.3, c_r 0.05 N s/mm)
    at 2 Hz, the notch sqrt(k2/m_f), the peak sqrt((k1+k2)/m_f) and 30 Hz: the force on the
    ground per deflection is the blocked transfer (Hydraulic.transfer), and the force on the
    powertrain's side, tangent - k1 k2/(k1+k2) + i w c_r + k1 (1 - y/e) from the fluid body's
    own displacement y, is K*(w) = tangent + K_h(w) (Hydraulic.value)."""
    from pms_mujoco.harmonic import fluid_links, harmonic_response

    model, mj = hydraulic_system
    law = model.mounts[0].frequency_dependent[2]
    assert isinstance(law, Hydraulic)
    kt = _tangent(mj, 0, 2)
    ((c, fl),) = fluid_links(mj)
    assert c == 0 and fl.direction == 2
    drive = {}
    for f in (2.0, law.notch_Hz, law.peak_Hz, 30.0):
        h = harmonic_response(mj, f, VERTICAL)
        assert h.settled and h.fluid.shape == (1,)
        w = 2 * math.pi * f
        K, K_drive, budget = _at_mount(mj, h, 0, 2)
        ground, want = law.transfer(w, kt)[0], law.value(w, kt).stiffness[0]
        print(f"hydraulic at {f:.4g} Hz: |K*| {abs(K_drive) / 1e3:.1f} N/mm, loss angle "
              f"{math.degrees(np.angle(K_drive)):.2f} deg; relative difference {_close(K_drive, want):.2e} "
              f"(powertrain side), {_close(K, ground):.2e} (ground side); budget {budget:.1e}")
        assert budget < 1e-3  # a budget that still tells the law from another one
        assert _close(K, ground) <= budget
        assert _close(K_drive, want) <= budget
        assert abs(want / kt - 1.0) > 100 * budget  # the fluid path matters at every one of them
        drive[f] = abs(K_drive)
    # the notch and the peak, as measured: the dip to the main rubber alone and the rise above it
    assert drive[law.notch_Hz] < 0.9 * drive[2.0] and drive[law.notch_Hz] < kt
    assert drive[law.peak_Hz] > 3 * drive[2.0]


@pytest.fixture(scope="module")
def maxwell_system(tmp_path_factory):
    model = _maxwell_model(tmp_path_factory.mktemp("maxwell"))
    return model, build_system(model, time_domain_mounts=True)


def _maxwell_run(maxwell_system, f, steps_per_period=None):
    """Per Maxwell direction (engine w with k0, transmission rv on the tangent): (K measured
    on the ground side, K*(w) of the law, budget); the static slope at k0 about the operating
    point where the law gives it (as pms frf --crosscheck does)."""
    from pms_mujoco.harmonic import harmonic_response

    model, mj = maxwell_system
    factors = np.ones((len(mj.connections), 6))
    out = []
    for c, j in ((0, 2), (1, 4)):
        law = model.mounts[c].frequency_dependent[j]
        assert isinstance(law, Maxwell)
        kt = _tangent(mj, c, j)
        if law.k0 is not None:
            factors[c, j] = law.k0 / kt
        out.append((c, j, law, kt))
    kw = {} if steps_per_period is None else {"steps_per_period": steps_per_period}
    h = harmonic_response(mj, f, LOAD, slope_factors=factors, **kw)
    assert h.settled
    w = 2 * math.pi * f
    rows = []
    for c, j, law, kt in out:
        K, _, budget = _at_mount(mj, h, c, j)
        rows.append((K, complex(law.value(w, kt).stiffness[0]), budget))
    return h, rows


def test_maxwell_mounts_in_the_time_domain_are_their_k_star(maxwell_system):
    """Two Maxwell series (engine w: k0 250 N/mm, branches 80 N/mm at 2 ms and 60 N/mm at
    20 ms; transmission rv: the static tangent and 0.3 N m/deg at 5 ms), their branch states
    advanced each step: at 2 Hz, the branch corners 8, 32 and 80 Hz, the force per deflection
    is k0 (or the tangent) + sum k_i i w tau_i / (1 + i w tau_i), magnitude and loss angle."""
    for f in (2.0, 8.0, 32.0, 80.0):
        _, rows = _maxwell_run(maxwell_system, f)
        for name, (K, want, budget) in zip(("engine w", "transmission rv"), rows):
            print(f"maxwell {name} at {f:.4g} Hz: |K*| {abs(want):.4g}, loss angle {math.degrees(np.angle(want)):.2f} deg;"
                  f" relative difference {_close(K, want):.2e}, budget {budget:.1e}")
            assert budget < 1e-3
            assert _close(K, want) <= budget
            assert abs(np.angle(want)) > math.radians(2.0)  # the branches' loss angle is there to be seen


def test_the_time_domain_laws_converge_at_fourth_order(maxwell_system, hydraulic_system):
    """Halving the step divides the error by about 16 where the step sets it (the Maxwell
    mounts at 80 Hz, 50 -> 100 steps a period; the hydraulic one at 30 Hz, 100 -> 200): RK4
    and the branches' exact update over a cubic deflection, fourth order both (a branch
    update of second order, e.g. a linear deflection over the step, would give 4)."""
    from pms_mujoco.harmonic import harmonic_response

    coarse, fine = (_maxwell_run(maxwell_system, 80.0, n)[1] for n in (50, 100))
    ratios = [_close(*a[:2]) / _close(*b[:2]) for a, b in zip(coarse, fine)]
    model, mj = hydraulic_system
    law = model.mounts[0].frequency_dependent[2]
    kt, w = _tangent(mj, 0, 2), 2 * math.pi * 30.0
    errors = []
    for n in (100, 200):
        h = harmonic_response(mj, 30.0, VERTICAL, steps_per_period=n)
        assert h.steps_per_period == n
        errors.append(_close(_at_mount(mj, h, 0, 2)[0], law.transfer(w, kt)[0]))
    ratios.append(errors[0] / errors[1])
    print("error ratios on halving the step:", ", ".join(f"{r:.1f}" for r in ratios))
    assert all(r > 10.0 for r in ratios)


def test_at_rest_the_mounts_are_their_static_curves(hydraulic_system, maxwell_system):
    """Displaced statically along w (-6 to +7 mm about the dead weight's pose: across the
    curve's bends), the hydraulic mount with its fluid at rest (y = k1 e / (k1 + k2)) and the
    Maxwell mount with its branches at rest put the static curve's force f(e) on the ground
    (round-off), the fluid body is in equilibrium; a sudden displacement (no time for the
    dashpots) adds sum k_i de to the Maxwell mount, its high-frequency stiffness."""
    from pms_mujoco.compiled_forces import compiled_mount_forces
    from pms_mujoco.forces import deflections
    from pms_mujoco.time_domain import at_rest

    worst = {"static curve": 0.0, "fluid at rest": 0.0, "sudden step": 0.0}
    for (model, mj), kind in ((hydraulic_system, Hydraulic), (maxwell_system, Maxwell)):
        law = model.mounts[0].frequency_dependent[2]
        assert isinstance(law, kind)
        m, d = mj.model, mujoco.MjData(mj.model)
        conn = mj.connections[0]
        d.qpos[:] = m.qpos0
        mujoco.mj_kinematics(m, d)
        S = d.site_xmat[conn.site_b].reshape(3, 3).copy()
        with compiled_mount_forces(mj, d, None, damping=False) as cb:
            for shift_mm in (-6.0, -2.0, 0.0, 3.0, 7.0):
                q = np.array(m.qpos0)
                q[:3] += S[:, 2] * shift_mm * 1e-3  # the powertrain along the mount's w axis
                d.qpos[:] = at_rest(mj, q)
                d.qvel[:] = 0.0
                mujoco.mj_kinematics(m, d)
                cb.rest(d)
                e = deflections(mj, d.qpos)[0]
                f_curve = conn.translational[2].force(float(e[2]))
                F = (S.T @ cb.sample(d)[0, :3])[2]
                worst["static curve"] = max(worst["static curve"], abs(F - f_curve) / abs(f_curve))
                if kind is Hydraulic:
                    qfrc = np.zeros(m.nv)
                    cb.add_forces(d, qfrc)
                    (fluid,) = conn.fluid
                    worst["fluid at rest"] = max(worst["fluid at rest"], abs(qfrc[fluid.dof_adr]) / (law.k1 * abs(e[2])))
                else:
                    step = 1e-4  # m, sudden
                    d.qpos[:3] += S[:, 2] * step
                    mujoco.mj_kinematics(m, d)
                    e1 = deflections(mj, d.qpos)[0][2]
                    glassy = conn.translational[2].force(float(e1)) + sum(k for k, _ in law.branches) * (e1 - e[2])
                    F1 = (S.T @ cb.sample(d)[0, :3])[2]
                    worst["sudden step"] = max(worst["sudden step"], abs(F1 - glassy) / abs(glassy))
    print("at rest, relative:", ", ".join(f"{k} {v:.1e}" for k, v in worst.items()))
    assert max(worst.values()) <= 1e-12  # round-off (measured 3e-14 at worst)
