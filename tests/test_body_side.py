"""Known answers for a mount in series with its attachment (a mount's ``body_side``) and for
base excitation (``pms frf --base-displacement / --base-acceleration``), issue 21 items 1
and 3.

The closed forms are written out here in SI (N/mm -> N/m: x 1e3; N s/mm -> N s/m: x 1e3).
The four-mount model is symmetric about the CG in plan, with its mounts at the CG's height:
its vertical motion is decoupled, a one-degree-of-freedom system of mass m on four springs.

Tolerances:
- EXACT = 1e-12 relative: the series law's closed forms (a handful of roundings).
- CLOSED_FORM = 1e-9 relative: a 6 x 6 complex solve against a closed form (round-off
  gives ~1e-15 here; the margin is that of tests/test_frf.py).
- RIGID = 1e-15 m (1e-12 mm): a mount in series with a rigid attachment (1e20 N/m, 1e14
  times the stiffest mount) against no attachment: the series slope differs by ~1e-14
  relative, so the answers differ by ~1e-17 m.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from pms.cli.main import main
from pms_analytic.linear.frf import base_response, linearise, solve
from pms_analytic.linear.modes import operating_modes
from pms_analytic.model.curves import PackedLaws, Series, five_range, linear, split, tabulated
from pms_analytic.model.model import ModelError
from pms_analytic.model.options import Options
from pms_analytic.model.reader import parse_model
from pms_analytic.model.writer import model_toml
from pms_analytic.statics.analysis import analyse
from tests.conftest import PAPER_MODEL

EXACT = 1e-12
CLOSED_FORM = 1e-9
RIGID = 1e-15

MASS, K_W, K_B, C_W = 100.0, 250e3, 1000e3, 0.4e3  # kg, N/m, N/m, N s/m: the four-mount model's
G = 9.81


def four_mounts(body_side: str = "body_side = { translational.w = { linear = 1000 } }", extra: str = "",
                damping: str = "damping = { translational = [0.2, 0.2, 0.4] }") -> str:
    """A 100 kg powertrain on four equal mounts at (+-200, +-150, 0) mm from its CG: u, v 100 N/mm,
    w 250 N/mm, each w in series with a 1000 N/mm attachment."""
    mounts = "".join(f"""
[[mount]]
name = "{n}"
position = [{x}, {y}, 0]
translational = {{ u = {{ linear = 100 }}, v = {{ linear = 100 }}, w = {{ linear = 250 }} }}
{damping}
{body_side}
{extra}
""" for n, x, y in (("fl", 200, 150), ("fr", 200, -150), ("rl", -200, 150), ("rr", -200, -150)))
    return f"""[model]
name = "four mounts"
gravity = {G}
[powertrain]
mass = {MASS}
cg = [0, 0, 0]
inertia = [5.0, 6.0, 7.0, 0, 0, 0]
{mounts}
[[load_case]]
name = "up"
force = [0, 0, 500]
"""


def series(a: float, b: float) -> complex:
    return 1.0 / (1.0 / a + 1.0 / b)


# -- the series law -----------------------------------------------------------------------


def test_two_linear_springs_in_series_closed_form():
    law = Series(linear(K_W), linear(K_B))
    ks = K_W * K_B / (K_W + K_B)
    for x in (-0.01, -1e-4, 0.0, 3e-3, 0.02):
        em, f, k = law.split(x)
        assert em == pytest.approx(x * K_B / (K_W + K_B), rel=EXACT, abs=1e-300)
        assert f == pytest.approx(ks * x, rel=EXACT, abs=1e-300)
        assert k == pytest.approx(ks, rel=EXACT)
        fp, kp, _ = PackedLaws([law]).evaluate(np.array([x]))
        assert fp[0] == pytest.approx(ks * x, rel=EXACT, abs=1e-300) and kp[0] == pytest.approx(ks, rel=EXACT)


@pytest.mark.parametrize("body", [linear(500e3), five_range([3e6, 1e6, 400e3, 1e6, 3e6], [-6e-3, -2e-3, 1e-3, 4e-3]),
                                  tabulated([(-0.01, -6000.0), (0.0, 0.0), (0.002, 1000.0), (0.01, 9000.0)])])
def test_the_packed_series_law_is_the_split(body):
    """The piecewise-linear law ``PackedLaws`` (the solvers, the compiled kernels) gives the
    force and slope of the split solved at each deflection, and the reported index is the
    mount's range at its own deflection."""
    mount = five_range([800e3, 300e3, 60e3, 300e3, 800e3], [-14e-3, -9e-3, 2e-3, 5e-3])
    law = Series(mount, body)
    x = np.linspace(-0.05, 0.05, 401)
    f, k, _ = PackedLaws([law]).evaluate(x[:, None])
    for i, xi in enumerate(x):
        em, fs, ks = split(mount, body, float(xi))
        assert mount.force(em) == pytest.approx(body.force(xi - em), rel=EXACT, abs=1e-9)
        assert f[i, 0] == pytest.approx(fs, rel=EXACT, abs=1e-9)
        assert k[i, 0] == pytest.approx(ks, rel=EXACT)
        assert law.evaluate(float(xi))[2] == mount.evaluate(em)[2]
    # the slope of the pair on each piece: 1/(1/k_m + 1/k_b)
    em, _, ks = split(mount, body, 0.0)
    assert ks == pytest.approx(series(60e3, body.tangent(0.0)).real, rel=EXACT)


# -- statics ------------------------------------------------------------------------------


@pytest.mark.parametrize("kinematics", ["paper", "exact"])
def test_a_rigid_attachment_gives_todays_answers(paper_model, kinematics):
    stiff = dataclasses.replace
    rigid = stiff(paper_model, mounts=tuple(stiff(m, body_side=(linear(1e20),) * 3 + (linear(1e18),) * 3)
                                            for m in paper_model.mounts))
    o = Options(kinematics=kinematics)
    a, b = analyse(paper_model, options=o), analyse(rigid, options=o)
    for ca, cb in zip(a.cases, b.cases):
        assert cb.converged
        assert np.abs(np.subtract(ca.cg_translation_m, cb.cg_translation_m)).max() < RIGID
        for ma, mb in zip(ca.mounts, cb.mounts):
            assert np.abs(np.subtract(ma.deflection_m, mb.deflection_m)).max() < RIGID
            assert ma.range_translational == mb.range_translational


def test_four_mounts_in_series_statics_closed_form(tmp_path):
    model = parse_model(four_mounts(), "four.toml")
    res = analyse(model)
    ks = K_W * K_B / (K_W + K_B)
    w = MASS * G / 4  # N per mount
    assert res.static.cg_translation_m[2] == pytest.approx(-w / ks, rel=EXACT)
    for m in res.static.mounts:
        assert m.deflection_m[2] == pytest.approx(-w / K_W, rel=EXACT)  # the mount's own
        assert m.attachment_deflection_m[2] == pytest.approx(-w / K_B, rel=EXACT)
        assert m.attachment_deflection_m[:2] == (0.0, 0.0)
    up = res.case("up")
    for m in up.mounts:  # 500 N up on top of the weight
        assert m.deflection_m[2] == pytest.approx((500 / 4 - w) / K_W, rel=1e-9)
        assert m.attachment_deflection_m[2] == pytest.approx((500 / 4 - w) / K_B, rel=1e-9)
    path = tmp_path / "four.toml"
    path.write_text(four_mounts())
    out = tmp_path / "out.json"
    assert main(["solve", str(path), "--format", "json", "-o", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["static"]["mounts"][0]["attachment_deflection_mm"][2] == pytest.approx(-w / K_B * 1e3, rel=EXACT)
    csv_out = tmp_path / "out.csv"
    assert main(["solve", str(path), "--format", "csv", "-o", str(csv_out)]) == 0
    head, row = csv_out.read_text().splitlines()[:2]
    cells = dict(zip(head.split(","), row.split(",")))
    assert float(cells["attachment_w_mm"]) == pytest.approx((500 / 4 - w) / K_B * 1e3, rel=1e-9)
    assert float(cells["w_mm"]) == pytest.approx((500 / 4 - w) / K_W * 1e3, rel=1e-9)


def test_body_side_reads_back_from_the_writer():
    model = parse_model(four_mounts("body_side = { translational = { w = { stiffness = [3000, 1500, 1000, 1500, 3000], "
                                    "tuning = [-4, -1, 1, 4] } }, rotational.u = { linear = 50 } }"), "four.toml")
    again = parse_model(model_toml(model), "again.toml")
    assert again.mounts[0].body_side == model.mounts[0].body_side


@pytest.mark.parametrize("text, message", [
    ("body_side = { translational.w = { linear = 0 } }", r"body_side.translational.w: the attachment's stiffness must "
                                                        "be positive"),
    ("body_side = { translational.w = { points = [[-1, -500], [0, 0], [1, 500], [2, 1500]], interpolation = 'pchip' } }",
     r"body_side.translational.w: an attachment in series needs a piecewise-linear curve"),
    ("body_side = { translational.q = { linear = 10 } }", r"body_side.translational.q: unknown key \(allowed: u, v, w\)"),
    ("body_side = { lateral = { linear = 10 } }", r"body_side.lateral: unknown key \(allowed: rotational, translational\)"),
])
def test_bad_body_side_is_one_clear_error(text, message):
    with pytest.raises(ModelError, match=r"four.toml: mount 'fl' " + message):
        parse_model(four_mounts(text), "four.toml")


# -- dynamics -----------------------------------------------------------------------------


def test_series_frf_closed_form_viscous():
    """The vertical response to a force at the CG: X = F / (4 K(w) - w^2 m), K = 1/(1/(k + i w c) + 1/k_b)."""
    res = analyse(parse_model(four_mounts(), "four.toml"))
    f = np.array([0.0, 1.0, 5.0, 9.0, 12.0, 30.0])
    w = 2 * np.pi * f
    r = solve(linearise(res), f, np.array([0, 0, 1.0, 0, 0, 0]))
    expect = 1.0 / (4 * series(K_W + 1j * w * C_W, K_B) - w**2 * MASS)
    assert np.abs(r.x[:, 2] / expect - 1).max() < CLOSED_FORM
    # each mount's force on the body: K(w) times the total deflection
    assert np.abs(r.transmitted[:, 0, 2] / (series(K_W + 1j * w * C_W, K_B) * r.x[:, 2]) - 1).max() < CLOSED_FORM


def test_series_frf_closed_form_structural():
    eta = 0.15
    text = four_mounts(damping=f"loss_factor = {{ translational = [{eta}, {eta}, {eta}] }}")
    res = analyse(parse_model(text, "four.toml"))
    f = np.array([1.0, 8.0, 14.0, 25.0])
    w = 2 * np.pi * f
    r = solve(linearise(res), f, np.array([0, 0, 1.0, 0, 0, 0]))
    expect = 1.0 / (4 * series(K_W * (1 + 1j * eta), K_B) - w**2 * MASS)
    assert np.abs(r.x[:, 2] / expect - 1).max() < CLOSED_FORM


def test_the_dynamic_factor_acts_on_the_mount_alone():
    text = four_mounts(extra="dynamic_factor = { translational = [1, 1, 1.5] }")
    res = analyse(parse_model(text, "four.toml"))
    modes = operating_modes(res, [None], dynamic=True)[0]
    heave = math.sqrt(4 * series(1.5 * K_W, K_B).real / MASS) / (2 * math.pi)
    assert min(abs(f - heave) for f in modes.frequencies_Hz) < 1e-9 * heave


# -- base excitation ----------------------------------------------------------------------


def test_base_excitation_is_the_classic_transmissibility():
    """A body shake along Zp of a one-degree-of-freedom system: |X / Y| = |1 + i 2 zeta r| /
    |1 - r^2 + i 2 zeta r| with viscous damping (as pms frf damps a mount without a loss
    factor), zeta = c / (2 sqrt(k m)), r = w / w_n; the phase too."""
    res = analyse(parse_model(four_mounts(body_side=""), "four.toml"))
    lin = linearise(res)
    k, c = 4 * K_W, 4 * C_W
    wn, zeta = math.sqrt(k / MASS), c / (2 * math.sqrt(k * MASS))
    f = np.array([0.0, 2.0, 10.0, wn / (2 * math.pi), 20.0, 60.0])
    r = 2 * np.pi * f / wn
    u = np.zeros((f.size, 4, 3), dtype=complex)
    u[:, :, 2] = 1e-3  # 1 mm at every attachment, in phase
    resp = base_response(lin, f, u)
    expect = (1 + 2j * zeta * r) / (1 - r**2 + 2j * zeta * r)
    assert np.abs(resp.x[:, 2] / 1e-3 / expect - 1).max() < CLOSED_FORM
    assert np.abs(resp.x[:, [0, 1, 3, 4, 5]]).max() < 1e-12 * 1e-3
    # the force into the body at each mount: (k + i w c)/4 (x - y)
    w = 2 * np.pi * f
    F = (K_W + 1j * w * C_W) * (resp.x[:, 2] - 1e-3)
    assert np.abs(resp.transmitted[1:, 0, 2] / F[1:] - 1).max() < CLOSED_FORM  # at 0 Hz both are 0
    assert abs(resp.transmitted[0, 0, 2]) < 1e-9


def test_base_motion_in_series_and_per_attachment(tmp_path):
    """With attachments in series the heave transmissibility is 4K/(4K - w^2 m); the motions of
    the front and rear attachments with their phases add (linear)."""
    res = analyse(parse_model(four_mounts(), "four.toml"))
    lin = linearise(res)
    f = np.array([3.0, 11.0, 40.0])
    w = 2 * np.pi * f
    u = np.zeros((f.size, 4, 3), dtype=complex)
    u[:, :, 2] = 1e-3
    K = series(K_W + 1j * w * C_W, K_B)
    assert np.abs(base_response(lin, f, u).x[:, 2] / 1e-3 / (4 * K / (4 * K - w**2 * MASS)) - 1).max() < CLOSED_FORM
    front, rear = np.zeros_like(u), np.zeros_like(u)
    front[:, :2, 2] = 1e-3
    rear[:, 2:, 2] = 1e-3 * np.exp(1j * 0.7)
    both = base_response(lin, f, front + rear)
    parts = base_response(lin, f, front).x + base_response(lin, f, rear).x
    assert np.abs(both.x - parts).max() < 1e-12 * np.abs(both.x).max()
    assert np.abs(both.x[:, 4]).max() > 0  # out of phase front and rear: it pitches
    # the command: an acceleration at the front attachments, in phase, and the rear's at 40 deg
    path = tmp_path / "four.toml"
    path.write_text(four_mounts())
    out = tmp_path / "frf.json"
    assert main(["frf", str(path), "--base-acceleration", "fl:0,0,2", "--base-acceleration", "fr:0,0,2",
                 "--base-acceleration", "rl:0,0,2@40", "--base-acceleration", "rr:0,0,2@40",
                 "--frequencies", "3,11,40", "--format", "json", "-o", str(out)]) == 0
    data = json.loads(out.read_text())
    y = np.zeros((f.size, 4, 3), dtype=complex)
    y[:, :2, 2] = -2.0 / w[:, None] ** 2
    y[:, 2:, 2] = -2.0 * np.exp(1j * math.radians(40)) / w[:, None] ** 2
    x = base_response(lin, f, y).x
    assert np.array(data["cg"]["translation_mm"])[:, 2] == pytest.approx(np.abs(x[:, 2]) * 1e3, rel=CLOSED_FORM)
    assert data["excitation"]["kind"] == "base_acceleration"


def test_pms_frf_base_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    path = tmp_path / "four.toml"
    path.write_text(four_mounts())
    assert main(["frf", str(path), "--base-displacement", "nosuch:0,0,1", "--frequencies", "5"]) == 2
    assert "no mount 'nosuch' fixed to the body (known: fl, fr, rl, rr)" in capsys.readouterr().err
    assert main(["frf", str(path), "--base-acceleration", "0,0,1", "--frequencies", "0,5"]) == 2
    assert "needs frequencies > 0" in capsys.readouterr().err
    assert main(["frf", str(path), "--base-displacement", "0,0", "--frequencies", "5"]) == 2
    assert "a base motion needs three finite amplitudes X,Y,Z, got '0,0'" in capsys.readouterr().err
    assert main(["frf", str(PAPER_MODEL), "--base-displacement", "0,0,1", "--frequencies", "5", "--crosscheck"]) == 2


# -- MuJoCo, the independent check ----------------------------------------------------------


def test_mujoco_splits_the_series_pair_itself(paper_model):
    """MuJoCo's callback solves the node between mount and attachment with its own code
    (series.MjSeries): its Newton answer on the paper's model with the engine mount on a
    five-range bracket in u and w and a linear one about v gives the analytic answer (exact
    kinematics), the mount's own and the attachment's deflections apart, within the
    cross-check's tolerance."""
    from pms_analytic.model import tolerances as tol
    from pms_mujoco.series import MjSeries, node_split
    from pms_mujoco.statics import newton_static
    from pms_mujoco.system import build_system

    bracket = five_range([3e6, 1.5e6, 1e6, 1.5e6, 3e6], [-4e-3, -1e-3, 1e-3, 4e-3])
    engine = dataclasses.replace(paper_model.mounts[0],
                                 body_side=(bracket, None, bracket, None, linear(5.0 * 180 / math.pi), None))
    model = dataclasses.replace(paper_model, mounts=(engine, *paper_model.mounts[1:]))
    law = Series(engine.translational[2], bracket)
    for x in np.linspace(-0.03, 0.03, 61):  # the two splits, each its own code
        assert node_split(law.mount, law.body, float(x)) == pytest.approx(law.split(float(x))[0], rel=1e-12, abs=1e-18)
    options = Options(kinematics="exact")
    res = analyse(model, ["typical1"], options=options)
    mj = build_system(model, options)
    assert isinstance(mj.connections[0].translational[2], MjSeries)
    answer = newton_static(mj, "typical1")
    assert answer.converged
    ours = res.case("typical1").mount("engine")
    theirs = answer.mounts[0]
    assert np.abs(np.subtract(ours.deflection_m, theirs.deflection_m)).max() < tol.CROSSCHECK_MM * 1e-3
    assert np.abs(np.subtract(ours.attachment_deflection_m, theirs.attachment_deflection_m)).max() < tol.CROSSCHECK_MM * 1e-3
    assert abs(ours.attachment_deflection_m[2]) > 1e-5  # the bracket does deflect
    assert np.abs(np.subtract(ours.attachment_rotation_rad, theirs.attachment_rotation_rad)).max() < tol.CROSSCHECK_DEG * math.pi / 180
