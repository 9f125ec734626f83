"""Frequency-dependent mount stiffness (pms_analytic/model/dynamic.py, docs/vibration.md section 8):
the laws against their closed forms, the reader's checks and the writer's round trip, and the
frequency response with them (pms_analytic/linear/frf.py) against the one-degree-of-freedom
answer of a symmetric four-mount system.

The closed forms are written out here in SI with the unit conversions spelt out.

Tolerances:
- LAW = 1e-12 relative: a closed form evaluated two ways (round-off).
- CLOSED_FORM = 1e-9 relative: a 6 x 6 complex solve against a closed form (as tests/test_frf.py;
  the exact kinematics' Jacobians are central differences, measured to ~1e-11 there).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pms_analytic.linear.frf import extrapolated, linearise, solve
from pms_analytic.model.dynamic import DynamicTable, Hydraulic, Maxwell, TableCurve
from pms_analytic.model.model import ModelError
from pms_analytic.model.reader import parse_model, read_model
from pms_analytic.model.writer import model_toml
from pms_analytic.statics.analysis import analyse
from tests.conftest import ROOT, run_pms

N_PER_MM = 1.0e3
LAW = 1e-12
CLOSED_FORM = 1e-9
EXAMPLE = ROOT / "models" / "transverse_3mount_hydraulic.toml"

K1, K2, MF, CF, CR = 150.0, 40.0, 25.0, 0.3, 0.05  #: N/mm, N/mm, kg, N s/mm, N s/mm


def hydraulic(cf: float = CF, cr: float = CR) -> Hydraulic:
    return Hydraulic(K1 * N_PER_MM, K2 * N_PER_MM, MF, cf * N_PER_MM, cr * N_PER_MM)


# -- the laws ------------------------------------------------------------------------------------

def test_hydraulic_element_is_zero_at_0_hz_and_the_blocked_track_above():
    h = hydraulic()
    k1, k2 = K1 * N_PER_MM, K2 * N_PER_MM
    assert abs(h.element(np.array([0.0]))[0]) < LAW * k1
    w = np.array([1e5, 1e6])  # far above the peak: the track's fluid cannot move
    limit = k1 * k1 / (k1 + k2) + 1j * w * CR * N_PER_MM
    assert np.abs(h.element(w) - limit).max() / np.abs(limit).max() < 1e-5  # O((k1 + k2) / (m_f w^2))
    assert h.value(np.array([0.0]), tangent=220e3).stiffness[0] == pytest.approx(220e3, rel=LAW)


def test_hydraulic_undamped_notch_and_peak():
    """Undamped, the fluid path k1 D / (D + k1) is zero where D = 0 (w^2 = k2 / m_f) and infinite where D = -k1
    (w^2 = (k1 + k2) / m_f): |K_h + k1 k2 / (k1 + k2)| has its minimum and maximum there."""
    h = hydraulic(cf=0.0, cr=0.0)
    k1, k2 = K1 * N_PER_MM, K2 * N_PER_MM
    notch, peak = math.sqrt(k2 / MF), math.sqrt((k1 + k2) / MF)
    assert h.notch_Hz == pytest.approx(notch / (2 * math.pi), rel=LAW)
    assert h.peak_Hz == pytest.approx(peak / (2 * math.pi), rel=LAW)
    w = np.linspace(0.2 * notch, 2.0 * peak, 400001)
    path = np.abs(h.element(w) + k1 * k2 / (k1 + k2))
    step = w[1] - w[0]
    assert abs(w[np.argmin(path)] - notch) <= step
    assert abs(w[np.argmax(path)] - peak) <= step
    assert path.min() < 1e-3 * k2


def test_hydraulic_force_on_the_body_lacks_the_fluid_inertia_force():
    """Ground side k1 (k2 + i w c_f) / (D + k1) = powertrain side k1 D / (D + k1) + m_f w^2 k1 / (D + k1)
    (the fluid body's equation of motion); both are the static tangent at 0 Hz."""
    h = hydraulic()
    k1, k2, cf = K1 * N_PER_MM, K2 * N_PER_MM, CF * N_PER_MM
    w = np.array([0.0, 10.0, 40.0, 87.0, 300.0])
    D = k2 + 1j * w * cf - w * w * MF
    y = k1 / (D + k1)  # the fluid body's motion per unit deflection
    diff = h.value(w, 2e5).stiffness - h.transfer(w, 2e5)
    assert np.abs(diff + MF * w * w * y).max() < LAW * k1  # value - transfer = -(-m_f w^2 y)
    assert h.transfer(np.array([0.0]), 2e5)[0] == pytest.approx(2e5, rel=LAW)


def test_hydraulic_closed_form_at_any_frequency():
    h = hydraulic()
    k1, k2, cf, cr = K1 * N_PER_MM, K2 * N_PER_MM, CF * N_PER_MM, CR * N_PER_MM
    for w in (3.0, 40.0, 87.0, 500.0):
        D = k2 + 1j * w * cf - w * w * MF
        want = 1.0 / (1.0 / k1 + 1.0 / D) - k1 * k2 / (k1 + k2) + 1j * w * cr
        assert abs(h.element(np.array([w]))[0] - want) < LAW * abs(want) + 1e-9


def test_maxwell_series_limits():
    law = Maxwell(((50e3, 0.01), (20e3, 0.001)), None)
    w = np.array([0.0, 1e7])
    k = law.value(w, tangent=100e3).stiffness
    assert k[0] == pytest.approx(100e3, rel=LAW)
    assert k[1].real == pytest.approx(170e3, rel=1e-6)
    w1 = np.array([1.0 / 0.01])  # w tau = 1: each branch k/2 (1 + i)
    one = Maxwell(((50e3, 0.01),), 7e3).value(w1).stiffness[0]
    assert one == pytest.approx(7e3 + 25e3 + 25e3j, rel=LAW)


def test_table_interpolates_in_log_frequency_and_flags_outside_the_band():
    f = np.array([5.0, 20.0, 80.0])
    k = np.array([100e3, 150e3, 200e3])  # linear in log f: pchip reproduces it
    d = np.radians([5.0, 7.0, 9.0])
    t = DynamicTable((TableCurve(f, k, d),))
    fq = np.array([10.0, 40.0, 2.0, 100.0])
    v = t.value(2 * math.pi * fq)
    want_k = 100e3 + 50e3 * np.log(np.clip(fq, 5, 80) / 5.0) / math.log(4.0)
    want_d = np.radians(5.0 + 2.0 * np.log(np.clip(fq, 5, 80) / 5.0) / math.log(4.0))
    assert np.abs(v.stiffness.real - want_k).max() < 1e-9 * want_k.max()
    assert np.abs(v.stiffness.imag - want_k * np.tan(want_d)).max() < 1e-9 * want_k.max()
    assert v.extrapolated.tolist() == [False, False, True, True]


def test_table_between_two_amplitudes_interpolates_linearly_in_amplitude():
    f = np.array([5.0, 50.0])
    small = TableCurve(f, np.array([100e3, 120e3]), np.radians([5.0, 6.0]), 1e-4)
    large = TableCurve(f, np.array([80e3, 90e3]), np.radians([9.0, 10.0]), 1e-3)
    t = DynamicTable((small, large), amplitude=3.25e-4)  # a quarter of the way
    ks, kd, _ = t.storage_and_loss(np.array([5.0, 50.0]))
    assert ks.tolist() == pytest.approx([95e3, 112.5e3], rel=LAW)
    assert np.degrees(kd).tolist() == pytest.approx([6.0, 7.0], rel=LAW)


# -- the reader ----------------------------------------------------------------------------------

BASE = """
[model]
name = "one mount"
[powertrain]
mass = 100.0
cg = [0, 0, 0]
inertia = [5, 6, 7, 0, 0, 0]
[[mount]]
name = "m"
position = [0, 0, 0]
translational.u = { linear = 50 }
translational.v = { linear = 60 }
translational.w = { linear = 200 }
rotational.u = { linear = 1 }
rotational.v = { linear = 1 }
rotational.w = { linear = 1 }
"""

TABLE_CSV = """# a rig's table
frequency_Hz,stiffness,loss_angle_deg
5,210,6
20,240,8
100,280,10
"""


def _model(tmp_path, extra: str, csv: str | None = TABLE_CSV):
    if csv is not None:
        (tmp_path / "dyn.csv").write_text(csv)
    path = tmp_path / "m.toml"
    path.write_text(BASE + extra)
    return read_model(path)


def test_the_example_model_reads_and_round_trips(tmp_path):
    model = read_model(EXAMPLE)
    engine = {m.name: m for m in model.mounts}["engine"]
    trans = {m.name: m for m in model.mounts}["transmission"]
    assert isinstance(engine.frequency_dependent[2], Hydraulic)
    assert engine.frequency_dependent[2].k1 == pytest.approx(150.0 * N_PER_MM)
    table = trans.frequency_dependent[2]
    assert isinstance(table, DynamicTable) and len(table.curves) == 2 and table.amplitude == pytest.approx(1e-4)
    again = parse_model(model_toml(model), str(tmp_path / "again.toml"))
    w = 2 * math.pi * np.geomspace(1.0, 300.0, 40)
    for a, b in zip(model.mounts, again.mounts):
        for la, lb in zip(a.frequency_dependent, b.frequency_dependent):
            assert (la is None) == (lb is None)
            if la is not None:
                va, vb = la.value(w, 1e5), lb.value(w, 1e5)
                assert np.abs(va.stiffness - vb.stiffness).max() < 1e-12 * np.abs(va.stiffness).max()
                assert (va.extrapolated == vb.extrapolated).all()


def test_maxwell_and_rotational_table_read(tmp_path):
    csv = "frequency_Hz;stiffness;loss_angle_deg\n5;1,5;6\n50;2,5;8\n"  # a European export
    m = _model(tmp_path, 'maxwell = { direction = "u", branches = [[10.0, 0.01], [5.0, 0.001]], k0 = 40.0 }\n'
                         'dynamic_stiffness = { rv = { file = "dyn.csv" } }\n', csv=csv).mounts[0]
    mx = m.frequency_dependent[0]
    assert isinstance(mx, Maxwell) and mx.branches == ((10e3, 0.01), (5e3, 0.001)) and mx.k0 == 40e3
    rv = m.frequency_dependent[4]
    assert isinstance(rv, DynamicTable) and rv.rotational
    assert rv.curves[0].storage[0] == pytest.approx(1.5 * 180.0 / math.pi)


BAD = [
    ('hydraulic = { direction = "x", k1 = 1, k2 = 1, fluid_mass = 1 }',
     "mount 'm' hydraulic.direction: must be one of u, v, w, got 'x'"),
    ('hydraulic = { direction = "w", k1 = -1, k2 = 1, fluid_mass = 1 }', "mount 'm' hydraulic.k1: must be positive"),
    ('hydraulic = { direction = "w", k1 = 1, k2 = 1 }', "mount 'm' hydraulic.fluid_mass: required key is missing"),
    ('hydraulic = { direction = "w", k1 = 1, k2 = 1, fluid_mass = 1, fluid_damping = -0.1 }',
     "hydraulic.fluid_damping: must not be negative"),
    ('hydraulic = { direction = "w", k1 = 1, k2 = 1, fluid_mass = 1, k3 = 1 }', "hydraulic.k3: unknown key"),
    ('maxwell = { direction = "w", branches = [[-1, 0.1]] }', "maxwell.branches[0]: the branch stiffness must not be"),
    ('maxwell = { direction = "w", branches = [[1, 0]] }', "maxwell.branches[0]: the time constant must be positive"),
    ('maxwell = { direction = "w", branches = [] }', "maxwell.branches: must be a non-empty list"),
    ('dynamic_stiffness = { x = { file = "dyn.csv" } }', "dynamic_stiffness.x: unknown key"),
    ('dynamic_stiffness = { w = { file = "none.csv" } }', "dynamic_stiffness.w.file: none.csv: cannot read the file"),
    ('dynamic_stiffness = { w = { file = "dyn.csv", amplitude = 0.1 } }',
     "dynamic_stiffness.w.amplitude: the table has no amplitude column"),
    ('dynamic_stiffness = { w = { file = "dyn.csv" } }\nhydraulic = { direction = "w", k1 = 1, k2 = 1, fluid_mass = 1 }',
     "hydraulic: direction w has a frequency-dependent stiffness already"),
    ('dynamic_stiffness = { w = { points = [[5, 100, 5], [5, 110, 6]] } }',
     "dynamic_stiffness.w.points: points[1]: the frequency 5 Hz does not increase"),
]


@pytest.mark.parametrize("extra, message", BAD)
def test_bad_dynamic_keys_are_one_line_naming_the_key(tmp_path, extra, message):
    with pytest.raises(ModelError) as err:
        _model(tmp_path, extra + "\n")
    text = str(err.value)
    assert message in text and "\n" not in text and text.startswith(str(tmp_path / "m.toml"))


BAD_CSV = [
    ("frequency_Hz,stiffness,loss_angle_deg\n0,100,5\n10,120,6\n", "line 2: the frequency 0 Hz must be above 0"),
    ("frequency_Hz,stiffness,loss_angle_deg\n5,100,5\n10,-1,6\n", "line 3: the storage stiffness -1 must be positive"),
    ("frequency_Hz,stiffness,loss_angle_deg\n5,100,95\n10,120,6\n", "line 2: the loss angle 95 deg"),
    ("frequency_Hz,stiffness,loss_angle_deg\n5,100,5\n", "the curve needs at least two frequencies"),
    ("frequency_Hz,stiffness,loss_angle_deg\n5,100,nan\n10,120,6\n", "line 2: the loss angle 'nan' is not a finite"),
    ("freq,stiffness,loss_angle_deg\n5,100,5\n10,120,6\n", "line 1: unknown column 'freq'"),
    ("5,100\n10,120\n", "line 1: expected 3 or 4 columns"),
    ("frequency_Hz,stiffness,loss_angle_deg,amplitude_mm\n5,100,5,0.1\n10,120,6,0.1\n5,90,7,1\n",
     "the curve of amplitude 1 needs at least two frequencies"),
    ("", "no data rows"),
]


@pytest.mark.parametrize("csv, message", BAD_CSV)
def test_bad_tables_are_one_line_naming_the_file_and_line(tmp_path, csv, message):
    with pytest.raises(ModelError) as err:
        _model(tmp_path, 'dynamic_stiffness = { w = { file = "dyn.csv" } }\n', csv=csv)
    text = str(err.value)
    assert "mount 'm' dynamic_stiffness.w.file: dyn.csv: " in text and message in text and "\n" not in text


def test_pms_solve_refuses_a_bad_table_with_exit_2(tmp_path):
    (tmp_path / "dyn.csv").write_text("frequency_Hz,stiffness,loss_angle_deg\n5,100,5\n3,120,6\n")
    (tmp_path / "m.toml").write_text(BASE + 'dynamic_stiffness = { w = { file = "dyn.csv" } }\n')
    p = _pms("solve", "m.toml", cwd=tmp_path)
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and "dynamic_stiffness.w.file: dyn.csv: line 3: the frequency 3 Hz" in p.stderr


# -- the frequency response ----------------------------------------------------------------------

A, B = 0.25, 0.30  #: m, the mounts at (+-A, +-B, 0) from the CG
MASS = 150.0
KW = 150.0  #: N/mm, the static curve's w slope


def four_mount_model(mount_lines: tuple[str, ...] = (), tail: str = "") -> str:
    """MASS kg on four equal linear mounts in the CG's plane at (+-A, +-B) from it (w KW N/mm),
    each mount with ``mount_lines`` added, then ``tail`` (load cases, requirements): the
    vertical mode is one mass on 4 KW."""
    out = ["[model]", 'name = "four"', "gravity = 9.81", "[powertrain]", f"mass = {MASS}", "cg = [1000, 0, 400]",
           "inertia = [8, 9, 10, 0, 0, 0]"]
    for i, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)]):
        out += ["[[mount]]", f'name = "m{i}"', f"position = [{1000 + sx * A * 1e3}, {sy * B * 1e3}, 400]",
                "translational.u = { linear = 80 }", "translational.v = { linear = 90 }",
                f"translational.w = {{ linear = {KW} }}", "rotational.u = { linear = 2 }",
                "rotational.v = { linear = 3 }", "rotational.w = { linear = 4 }", *mount_lines]
    return "\n".join(out) + "\n" + tail


def four_mounts(law: str) -> str:
    """``four_mount_model`` with dynamic factors, loss factors and the frequency-dependent ``law``."""
    return four_mount_model(("dynamic_factor = { translational = 1.4 }", "loss_factor = { translational = 0.2 }",
                             law))


LAWS = {
    "hydraulic": 'hydraulic = { direction = "w", k1 = 150.0, k2 = 40.0, fluid_mass = 25.0, fluid_damping = 0.3, '
                 'rubber_damping = 0.05 }',
    "maxwell": 'maxwell = { direction = "w", branches = [[60.0, 0.02], [30.0, 0.002]] }',
    "table": 'dynamic_stiffness = { w = { points = [[2.0, 160.0, 4.0], [10.0, 190.0, 7.0], [40.0, 230.0, 9.0], '
             '[150.0, 260.0, 10.0]] } }',
}


@pytest.mark.parametrize("kinematics", ["paper", "exact"])
@pytest.mark.parametrize("law", sorted(LAWS))
def test_four_symmetric_mounts_bounce_as_one_mass_on_4_k_star(law, kinematics):
    """z / F = 1 / (4 K*(w) - m w^2) with K* the law's (the tangent 150 N/mm under the hydraulic and Maxwell
    elements; the table alone), and each mount transmitting K*(w) z to the body (a hydraulic mount: its
    ground side, K* less the fluid's inertia force); the dynamic factor and loss factor of w are replaced by
    the law."""
    model = parse_model(four_mounts(LAWS[law]))
    lin = linearise(analyse(model, kinematics=kinematics))
    f = np.geomspace(0.5, 200.0, 60)
    w = 2 * math.pi * f
    kw = KW * N_PER_MM
    if law == "hydraulic":
        k1, k2, mf, cf, cr = 150e3, 40e3, 25.0, 300.0, 50.0
        D = k2 + 1j * w * cf - w * w * mf
        kstar = kw + k1 * D / (D + k1) - k1 * k2 / (k1 + k2) + 1j * w * cr
    elif law == "maxwell":
        kstar = kw + sum(k * 1j * w * t / (1 + 1j * w * t) for k, t in ((60e3, 0.02), (30e3, 0.002)))
    else:
        kstar = lin.variable[0].value(w).stiffness  # the table's own interpolation (checked above)
    r = solve(lin, f, [0, 0, 100.0, 0, 0, 0])
    z = 100.0 / (4 * kstar - MASS * w ** 2)
    err = np.abs(r.cg_translation[:, 2] - z).max() / np.abs(z).max()
    assert err < CLOSED_FORM
    transfer = kstar
    if law == "hydraulic":  # the force on the body: the fluid path's ground side, k1 (k2 + i w c_f) / (D + k1)
        transfer = kw - k1 * k2 / (k1 + k2) + 1j * w * cr + k1 * (k2 + 1j * w * cf) / (D + k1)
    for c in range(4):
        assert np.abs(r.transmitted[:, c, 2] - transfer * z).max() < CLOSED_FORM * np.abs(transfer * z).max()
    assert [v.label for v in lin.variable] == [f"m{i} w" for i in range(4)]
    assert all(d.frequency_dependent[2] == law for d in lin.damping)


def test_the_other_directions_keep_the_dynamic_factor_and_loss_factor():
    """Fore-aft (u) keeps 1.4 x 80 N/mm (1 + 0.2 i): x / F = 1 / (4 k (1 + i eta) - m w^2)."""
    lin = linearise(analyse(parse_model(four_mounts(LAWS["hydraulic"]))))
    f = np.array([1.0, 5.0, 20.0])
    w = 2 * math.pi * f
    r = solve(lin, f, [10.0, 0, 0, 0, 0, 0])
    k = 1.4 * 80e3 * (1 + 0.2j)
    want = 10.0 / (4 * k - MASS * w ** 2)
    assert np.abs(r.cg_translation[:, 0] - want).max() < CLOSED_FORM * np.abs(want).max()


def test_frequency_dependent_off_is_the_constant_factor_answer():
    lin = linearise(analyse(parse_model(four_mounts(LAWS["maxwell"]))), frequency_dependent=False)
    assert lin.variable == ()
    f = np.array([3.0, 30.0])
    w = 2 * math.pi * f
    r = solve(lin, f, [0, 0, 100.0, 0, 0, 0])
    want = 100.0 / (4 * 1.4 * KW * N_PER_MM * (1 + 0.2j) - MASS * w ** 2)
    assert np.abs(r.cg_translation[:, 2] - want).max() < CLOSED_FORM * np.abs(want).max()


def test_extrapolated_frequencies_are_flagged():
    lin = linearise(analyse(parse_model(four_mounts(LAWS["table"]))))
    flags = extrapolated(lin, [1.0, 2.0, 50.0, 150.0, 400.0])
    assert flags[:, 0].tolist() == [True, False, False, False, True]


# -- pms frf as a user runs it --------------------------------------------------------------------

def _pms(*args, cwd):
    """``pms ARGS`` in ``cwd`` (in the test process: ``run_pms`` of tests/conftest.py)."""
    return run_pms(*args, cwd=cwd)


def test_pms_frf_says_which_mounts_are_frequency_dependent_and_flags_extrapolation(tmp_path):
    p = _pms("frf", EXAMPLE, "--force", 0, 0, 100, "--frequencies", "2,6.4,20,250", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "engine w: hydraulic (notch 6.366 Hz, peak 13.87 Hz undamped)" in p.stdout
    assert ("transmission w: table curves/transmission_w_dynamic.csv (5-200 Hz, amplitude 0.1 mm); EXTRAPOLATED at 2 "
            "of 4 frequencies (2, 250 Hz)") in p.stdout
    import json

    p = _pms("frf", EXAMPLE, "--force", 0, 0, 100, "--frequencies", "2,6.4,20,250", "--format", "json", cwd=tmp_path)
    out = json.loads(p.stdout)
    fd = {(v["mount"], v["direction"]): v for v in out["frequency_dependent"]}
    assert fd[("engine", "w")]["kind"] == "hydraulic" and fd[("engine", "w")]["extrapolated_Hz"] == []
    assert fd[("transmission", "w")]["extrapolated_Hz"] == [2.0, 250.0]
    const = json.loads(_pms("frf", EXAMPLE, "--force", 0, 0, 100, "--frequencies", "2,6.4,20,250", "--format", "json",
                            "--constant-factor", cwd=tmp_path).stdout)
    assert const["frequency_dependent"] == []
    z, zc = np.array(out["cg"]["translation_mm"])[:, 2], np.array(const["cg"]["translation_mm"])[:, 2]
    assert abs(z[1] / zc[1] - 1) > 0.05  # the hydraulic notch changes the answer near it


# -- pms fit-dynamic -------------------------------------------------------------------------------

TRUE_SERIES = ((40.0, 0.05), (25.0, 0.005), (15.0, 0.0005))  #: (k_i N/mm, tau_i s)
TRUE_K0 = 180.0  #: N/mm


def _series_csv(path, k0=TRUE_K0, series=TRUE_SERIES):
    """A table generated from a known Maxwell series, in N/mm and deg, at full precision."""
    lines = ["# generated from a known Maxwell series", "frequency_Hz,stiffness,loss_angle_deg"]
    for f in np.geomspace(1.0, 300.0, 25).tolist():
        w = 2 * math.pi * f
        k = k0 + sum(ki * 1j * w * t / (1 + 1j * w * t) for ki, t in series)
        lines.append(f"{f!r},{k.real!r},{math.degrees(math.atan2(k.imag, k.real))!r}")
    path.write_text("\n".join(lines) + "\n")


def test_fit_dynamic_recovers_a_known_series_and_prints_its_model_lines(tmp_path):
    import tomllib

    _series_csv(tmp_path / "t.csv")
    p = _pms("fit-dynamic", "t.csv", "--branches", 3, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    block = p.stdout[p.stdout.index("[mount.maxwell]"):]
    got = tomllib.loads(block)["mount"]["maxwell"]
    assert got["direction"] == "w"
    assert got["k0"] == pytest.approx(TRUE_K0, rel=1e-6)
    for (k, t), (kt, tt) in zip(got["branches"], sorted(TRUE_SERIES, key=lambda b: b[1])):
        assert k == pytest.approx(kt, rel=1e-5) and t == pytest.approx(tt, rel=1e-5)
    assert "RMS relative error" in p.stdout and p.stdout.count("\n") > 25  # one row per frequency
    # pasted into a model it is read back as the same law
    model = parse_model(BASE + block)
    law = model.mounts[0].frequency_dependent[2]
    assert isinstance(law, Maxwell) and law.k0 == pytest.approx(TRUE_K0 * N_PER_MM, rel=1e-6)


def test_fit_dynamic_with_too_few_branches_says_how_far_it_misses(tmp_path):
    _series_csv(tmp_path / "t.csv")
    p = _pms("fit-dynamic", "t.csv", "--branches", 1, cwd=tmp_path)
    assert p.returncode == 0
    assert "the fit misses the table by up to" in p.stderr


@pytest.mark.parametrize("args, message", [
    (("none.csv", "--branches", 2), "none.csv: cannot read the file"),
    (("t.csv", "--branches", 0), "argument --branches: must be 1 to 12, got 0"),
    (("t.csv", "--branches", 2, "--amplitude", 0.5), "--amplitude 0.5: the table has no amplitude column"),
    (("bad.csv", "--branches", 2), "bad.csv: line 3: the frequency -1 Hz must be above 0"),
    (("two.csv", "--branches", 2), "2 frequencies cannot determine 2 branches and k0"),
])
def test_fit_dynamic_bad_input_is_one_line_and_exit_2(tmp_path, args, message):
    _series_csv(tmp_path / "t.csv")
    (tmp_path / "bad.csv").write_text("frequency_Hz,stiffness,loss_angle_deg\n1,100,5\n-1,120,6\n")
    (tmp_path / "two.csv").write_text("frequency_Hz,stiffness,loss_angle_deg\n1,100,5\n10,120,6\n")
    p = _pms("fit-dynamic", *args, cwd=tmp_path)
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr.count("\n") == 1 and message in p.stderr, p.stderr


# -- modes with frequency-dependent stiffness, strain energy per mount ----------------------------

def _bounce_root(kstar, f0: float) -> float:
    """The f with 4 Re K*(2 pi f) = m (2 pi f)^2, by bisection around the iterated answer."""
    from scipy.optimize import brentq

    def g(f):
        w = 2 * math.pi * f
        return 4 * kstar(np.array([w]))[0].real - MASS * w * w
    return brentq(g, 0.8 * f0, 1.2 * f0, xtol=1e-13)


def _kstar(law: str):
    kw = KW * N_PER_MM
    if law == "hydraulic":
        def k(w):
            D = 40e3 + 1j * w * 300.0 - w * w * 25.0
            return kw + 150e3 * D / (D + 150e3) - 150e3 * 40e3 / 190e3 + 1j * w * 50.0
        return k
    return lambda w: kw + sum(ki * 1j * w * t / (1 + 1j * w * t) for ki, t in ((60e3, 0.02), (30e3, 0.002)))


@pytest.mark.parametrize("law", ["hydraulic", "maxwell"])
def test_the_bounce_mode_solves_at_its_own_frequency(law):
    """Four symmetric mounts: the bounce mode is the root of 4 Re K*(w) = m w^2 and its damping ratio
    Im K* / (2 Re K*) there; fore-aft keeps the loss factor 0.2 of its constant factor: zeta = 0.1."""
    from pms_analytic.linear.modal_energy import dynamic_modes
    from pms_analytic.model.tolerances import TOL_HZ

    dm = dynamic_modes(analyse(parse_model(four_mounts(LAWS[law]))))
    j = dm.dominant.index("z")
    want = _bounce_root(_kstar(law), dm.frequencies_Hz[j])
    assert abs(dm.frequencies_Hz[j] - want) < 10 * TOL_HZ and all(dm.converged)
    k = _kstar(law)(np.array([2 * math.pi * want]))[0]
    assert dm.damping_ratio[j] == pytest.approx(k.imag / (2 * k.real), rel=1e-5)
    x = dm.dominant.index("x")
    assert dm.damping_ratio[x] == pytest.approx(0.1, rel=1e-12)
    assert dm.frequencies_Hz[x] == pytest.approx(dm.constant_Hz[x], abs=1e-9)  # no law along u
    assert dm.energy.strain_energy_percent[j, :, 2].tolist() == pytest.approx([25.0] * 4, rel=1e-9)


def test_strain_energy_shares_of_the_symmetric_modes():
    """Bounce: each mount's w 25 %. Roll about x: per mount k_w b^2 / (4 (k_w b^2 + k_ru)) in w and
    k_ru / (4 (k_w b^2 + k_ru)) in ru (the slopes with the dynamic factor 1.4 on translation); every mode
    sums to 100 %; the bounce shape (z 1 mm) deflects every mount 1 mm along w."""
    from pms_analytic.linear.modal_energy import constant_energy
    from pms_analytic.linear.modes import operating_modes

    system = analyse(parse_model(four_mounts("")))
    m = operating_modes(system, [None])[0]
    e = constant_energy(system, None, m)
    assert np.nansum(e.strain_energy_percent, axis=(1, 2)).tolist() == pytest.approx([100.0] * 6, rel=1e-12)
    z, rx = m.dominant.index("z"), m.dominant.index("rx")
    assert e.strain_energy_percent[z, :, 2].tolist() == pytest.approx([25.0] * 4, rel=1e-12)
    assert np.abs(e.amplitude[z, :, 2]).tolist() == pytest.approx([1.0] * 4, rel=1e-12)
    kw, kru = 1.4 * KW * N_PER_MM * B * B, 2.0 * 180.0 / math.pi
    assert e.strain_energy_percent[rx, :, 2].tolist() == pytest.approx([25.0 * kw / (kw + kru)] * 4, rel=1e-9)
    assert e.strain_energy_percent[rx, :, 3].tolist() == pytest.approx([25.0 * kru / (kw + kru)] * 4, rel=1e-9)


def test_pms_modes_gives_the_modes_at_their_own_frequency_beside_the_constant_factor_ones(tmp_path):
    import json

    p = _pms("modes", EXAMPLE, "--format", "json", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    const = out["operating_points"][0]["frequencies_Hz"]
    dyn = out["frequency_dependent_modes"]["static"]
    assert sorted(dyn["constant_factor_Hz"]) == pytest.approx(const, rel=1e-12)
    assert all(dyn["converged"]) and dyn["frequencies_Hz"] == sorted(dyn["frequencies_Hz"])
    assert all(0 < z < 0.5 for z in dyn["damping_ratio"])
    shares = np.array([m["strain_energy_percent"] for m in out["mode_energy"]["static"]["mounts"]])  # (nc, 6, 6)
    assert shares.sum(axis=(0, 2)).tolist() == pytest.approx([100.0] * 6, rel=1e-9)
    text = _pms("modes", EXAMPLE, cwd=tmp_path).stdout
    assert "Modes at the stiffness of their own frequency" in text and "Strain energy per mount and direction" in text
    assert "Mount deflection per mode" in text
    plain = json.loads(_pms("modes", EXAMPLE, "--format", "json", "--constant-factor", cwd=tmp_path).stdout)
    assert "frequency_dependent_modes" not in plain and plain["operating_points"] == out["operating_points"]
