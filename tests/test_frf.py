"""Known answers for the frequency response (pms_analytic/linear/frf.py, docs/vibration.md), the engine
excitations (pms_analytic/linear/excitation.py), ``pms frf`` as a user runs it, and the MuJoCo
time-domain check (pms_mujoco/harmonic.py).

The closed forms are written out here in SI with the unit conversions spelt out (not taken
from pms_analytic.model.units), from the model files' numbers.

Tolerances:
- CLOSED_FORM = 1e-9 relative: a 6 x 6 (or 12 x 12) complex solve against a closed form;
  round-off gives ~1e-14 in paper kinematics; the exact kinematics' tangent stiffness and
  deflection Jacobians are central differences of step 1e-7 (solver.FD_STEP), measured
  to 5e-12 here.
- STATIC_SOLVE = 1e-6 relative: the 0 Hz response against the central difference of two
  static solves, +-1 N about the operating point: the second-order terms (the moving arms,
  1e-4 of it one-sided) cancel; the third-order ones and the solves' residual (well below
  1e-6 N) are ~1e-8 of it.
- MuJoCo: tolerances.FRF_REL (the tolerance of the check itself).
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from pms_analytic.linear import excitation
from pms_analytic.model import tolerances as tol
from pms_analytic.model import units
from pms_analytic.statics.analysis import analyse
from pms_analytic.linear.frf import STRUCTURAL, VISCOUS_DEFAULT, linearise, solve
from pms_analytic.model.model import LoadCase, connections
from pms_analytic.model.options import Options
from pms_analytic.model.reader import parse_model
from pms_analytic.model.rotations import expmap, logmap
from tests.conftest import PAPER_MODEL, ROOT, run_pms

N_PER_MM = 1.0e3  #: N/m per N/mm (and N s/m per N s/mm)
NM_PER_DEG = 180.0 / math.pi  #: N m/rad per N m/deg
CLOSED_FORM = 1e-9
STATIC_SOLVE = 1e-6


def _l(v) -> str:
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"


def model_text(mounts: list[dict], *, mass: float, inertia, crank=None) -> str:
    """A model with its CG at (1000, 0, 400) mm and linear mounts: each dict has name, pos
    (mm from the CG), kt (N/mm), kr (N m/deg) and optional ct (N s/mm), cr (N m s/deg), eta_t,
    eta_r."""
    cg = np.array([1000.0, 0.0, 400.0])
    out = ["[model]", 'name = "known answer"', "gravity = 9.81", "", "[powertrain]", f"mass = {mass!r}",
           f"cg = {_l(cg)}", f"inertia = {_l(inertia)}"]
    if crank is not None:
        out.append(f"crank_axis = {_l(crank)}")
    for m in mounts:
        out += ["", "[[mount]]", f'name = "{m["name"]}"', f"position = {_l(cg + np.array(m['pos']))}"]
        for d, k in zip("uvw", m["kt"]):
            out.append(f"translational.{d} = {{ linear = {k!r} }}")
        for d, k in zip("uvw", m["kr"]):
            out.append(f"rotational.{d} = {{ linear = {k!r} }}")
        damping = {key: m[src] for key, src in (("translational", "ct"), ("rotational", "cr")) if src in m}
        if damping:
            out.append("damping = { " + ", ".join(f"{k} = {_l(v)}" for k, v in damping.items()) + " }")
        loss = {key: m[src] for key, src in (("translational", "eta_t"), ("rotational", "eta_r")) if src in m}
        if loss:
            out.append("loss_factor = { " + ", ".join(f"{k} = {_l(v)}" for k, v in loss.items()) + " }")
    return "\n".join(out) + "\n"


def rel(a, b) -> float:
    """max |a - b| / max |b|."""
    a, b = np.asarray(a), np.asarray(b)
    return float(np.abs(a - b).max() / np.abs(b).max())


# -- closed forms ------------------------------------------------------------------------------

ONE = dict(name="m", pos=(0, 0, 0), kt=(50.0, 60.0, 200.0), kr=(10.0, 11.0, 12.0), ct=(0.3, 0.4, 0.5),
           cr=(0.01, 0.02, 0.03))


@pytest.mark.parametrize("kinematics", ["paper", "exact"])
def test_one_mount_at_the_cg_is_a_mass_on_a_spring_damper(kinematics):
    """One mount at the CG: every direction on its own. Vertical force: X = F / (k - m w^2 +
    i c w), transmitted (k + i c w) X; roll moment: theta = M / (k_r - I w^2 + i c_r w)."""
    model = parse_model(model_text([ONE], mass=100.0, inertia=[5, 6, 7, 0, 0, 0]))
    lin = linearise(analyse(model, kinematics=kinematics))
    m, k, c = 100.0, 200.0 * N_PER_MM, 0.5 * N_PER_MM
    f = np.array([0.0, 1.0, math.sqrt(k / m) / (2 * math.pi), 3.0 * math.sqrt(k / m) / (2 * math.pi), 40.0])
    w = 2 * math.pi * f
    r = solve(lin, f, [0, 0, 10.0, 0, 0, 0])
    X = 10.0 / (k - m * w ** 2 + 1j * c * w)
    assert rel(r.cg_translation[:, 2], X) < CLOSED_FORM
    assert rel(r.transmitted[:, 0, 2], (k + 1j * c * w) * X) < CLOSED_FORM
    assert np.abs(r.x[:, [0, 1, 3, 4, 5]]).max() < CLOSED_FORM * np.abs(X).max()
    assert abs(np.abs(r.cg_translation[2, 2]) - 10.0 / (c * w[2])) < CLOSED_FORM * 10.0 / (c * w[2])  # at resonance
    kr, cr, Ixx = 10.0 * NM_PER_DEG, 0.01 * NM_PER_DEG, 5.0
    r = solve(lin, f, [0, 0, 0, 2.0, 0, 0])
    th = 2.0 / (kr - Ixx * w ** 2 + 1j * cr * w)
    assert rel(r.cg_rotation[:, 0], th) < CLOSED_FORM
    assert rel(r.transmitted[:, 0, 3], (kr + 1j * cr * w) * th) < CLOSED_FORM
    assert np.abs(r.transmitted[:, 0, :3]).max() < CLOSED_FORM * 2.0


SYM_A, SYM_B = 250.0, 300.0  #: mm


def symmetric(extra: dict) -> list[dict]:
    return [dict(name=f"m{i}", pos=(sx * SYM_A, sy * SYM_B, 0.0), kt=(80.0, 90.0, 150.0), kr=(2.0, 3.0, 4.0), **extra)
            for i, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)])]


@pytest.mark.parametrize("kinematics", ["paper", "exact"])
def test_four_symmetric_mounts_in_the_plane_of_the_cg_decouple(kinematics):
    """Four identical mounts at (+-a, +-b, 0): bounce is 4 k_w, 4 c_w on the mass; roll is
    4 (k_w b^2 + k_ru), 4 (c_w b^2 + c_ru) on I_xx, each mount carrying (k_w + i c_w w) b theta."""
    model = parse_model(model_text(symmetric(dict(ct=(0.2, 0.2, 0.4), cr=(0.01, 0.01, 0.01))), mass=150.0,
                                   inertia=[8, 9, 10, 0, 0, 0]))
    lin = linearise(analyse(model, kinematics=kinematics))
    kw, cw, b = 150.0 * N_PER_MM, 0.4 * N_PER_MM, SYM_B * 1e-3
    kru, cru = 2.0 * NM_PER_DEG, 0.01 * NM_PER_DEG
    f = np.geomspace(0.5, 60.0, 25)
    w = 2 * math.pi * f
    r = solve(lin, f, [0, 0, 100.0, 0, 0, 0])
    Z = 100.0 / (4 * kw - 150.0 * w ** 2 + 4j * cw * w)
    assert rel(r.cg_translation[:, 2], Z) < CLOSED_FORM
    for c in range(4):
        assert rel(r.transmitted[:, c, 2], (kw + 1j * cw * w) * Z) < CLOSED_FORM
    r = solve(lin, f, [0, 0, 0, 50.0, 0, 0])
    th = 50.0 / (4 * (kw * b * b + kru) - 8.0 * w ** 2 + 4j * (cw * b * b + cru) * w)
    assert rel(r.cg_rotation[:, 0], th) < CLOSED_FORM
    for c in range(4):
        assert rel(np.abs(r.transmitted[:, c, 2]), np.abs((kw + 1j * cw * w) * b * th)) < CLOSED_FORM
    assert np.abs(r.cg_translation).max() < CLOSED_FORM * b * np.abs(th).max()  # roll moves no translation


def _with_damping(model, change):
    """The model with every mount (strut mounts too) replaced by change(connection name, mount)."""
    mounts = tuple(change(m.name, m) for m in model.mounts)
    struts = tuple(dataclasses.replace(s, mount1=change(f"{s.name}/mount1", s.mount1),
                                       mount2=change(f"{s.name}/mount2", s.mount2)) for s in model.struts)
    return dataclasses.replace(model, mounts=mounts, struts=struts)


def test_viscous_and_structural_damping_agree_where_c_equals_eta_k_over_w0(paper_model):
    """The paper's model with a loss factor eta on every spring, and with the viscous damping
    c = eta k / w0 (k each curve's slope at its static deflection, read from pms solve's
    static result): the same response at w0, struts included, and not elsewhere."""
    eta, f0 = 0.12, 9.0
    w0 = 2 * math.pi * f0
    static = {m.name: m for m in analyse(paper_model, []).static.mounts}
    conns = {c.name: c for c in connections(paper_model)}

    def viscous(name, mount):
        s = static[name]
        ct = tuple(eta * cv.tangent(x * 1e-3) / w0 for cv, x in zip(conns[name].mount.translational, s.deflection_mm))
        cr = tuple(eta * cv.tangent(x * math.pi / 180) / w0 for cv, x in zip(conns[name].mount.rotational, s.rotation_deg))
        return dataclasses.replace(mount, damping_translational=ct, damping_rotational=cr)

    def structural(name, mount):
        return dataclasses.replace(mount, loss_factor_translational=(eta,) * 3, loss_factor_rotational=(eta,) * 3)

    lin_v = linearise(analyse(_with_damping(paper_model, viscous)))
    lin_s = linearise(analyse(_with_damping(paper_model, structural)))
    assert {k for d in lin_s.damping for k in d.kinds} == {STRUCTURAL}
    load = [30.0, -20.0, 100.0, 5.0, 8.0, -3.0]
    rv, rs = solve(lin_v, [f0, 2 * f0], load), solve(lin_s, [f0, 2 * f0], load)
    assert rel(rs.x[0], rv.x[0]) < CLOSED_FORM
    assert rel(rs.transmitted[0], rv.transmitted[0]) < CLOSED_FORM
    assert rel(rs.transmitted[1], rv.transmitted[1]) > 1e-3  # half the viscous damping's force at 2 w0


def _ground_force(system, r) -> np.ndarray:
    ground = [c for c, conn in enumerate(system.assembly.conns) if conn.body_b < 0]
    return r.transmitted[:, ground, :3].sum(axis=1)


@pytest.mark.parametrize("options", [Options(), Options(kinematics="exact"), Options(strut="simplified")],
                         ids=["paper", "exact", "simplified"])
def test_the_mounts_carry_the_whole_force_at_low_frequency(paper_model, options):
    """Force transmissibility tends to 1: at 0 Hz the forces on the body (the ordinary mounts
    and the strut's mount 2) add up to the applied force (the struts in between); at 1e-3 Hz
    still to 1e-6 (w^2 M against K)."""
    system = analyse(paper_model, [], options=options)
    F = np.array([0.3, -0.5, 1.0]) * 100.0
    r = solve(linearise(system), [0.0, 1e-3, 100.0], np.concatenate([F, np.zeros(3)]))
    total = _ground_force(system, r)
    assert rel(total[0], F) < CLOSED_FORM
    assert rel(total[1], F) < 1e-6
    assert np.linalg.norm(np.abs(total[2])) < 0.05 * np.linalg.norm(F)  # isolated well above the modes


def test_at_zero_frequency_the_response_is_the_static_solve_of_a_small_load(paper_model):
    """X(0) = K_T^-1 F and its transmitted forces against pms solve of load cases +-F (F of
    1 N and 0.03 N m) on top of the operating point, by central difference (the curvature of
    the moving arms cancels): the CG displacement and every mount's reaction change, paper and
    exact kinematics, about the dead weight and about a loaded operating point."""
    F = np.array([0.3, -0.5, 1.0, 0.02, -0.01, 0.03])
    for kinematics, point in (("paper", None), ("exact", None), ("paper", "typical1"), ("exact", "typical1")):
        base = [paper_model.case(point)] if point else []
        f0, m0 = (base[0].force, base[0].moment) if base else (np.zeros(3), np.zeros(3))
        cases = tuple(base) + (LoadCase("plus", f0 + F[:3], m0 + F[3:]), LoadCase("minus", f0 - F[:3], m0 - F[3:]))
        system = analyse(dataclasses.replace(paper_model, load_cases=cases), kinematics=kinematics)
        r = solve(linearise(system, point, dynamic=False), [0.0], F)
        x = 0.5 * (system.solution("plus") - system.solution("minus"))
        if kinematics == "exact":  # rotations: the small rotation about the operating pose, log(R R0^T)
            R0 = expmap(system.solution(point)[3:6])
            x[3:6] = 0.5 * (logmap(expmap(system.solution("plus")[3:6]) @ R0.T)
                            - logmap(expmap(system.solution("minus")[3:6]) @ R0.T))
        assert rel(r.x[0, :6].real, x[:6]) < STATIC_SOLVE, (kinematics, point)
        for c, name in enumerate(system.assembly.names):
            dF = -0.5 * (np.array(system.case("plus").mount(name).force_N) - np.array(system.case("minus").mount(name).force_N))
            assert np.abs(r.transmitted[0, c, :3].real - dF).max() < STATIC_SOLVE * np.abs(r.transmitted[0, :, :3]).max()


def test_the_default_damping_is_the_mjcfs(paper_model):
    """Where the model gives no damping, the frequency response uses the MJCF's values."""
    from pms_mujoco.system import build_system

    lin = linearise(analyse(paper_model))
    mj = build_system(paper_model, strut="generic")
    assert [d.name for d in lin.damping] == [c.name for c in mj.connections]
    for d, c in zip(lin.damping, mj.connections):
        assert d.kinds == (VISCOUS_DEFAULT, VISCOUS_DEFAULT)
        assert np.array_equal(d.viscous, np.array(c.damping))


# -- excitation -------------------------------------------------------------------------------

def test_inline_four_second_order_force_from_the_crank_kinematics():
    """The exact piston motion x = r cos t + sqrt(l^2 - r^2 sin^2 t) of four cylinders at 0,
    180, 180, 0 deg, differentiated spectrally: the first order cancels, the second order is
    4 m r w^2 lambda (1 + lambda^2 / 4 + 15 lambda^4 / 128 ...), along +axis at TDC."""
    m, r, l, rpm = 0.45, 0.040, 0.1333, 3000.0
    lam, w = r / l, 2 * math.pi * rpm / 60
    n = 4096
    th = 2 * math.pi * np.arange(n) / n
    k = np.fft.fftfreq(n, 1.0 / n)
    force = np.zeros(n)
    for phase in (0.0, math.pi, math.pi, 0.0):
        x = r * np.cos(th + phase) + np.sqrt(l * l - (r * np.sin(th + phase)) ** 2)
        acc = np.fft.ifft(-(k ** 2) * np.fft.fft(x)).real * w * w  # d2x/dt2 = w^2 d2x/dtheta2
        force -= m * acc  # the block carries minus the force that accelerates the pistons
    spectrum = np.fft.fft(force) / (n / 2)
    F2 = excitation.inline4_second_order(m, r, l, rpm)
    assert abs(spectrum[1]) < 1e-9 * F2  # first order: cancelled
    assert abs(spectrum[2].imag) < 1e-9 * F2 and spectrum[2].real > 0  # cos 2 theta, + along the axis at TDC
    assert abs(spectrum[2].real / F2 - (1 + lam ** 2 / 4)) < 2 * 15 * lam ** 4 / 128
    assert units.order_frequency(rpm, 2) == pytest.approx(100.0, rel=1e-15)
    assert excitation.torque_pulse(-200.0, 0.3) == pytest.approx(60.0)
    with pytest.raises(ValueError):
        excitation.inline4_second_order(m, 0.2, 0.1, rpm)


def test_the_excitation_constructors_from_python():
    """The constructors a script calls: a band of engine speeds at an order gives f = K rpm /
    60; a force or moment is a unit direction times its magnitude at every frequency; the
    inline four is order 2 along its cylinder axis, its inputs recorded as given; the torque
    pulse is the reaction about the crank axis; what they cannot take is a ValueError."""
    rpm = np.array([1200.0, 3000.0, 6000.0])
    at = excitation.band(rpm=rpm, order=2.0, engine=True)
    assert np.array_equal(at.frequencies_Hz, 2.0 * rpm / 60.0) and at.order == 2.0
    f = excitation.force_excitation((0.0, 3.0, 4.0), excitation.band([5.0, 10.0]))
    assert np.allclose(f.direction, [0, 0.6, 0.8, 0, 0, 0]) and np.array_equal(f.amplitude, [5.0, 5.0])
    assert np.allclose(f.load, [[0, 3, 4, 0, 0, 0]] * 2) and f.rpm is None and f.unit == "N"
    i4 = excitation.inline4_excitation(0.45, 40.0, 133.3, at, (0.0, 0.0, 2.0))
    assert np.allclose(i4.direction, [0, 0, 1, 0, 0, 0])
    assert np.allclose(i4.amplitude, excitation.inline4_second_order(0.45, 0.040, 0.1333, rpm), rtol=1e-15)
    assert i4.parameters["crank_radius_mm"] == 40.0 and i4.parameters["rod_length_mm"] == 133.3
    tp = excitation.torque_pulse_excitation(-200.0, 0.3, (0.0, 1.0, 0.0), at)
    assert np.allclose(tp.load, [[0, 0, 0, 0, -60.0, 0]] * 3) and tp.unit == "N m"
    for bad in (lambda: excitation.band(rpm=rpm),  # no order
                lambda: excitation.band(rpm=[0.0, 1000.0], order=2.0, engine=True),  # a speed of 0
                lambda: excitation.band([2e6]),  # beyond MAX_FREQUENCY_HZ
                lambda: excitation.force_excitation((0.0, 0.0, 0.0), at),
                lambda: excitation.inline4_excitation(0.45, 40.0, 133.3, excitation.band(rpm=rpm, order=3.0)),
                lambda: excitation.inline4_excitation(0.45, 140.0, 133.3, at),  # r > l
                lambda: excitation.torque_pulse_excitation(100.0, -1.0, (0.0, 1.0, 0.0), at)):
        with pytest.raises(ValueError):
            bad()


# -- the command line -------------------------------------------------------------------------

def _pms(*args, cwd):
    """``pms ARGS`` in ``cwd`` (in the test process: ``run_pms`` of tests/conftest.py)."""
    return run_pms(*args, cwd=cwd)


def test_pms_frf_as_a_user_runs_it(tmp_path):
    out, png = tmp_path / "frf.json", tmp_path / "t.png"
    p = _pms("frf", PAPER_MODEL, "--force", 0, 0, 100, "--frequencies", "0:40:0.5", "--format", "json",
             "-o", out, "--plot", png, cwd=tmp_path)
    assert p.returncode == 0 and p.stderr == "" and p.stdout == ""
    d = json.loads(out.read_text())
    nf = 81
    assert d["operating_point"] == "static" and d["frequencies_Hz"][-1] == 40.0 and len(d["frequencies_Hz"]) == nf
    assert d["excitation"]["kind"] == "force" and d["damping"]["kind"] == "viscous"
    assert np.array(d["cg"]["translation_mm"]).shape == (nf, 3) and np.array(d["cg"]["rotation_deg"]).shape == (nf, 3)
    assert np.array(d["cg"]["translation_phase_deg"]).shape == (nf, 3)
    assert [m["name"] for m in d["mounts"]] == ["engine", "transmission", "torque_strut/mount1", "torque_strut/mount2"]
    F = np.array([m["force_N"] for m in d["mounts"]])  # (nc, nf, 3)
    phase = np.radians(np.array([m["force_phase_deg"] for m in d["mounts"]]))
    assert F.shape == (4, nf, 3)
    ground = (F * np.cos(phase))[[0, 1, 3], 0].sum(axis=0)  # at 0 Hz: signed (phase 0 or 180), they add to the load
    assert abs(ground[2] - 100.0) < 1e-6 and len(d["mode_frequencies_Hz"]) == 6
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    p = _pms("frf", PAPER_MODEL, "--inline4", 0.45, 40, 140, "--rpm", "1000:6000:500", "--format", "csv", cwd=tmp_path)
    assert p.returncode == 0 and "Traceback" not in p.stderr
    rows = p.stdout.splitlines()
    assert rows[0].startswith("frequency_Hz,rpm,excitation_N,cg_x_mm,cg_x_phase_deg") and len(rows) == 12
    first = rows[1].split(",")
    assert float(first[0]) == pytest.approx(2 * 1000 / 60) and float(first[1]) == 1000.0
    assert float(first[2]) == pytest.approx(excitation.inline4_second_order(0.45, 0.040, 0.140, 1000.0))
    p = _pms("frf", PAPER_MODEL, "--torque-pulse", 150, 0.3, "--rpm", "800:6000:100", cwd=tmp_path)
    assert p.returncode == 2 and p.stdout == "" and len(p.stderr.strip().splitlines()) == 1
    assert p.stderr.startswith("error: ") and "--order" in p.stderr and "Traceback" not in p.stderr


BAD = [
    (["--force", "0", "0", "1", "--frequencies", "10:5:1"], "STOP >= START"),
    (["--force", "0", "0", "1", "--frequencies", "1,x"], "not a number"),
    (["--force", "0", "0", "1", "--frequencies", "-3"], ">= 0"),
    (["--force", "0", "0", "0", "--frequencies", "10"], "zero vector"),
    (["--force", "0", "0", "1", "--moment", "1", "0", "0", "--frequencies", "10"], "not allowed with"),
    (["--frequencies", "10"], "one of the arguments"),
    (["--force", "0", "0", "1"], "one of the arguments"),
    (["--force", "0", "0", "1", "--frequencies", "10", "--case", "nope"], "no load case 'nope'"),
    (["--force", "0", "0", "1", "--frequencies", "10", "--cylinder-axis", "0", "0", "1"], "--cylinder-axis"),
    (["--inline4", "0.4", "50", "40", "--rpm", "1000"], "crank radius < rod length"),
    (["--inline4", "0.4", "40", "140", "--rpm", "1000", "--order", "1"], "order 2"),
]


@pytest.mark.parametrize("args, message", BAD, ids=[m for _, m in BAD])
def test_pms_frf_bad_input_is_one_line_and_exit_2(args, message, capsys):
    from pms.cli.main import main

    assert main(["frf", str(PAPER_MODEL), *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1 and message in err


def test_pms_frf_refuses_what_it_cannot_compute(tmp_path, capsys):
    from pms.cli.main import main

    no_inertia = tmp_path / "m.toml"
    no_inertia.write_text(PAPER_MODEL.read_text().replace("inertia = [", "# inertia = [").replace(
        "inertia_assumed = true", ""))
    assert main(["frf", str(no_inertia), "--force", "0", "0", "1", "--frequencies", "10"]) == 2
    assert "powertrain.inertia" in capsys.readouterr().err
    no_crank = tmp_path / "c.toml"
    no_crank.write_text(PAPER_MODEL.read_text().replace("crank_axis = [0, 1, 0]", ""))
    assert main(["frf", str(no_crank), "--torque-pulse", "100", "0.3", "--rpm", "1000", "--order", "2"]) == 2
    assert "crank_axis" in capsys.readouterr().err
    assert main(["frf", str(PAPER_MODEL), "--force", "0", "0", "1", "--frequencies", "10", "-o", str(PAPER_MODEL)]) == 2
    capsys.readouterr()


def test_pms_frf_says_which_damping_it_uses(tmp_path, capsys):
    from pms.cli.main import main

    path = tmp_path / "m.toml"
    path.write_text(model_text(symmetric(dict(eta_t=(0.1, 0.1, 0.2))), mass=150.0, inertia=[8, 9, 10, 0, 0, 0]))
    assert main(["frf", str(path), "--force", "0", "0", "1", "--frequencies", "1:3:1"]) == 0
    text = capsys.readouterr().out
    assert "Damping (mixed):" in text
    assert "translational structural (loss factor) 0.1, 0.1, 0.2; rotational viscous (default)" in text


# -- MuJoCo -----------------------------------------------------------------------------------

THREE = [dict(name="right", pos=(50.0, 320.0, 120.0), kt=(120.0, 90.0, 260.0), kr=(0.8, 0.8, 0.6),
              ct=(0.9, 0.8, 1.4), cr=(0.01, 0.01, 0.01)),
         dict(name="left", pos=(-20.0, -300.0, 100.0), kt=(100.0, 110.0, 220.0), kr=(0.5, 0.5, 0.5),
              eta_t=(0.25, 0.25, 0.25), eta_r=(0.2, 0.2, 0.2)),
         dict(name="rear", pos=(-240.0, 20.0, -70.0), kt=(180.0, 60.0, 90.0), kr=(0.0, 0.0, 0.0),
              ct=(1.2, 0.6, 0.8))]


def test_mujoco_forced_harmonically_agrees_with_the_frequency_response():
    """Three mounts at different heights (every mode coupled), viscous damping on two and a
    loss factor on the third (MuJoCo: eta k / w at each frequency), a force with a moment:
    MuJoCo's steady amplitudes below, near and above the modes within FRF_REL of the frequency
    response, the run settled, the phases within 0.1 deg."""
    from pms.checks.frf import frf_crosscheck

    model = parse_model(model_text(THREE, mass=120.0, inertia=[6.0, 4.5, 5.5, 0.3, -0.2, 0.1]))
    check = frf_crosscheck(model, Options(), np.array([0.3, 0.2, 1.0, 0.02, 0.0, -0.03]))
    assert check.structural and [r.role.split()[0] for r in check.rows] == ["below", "near", "above"]
    for r in check.rows:
        assert r.mujoco.settled and r.mujoco.transient < 1e-4
        assert r.worst[1] <= tol.FRF_REL, (r.frequency_Hz, r.worst)
        assert r.phase_deg < 0.1
        assert r.mujoco.steps_per_period >= 50
    assert check.all_agree


USER_MODEL = ROOT / "tests" / "data" / "transverse_i4_user.toml"


def test_pms_frf_crosscheck_checks_the_band_asked_for(tmp_path):
    """As the user ran it: an inline four's second order over 700-6500 rpm (23-217 Hz) on a
    transverse four with a strut of 0.16 kg, loss factors and dynamic factors.  MuJoCo is
    forced at the band's lowest and highest frequencies and one between (no resonance inside:
    the band's middle), all within FRF_REL, with the dynamic factor as printed; the output
    says beside the tables which configuration was checked; stderr says what runs."""
    out = tmp_path / "frf.json"
    p = _pms("frf", USER_MODEL, "--inline4", 0.5, 43, 140, "--rpm", "700:6500:50", "--strut-mass", 0.16,
             "--crosscheck", "--format", "json", "-o", out, cwd=tmp_path)
    assert p.returncode == 0 and "Traceback" not in p.stderr, p.stderr
    d = json.loads(out.read_text())
    band = d["frequencies_Hz"]
    c = d["crosscheck"]
    checked = [r["frequency_Hz"] for r in c["frequencies"]]
    assert checked[0] == min(band) and checked[-1] == max(band) and len(checked) == 3
    assert min(band) < checked[1] < max(band) and checked[1] in band
    assert [r["role"] for r in c["frequencies"]] == ["lowest of the band", "middle of the band (no peak inside)",
                                                     "highest of the band"]
    assert c["dynamic_factor_applied"] is True and d["dynamic_factor_applied"] is True
    assert c["strut_mass_kg"] == 0.16 and c["printed_kinematics"] == "paper" and c["all_agree"] is True
    for r in c["frequencies"]:
        assert r["agree"] and r["mujoco"]["settled"] and r["worst"]["relative"] <= tol.FRF_REL
        assert r["printed_vs_checked_relative"] > 0  # paper kinematics and massless struts printed
    lines = p.stderr.splitlines()
    assert len(lines) >= 6 and lines[0].startswith("pms frf --crosscheck: MuJoCo at 23.33")
    assert sum("settled after" in line for line in lines) == 3
    p = _pms("frf", USER_MODEL, "--inline4", 0.5, 43, 140, "--rpm", "700:6500:50", "--strut-mass", 0.16,
             "--no-dynamic", "--kinematics", "exact", "--crosscheck", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    said = [line for line in p.stdout.splitlines() if line.startswith("MuJoCo check (at the end)")]
    assert len(said) == 1 and "at 23.33, " in said[0] and ", 216.7 Hz of the band asked for; exact kinematics, no " \
        "dynamic factor, struts of MuJoCo's mass 0.16 kg on both sides" in said[0]


def test_the_band_check_takes_the_peak_inside_the_band(paper_model):
    """A band around the modes: the middle frequency checked is the band's largest peak of the
    CG response per unit load (a local maximum), not an end."""
    from pms.checks.frf import band_frequencies
    from pms_analytic.linear.frf_run import run_frf
    from types import SimpleNamespace

    system = analyse(paper_model, [], options=Options())
    f = np.arange(2.0, 30.01, 0.25)
    exc = SimpleNamespace(amplitude=np.ones(f.size), direction=np.array([0, 0, 1.0, 0, 0, 0]), frequencies_Hz=f,
                          load=np.outer(np.ones(f.size), [0, 0, 1.0, 0, 0, 0]))
    run = run_frf(system, None, exc)
    chosen = band_frequencies(run)
    assert [r for _, r in chosen] == ["lowest of the band", "the band's largest peak", "highest of the band"]
    r = run.response
    size = np.linalg.norm(np.abs(np.concatenate([r.cg_translation / 1e-3, r.cg_rotation * (180 / math.pi)], axis=1)), axis=1)
    k = int(np.argmax(size))
    assert 0 < k < f.size - 1 and chosen[1][0] == f[k] and min(run.modes_Hz) <= f[k] <= max(run.modes_Hz)
