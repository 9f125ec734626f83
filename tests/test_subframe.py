"""Intermediate bodies (a subframe, issue 21 item 2) and struts with a mass (issue 20 item 4):
the model keys, the statics of every body, the modes and the frequency response, against
closed forms; a subframe on very stiff bushings against the same powertrain on the ground."""

from dataclasses import replace

import numpy as np
import pytest

from pms_analytic.linear.frf import linearise, solve
from pms_analytic.linear.modes import massless_strut_difference, operating_body_modes, operating_modes
from pms_analytic.model.curves import linear
from pms_analytic.model.model import ModelError
from pms_analytic.model.reader import parse_model, read_model
from pms_analytic.model.writer import model_toml
from pms_analytic.statics.analysis import analyse

from .conftest import ROOT

G = 9.81
M1, M2 = 120.0, 30.0  # kg: powertrain, subframe
K1, K2 = 150.0, 600.0  # N/mm: each of the four mounts / bushings, vertical (w)
ALL = "translational.u = { linear = 80 }\ntranslational.v = { linear = 90 }\n"
ROT = "rotational.u = { linear = 0.5 }\nrotational.v = { linear = 0.6 }\nrotational.w = { linear = 0.7 }\n"
UNDAMPED = "damping = { translational = [0, 0, 0], rotational = [0, 0, 0] }\n"


def two_mass_text(k2: float = K2, lateral2: float = 900.0) -> str:
    """A symmetric powertrain (CG at the origin) on four mounts to a symmetric subframe (CG
    250 mm below) on four bushings to the ground; every mount and bushing vertical w = z."""
    out = [f"[model]\nname = 'two-mass'\ngravity = {G}\n",
           f"[powertrain]\nmass = {M1}\ncg = [0, 0, 0]\ninertia = [6.0, 4.0, 7.0, 0, 0, 0]\n",
           f"[[body]]\nname = 'subframe'\nmass = {M2}\ncg = [0, 0, -250]\ninertia = [1.5, 0.8, 2.0, 0, 0, 0]\n"]
    for i, (x, y) in enumerate(((300, 250), (300, -250), (-300, 250), (-300, -250))):
        out.append(f"[[mount]]\nname = 'm{i}'\nbetween = ['powertrain', 'subframe']\nposition = [{x}, {y}, -100]\n"
                   f"{ALL}translational.w = {{ linear = {K1} }}\n{ROT}{UNDAMPED}")
    for i, (x, y) in enumerate(((450, 400), (450, -400), (-450, 400), (-450, -400))):
        out.append(f"[[mount]]\nname = 'b{i}'\nbetween = ['subframe', 'ground']\nposition = [{x}, {y}, -250]\n"
                   f"translational.u = {{ linear = {lateral2} }}\ntranslational.v = {{ linear = {lateral2} }}\n"
                   f"translational.w = {{ linear = {k2} }}\n{ROT}{UNDAMPED}")
    out.append("[[load_case]]\nname = 'down'\nforce = [0, 0, -500]\n")
    return "\n".join(out)


def two_mass_vertical(k1: float, k2: float) -> tuple[np.ndarray, np.ndarray]:
    """The vertical two-mass system: (w^2 ascending (2,), rad^2/s^2, static sag (z1, z2), m)."""
    ka, kb = 4 * k1 * 1e3, 4 * k2 * 1e3
    K = np.array([[ka, -ka], [-ka, ka + kb]])
    Mm = np.diag([M1, M2])
    lam = np.sort(np.linalg.eigvals(np.linalg.solve(Mm, K)).real)
    z2 = -(M1 + M2) * G / kb
    return lam, np.array([z2 - M1 * G / ka, z2])


@pytest.mark.parametrize("kinematics", ["paper", "exact"])
def test_symmetric_subframe_two_mass_closed_form(kinematics):
    model = parse_model(two_mass_text())
    system = analyse(model, kinematics=kinematics)
    lam, sag = two_mass_vertical(K1, K2)
    q = system.static_state.q
    # both static deflections (body 0 the powertrain, body 1 the subframe), and nothing else moves
    assert q[2] == pytest.approx(sag[0], rel=1e-12)
    assert q[8] == pytest.approx(sag[1], rel=1e-12)
    assert np.max(np.abs(np.delete(q, [2, 8]))) < 1e-15
    poses = {b.name: b for b in system.static.bodies}
    assert poses["subframe"].translation_mm[2] == pytest.approx(1e3 * sag[1], rel=1e-12)
    # the load case: the extra sag of a series pair, F (1/Ka + 1/Kb) and F / Kb
    case = system.cases[0]
    assert case.converged and case.max_residual < 1e-6
    ka, kb = 4 * K1 * 1e3, 4 * K2 * 1e3
    assert case.cg_translation_mm[2] == pytest.approx(-500e3 * (1 / ka + 1 / kb), rel=1e-9)
    assert poses["subframe"].name == "subframe"
    sub = {b.name: b for b in case.bodies}["subframe"]
    assert sub.translation_mm[2] == pytest.approx(-500e3 / kb, rel=1e-9)
    # both frequencies of the vertical pair among the 12 modes, the lower in phase on the powertrain
    every = operating_body_modes(system, [None])[0]
    f = np.array(every.frequencies_Hz)
    assert len(f) == 12
    for w2 in lam:
        assert np.min(np.abs(f - np.sqrt(w2) / (2 * np.pi))) < 1e-9 * np.sqrt(w2)
    j_low = int(np.argmin(np.abs(f - np.sqrt(lam[0]) / (2 * np.pi))))
    j_high = int(np.argmin(np.abs(f - np.sqrt(lam[1]) / (2 * np.pi))))
    assert every.body[j_low] == "powertrain" and every.body[j_high] == "subframe"
    z_energy = every.ked_percent[2, j_low] + every.ked_percent[8, j_low]
    assert z_energy == pytest.approx(100.0, abs=1e-6)


def test_two_mass_frequency_response_closed_form():
    """Undamped, a vertical force F on the powertrain: z1 = F (Ka + Kb - m2 w^2) / det,
    z2 = F Ka / det, det = (Ka - m1 w^2)(Ka + Kb - m2 w^2) - Ka^2; the bushings pass Kb z2."""
    system = analyse(parse_model(two_mass_text()), [])
    lin = linearise(system, None)
    assert np.abs(lin.C).max() == 0.0 and np.abs(lin.H).max() == 0.0
    f = np.array([0.0, 3.0, 11.0, 40.0])
    w = 2 * np.pi * f
    r = solve(lin, f, np.array([0, 0, 1.0, 0, 0, 0]))
    ka, kb = 4 * K1 * 1e3, 4 * K2 * 1e3
    det = (ka - M1 * w ** 2) * (ka + kb - M2 * w ** 2) - ka ** 2
    np.testing.assert_allclose(r.x[:, 2].real, (ka + kb - M2 * w ** 2) / det, rtol=1e-9)
    np.testing.assert_allclose(r.x[:, 8].real, ka / det, rtol=1e-9)
    bush = [i for i, n in enumerate(lin.names) if n.startswith("b")]
    into_body = r.transmitted[:, bush, 2].sum(axis=1).real
    np.testing.assert_allclose(into_body, kb * ka / det, rtol=1e-9)  # on the ground: the way the subframe moves


def stiff_bushings(model, k_nmm: float):
    """``model`` with every subframe bushing linear at ``k_nmm`` N/mm in u v w (and 1e-3 of
    that in N m/deg about them)."""
    t = linear(k_nmm * 1e3)
    r = linear(k_nmm * 1e3 * 1e-3 / np.radians(1.0))
    mounts = tuple(replace(m, translational=(t, t, t), rotational=(r, r, r)) if m.between[0] == "subframe" else m
                   for m in model.mounts)
    return replace(model, mounts=mounts)


def test_very_stiff_bushings_give_the_powertrain_on_ground():
    """The transverse example on its subframe, bushings k, against the same powertrain with its
    strut to the ground (models/transverse_3mount_inclined.toml): the difference in every CG
    displacement and frequency falls as 1/k (bound: below 3e-3 (CG) and 3e-4 (frequencies) relative at k = 1e5 N/mm, about
    100x the mounts' stiffest rate, and 10x less at 10x k)."""
    ground = read_model(ROOT / "models" / "transverse_3mount_inclined.toml")
    base = read_model(ROOT / "models" / "transverse_subframe.toml")
    ref = analyse(ground)
    ref_f = np.array(operating_modes(ref, [None])[0].frequencies_Hz)
    diffs = []
    for k in (1e5, 1e6):
        system = analyse(stiff_bushings(base, k))
        cg = np.array([c.cg_translation_mm for c in system.cases])
        cg0 = np.array([c.cg_translation_mm for c in ref.cases])
        f = np.array(operating_modes(system, [None])[0].frequencies_Hz)
        scale = np.abs(cg0).max()
        diffs.append((np.abs(cg - cg0).max() / scale, np.abs(f / ref_f - 1).max()))
    (cg_a, f_a), (cg_b, f_b) = diffs
    assert cg_a < 3e-3 and f_a < 3e-4
    assert 9 < cg_a / cg_b < 11 and 9 < f_a / f_b < 11


STRUT = """
[model]
name = "strut along x"
gravity = 9.81
[powertrain]
mass = 100.0
cg = [0, 0, 0]
inertia = [5.0, 4.0, 6.0, 0, 0, 0]
{mounts}
[[strut]]
name = "s"
mass = {ms}
inertia = [{ia}, {it}, {it}, 0, 0, 0]
[strut.mount1]
position = [200, 0, 0]
translational.u = {{ linear = {ka} }}
translational.v = {{ linear = 50 }}
translational.w = {{ linear = 50 }}
rotational.u = {{ linear = 0.3 }}
rotational.v = {{ linear = 0.3 }}
rotational.w = {{ linear = 0.3 }}
damping = {{ translational = [0, 0, 0], rotational = [0, 0, 0] }}
[strut.mount2]
position = [400, 0, 0]
translational.u = {{ linear = {kb} }}
translational.v = {{ linear = 50 }}
translational.w = {{ linear = 50 }}
rotational.u = {{ linear = 0.3 }}
rotational.v = {{ linear = 0.3 }}
rotational.w = {{ linear = 0.3 }}
damping = {{ translational = [0, 0, 0], rotational = [0, 0, 0] }}
"""


def strut_model(ms: float, k0: float = 100.0, ka: float = 800.0, kb: float = 400.0):
    mounts = "".join(f"[[mount]]\nname = 'm{i}'\nposition = [{x}, {y}, 0]\ntranslational.u = {{ linear = {k0 / 4} }}\n"
                     f"translational.v = {{ linear = 120 }}\ntranslational.w = {{ linear = 150 }}\n{ROT}"
                     for i, (x, y) in enumerate(((0, 300), (0, -300), (-250, 300), (-250, -300))))
    return parse_model(STRUT.format(mounts=mounts, ms=ms, ia=1e-3 * ms, it=2e-2 * ms, ka=ka, kb=kb))


def test_strut_modes_two_body_closed_form():
    """A strut with a mass along Xp through the CG: the x motion of powertrain and strut is
    the two-body system [[k0 + ka, -ka], [-ka, ka + kb]] on diag(m1, ms); the struts massless,
    the powertrain's x mode is at sqrt((k0 + ka kb / (ka + kb)) / m1)."""
    ms, k0, ka, kb = 4.0, 100e3, 800e3, 400e3
    system = analyse(strut_model(ms))
    K = np.array([[k0 + ka, -ka], [-ka, ka + kb]])
    lam = np.sort(np.linalg.eigvals(np.linalg.solve(np.diag([100.0, ms]), K)).real)
    every = operating_body_modes(system, [None])[0]
    f = np.array(every.frequencies_Hz)
    for w2 in lam:
        assert np.min(np.abs(f - np.sqrt(w2) / (2 * np.pi))) < 1e-9 * np.sqrt(w2)
    x_mode = operating_modes(system, [None])[0]
    j = x_mode.dominant.index("x")
    assert x_mode.frequencies_Hz[j] == pytest.approx(np.sqrt(lam[0]) / (2 * np.pi), rel=1e-9)
    light = analyse(strut_model(1e-6))
    massless = np.sqrt((k0 + ka * kb / (ka + kb)) / 100.0) / (2 * np.pi)
    xl = operating_modes(light, [None])[0]
    assert xl.frequencies_Hz[xl.dominant.index("x")] == pytest.approx(massless, rel=1e-6)
    # 4 kg here moves the x mode by 0.9 %, 25 kg on softer bushes by 7 %: said; 1 g: not
    assert massless_strut_difference(system, [None]) == []
    said = massless_strut_difference(analyse(strut_model(25.0, ka=300.0, kb=100.0)), [None])
    assert len(said) == 1 and "mode" in said[0] and "5 %" in said[0]
    assert massless_strut_difference(analyse(strut_model(1e-3)), [None]) == []


def test_model_keys_round_trip_and_existing_models_unchanged(tmp_path):
    model = parse_model(two_mass_text(), "sub.toml")
    text = model_toml(model)
    back = parse_model(text, "back.toml")
    assert [b.name for b in back.bodies] == ["subframe"]
    assert back.bodies[0].mass == M2 and np.array_equal(back.bodies[0].cg, model.bodies[0].cg)
    assert np.array_equal(back.bodies[0].inertia, model.bodies[0].inertia)
    assert [m.between for m in back.mounts] == [m.between for m in model.mounts]
    strut = strut_model(4.0)
    again = parse_model(model_toml(strut))
    assert again.struts[0].mass == 4.0 and np.array_equal(again.struts[0].inertia, strut.struts[0].inertia)
    for path in sorted((ROOT / "models").glob("*.toml")):
        m = read_model(path)
        assert all(mt.between == ("powertrain", "ground") for mt in m.mounts) or m.bodies
        if not m.bodies:
            assert "between" not in model_toml(m) and "[[body]]" not in model_toml(m)


@pytest.mark.parametrize("edit, where, what", [
    (("between = ['powertrain', 'subframe']", "between = ['powertrain', 'subfrme']"),
     "mount 'm0' between[1]", "no body 'subfrme' (did you mean 'subframe'?)"),
    (("name = 'subframe'", "name = 'ground'"), "body[0].name", "'ground' is reserved"),
    (("between = ['powertrain', 'subframe']", "between = ['subframe', 'subframe']"),
     "mount 'm0' between", "must name two different bodies"),
    (("between = ['powertrain', 'subframe']", "between = 'subframe'"), "mount 'm0' between", "list of two body names"),
    (("mass = 30.0", "mass = -30.0"), "body 'subframe' mass", "must be positive"),
    (("[[body]]\nname = 'subframe'", "[[body]]\nname = 'cradle'"), "mount 'm0' between[1]", "no body 'subframe'"),
])
def test_bad_subframe_input_is_one_clear_line(edit, where, what):
    text = two_mass_text().replace(*edit)
    with pytest.raises(ModelError) as e:
        parse_model(text, "models/sub.toml")
    msg = str(e.value)
    assert msg.startswith(f"models/sub.toml: {where}") and what in msg and "\n" not in msg


def test_a_body_nothing_holds_is_refused():
    loose = two_mass_text().replace("between = ['subframe', 'ground']", "between = ['subframe', 'powertrain']")
    with pytest.raises(ModelError, match="body 'subframe': no chain of mounts ties it to the ground"):
        parse_model(loose, "x.toml")
    extra = two_mass_text() + "\n[[body]]\nname = 'spare'\nmass = 1.0\ncg = [0, 0, 0]\n"
    with pytest.raises(ModelError, match="body 'spare': no mount or strut joins it"):
        parse_model(extra, "x.toml")
    no_inertia = parse_model(two_mass_text().replace("inertia = [1.5, 0.8, 2.0, 0, 0, 0]\n", ""), "x.toml")
    system = analyse(no_inertia, [])  # the statics need no inertia
    with pytest.raises(ModelError, match="body 'subframe' inertia: not given"):
        system.mass_matrix()
    with pytest.raises(ModelError, match="strut 's' inertia: is given without the strut's `mass`"):
        parse_model(STRUT.format(mounts="", ms=1, ia=1, it=1, ka=1, kb=1).replace("mass = 1\n", ""), "x.toml")


def test_compiled_engine_carries_every_bodys_weight():
    """The compiled kernels (static step, paper and exact kinematics) carry the subframe's
    weight as well as the powertrain's: on the two-mass system they give the closed form and
    what the numpy engine gives, with no warning."""
    import warnings

    from pms_analytic.model.options import Options
    from pms_analytic.statics.batch import solve_designs

    model = parse_model(two_mass_text(), "sub.toml")
    values = np.zeros((2, 0))
    ka, kb = 4 * K1 * 1e3, 4 * K2 * 1e3
    for kinematics in ("paper", "exact"):
        numpy_res = solve_designs(model, Options(kinematics=kinematics), [], values)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            compiled = solve_designs(model, Options(kinematics=kinematics, engine="compiled"), [], values)
        assert compiled.converged.all() and compiled.static_converged.all()
        assert np.abs(compiled.cg_m - numpy_res.cg_m).max() < 1e-13
        assert np.abs(compiled.force_N - numpy_res.force_N).max() < 1e-8
        assert compiled.cg_m[0, 0, 2] == pytest.approx(-500 * (1 / ka + 1 / kb), rel=1e-9)


def test_mujoco_has_the_subframe_as_a_body_and_the_crosscheck_agrees():
    """The MJCF holds the subframe as a free body of its own with its mass, its bushings in the
    same callback; MuJoCo's settled and Newton answers agree with the exact kinematics."""
    pytest.importorskip("mujoco")
    from pms.checks.statics import crosscheck
    from pms_mujoco.system import build_system

    model = parse_model(two_mass_text(), "sub.toml")
    mj = build_system(model)
    assert mj.body_labels == ("powertrain", "subframe")
    body = mj.body_ids[1]
    assert mj.model.body_mass[body] == pytest.approx(M2) and mj.model.body_gravcomp[body] == 0.0
    cc = crosscheck(model)
    assert cc.all_agree and all(c.agree for c in cc.cases)
    ka, kb = 4 * K1 * 1e3, 4 * K2 * 1e3
    closed = -500e3 * (1 / ka + 1 / kb)  # mm: the series pair under the load case
    assert cc.exact_result.cases[0].cg_translation_mm[2] == pytest.approx(closed, rel=1e-9)
    assert cc.cases[0].newton_cg[0][2] == pytest.approx(closed, rel=1e-9)


def test_frf_keeps_a_strut_mass_and_says_where_the_massless_answer_differs():
    """pms frf keeps a strut with a mass as a body: the x response of the strut model is the
    two-body closed form; the massless answer is said to differ where it does by > 5 %."""
    from pms_analytic.linear.excitation import band, force_excitation
    from pms_analytic.linear.frf_run import run_frf

    system = analyse(strut_model(25.0, ka=300.0, kb=100.0), [])
    run = run_frf(system, None, force_excitation([1.0, 0, 0], band(np.linspace(1.0, 40.0, 40))))
    assert run.notes and all("struts massless" in n for n in run.notes)
    quiet = run_frf(system, None, force_excitation([1.0, 0, 0], band([0.1, 0.2])))
    assert quiet.notes == ()
    # undamped struts, default-damped mounts: check the closed form with the damping off
    lin = replace(run.lin, C=0 * run.lin.C, H=0 * run.lin.H)
    f = np.array([2.0, 9.0, 30.0])
    w = 2 * np.pi * f
    x = solve(lin, f, np.array([1.0, 0, 0, 0, 0, 0])).x
    k0, ka, kb, m1, ms = 100e3, 300e3, 100e3, 100.0, 25.0
    det = (k0 + ka - m1 * w ** 2) * (ka + kb - ms * w ** 2) - ka ** 2
    np.testing.assert_allclose(x[:, 0].real, (ka + kb - ms * w ** 2) / det, rtol=1e-9)


def test_a_subframe_the_mounts_do_not_hold_is_named_as_the_mechanism():
    """Bushings and mounts vertical only, the powertrain held sideways by a mount of its own:
    the subframe turns freely about Zp (and slides in x, y); the error names it, both kinematics."""
    loose = (two_mass_text().replace(ALL, "").replace(ROT, "")
             .replace("translational.u = { linear = 900.0 }\ntranslational.v = { linear = 900.0 }\n", ""))
    loose += ("\n[[mount]]\nname = 'side'\nposition = [0, 0, 100]\ntranslational.u = { linear = 100 }\n"
              f"translational.v = {{ linear = 100 }}\n{ROT}")
    for kinematics in ("paper", "exact"):
        with pytest.raises(ModelError) as e:
            analyse(parse_model(loose, "x.toml"), kinematics=kinematics)
        assert str(e.value) == ("x.toml: mount: body 'subframe' is a mechanism: no mount resists its rotation about "
                                "Zp (the static stiffness matrix is singular)")


def test_mujoco_modes_check_covers_the_subframe_and_a_strut_with_its_own_mass():
    """MuJoCo's linearisation keeps the subframe (and a strut the file gives a mass), condensing
    only the massless struts: its twelve modes agree with the analytic ones within MODES_REL,
    the subframe's vertical mode among them at the two-mass closed form."""
    pytest.importorskip("mujoco")
    from pms.checks.modes import modes_crosscheck
    from pms_analytic.model import tolerances as tol

    check = modes_crosscheck(parse_model(two_mass_text(), "sub.toml"))
    lam, _ = two_mass_vertical(K1, K2)
    high = np.sqrt(lam[1]) / (2 * np.pi)  # the subframe's vertical mode, Hz
    for p in check.points:
        assert p.agree and len(p.mujoco_hz) == 6 and len(p.mujoco_strut_hz) == 6 and len(p.exact_other_hz) == 6
        assert max(p.relative + p.strut_relative) <= tol.MODES_REL
        assert np.min(np.abs(np.array(p.mujoco_strut_hz) - high)) < 1e-6 * high
    # the strut of 25 kg (its own mass in the file) is kept on both sides, not condensed
    heavy = modes_crosscheck(strut_model(25.0, ka=300.0, kb=100.0))
    p = heavy.points[0]
    assert p.agree and len(p.mujoco_strut_hz) == 6 and max(p.relative + p.strut_relative) <= tol.MODES_REL
    ms, k0, ka, kb = 25.0, 100e3, 300e3, 100e3
    K = np.array([[k0 + ka, -ka], [-ka, ka + kb]])
    low = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(np.diag([100.0, ms]), K)).real)[0]) / (2 * np.pi)
    assert np.min(np.abs(np.array(p.mujoco_hz) - low)) < 1e-6 * low  # the two-body x mode, not the massless one


def test_mujoco_frequency_response_check_reaches_the_subframe_modes():
    """The frf check of the two-mass model (default damping) forces MuJoCo at half the lowest
    mode, the one the load moves most and twice the highest of all twelve (the subframe's):
    every amplitude, the bushings' forces into the body among them, within FRF_REL."""
    pytest.importorskip("mujoco")
    from pms.checks.frf import frf_crosscheck
    from pms_analytic.model import tolerances as tol
    from pms_analytic.model.options import Options

    model = parse_model(two_mass_text().replace(UNDAMPED, ""), "sub.toml")
    every = operating_body_modes(analyse(model, [], kinematics="exact"), [None], dynamic=True)[0].frequencies_Hz
    check = frf_crosscheck(model, Options(), np.array([0.2, 0.1, 1.0, 0.01, 0.02, 0.0]))
    assert [r.role for r in check.rows] == ["below the modes", "near mode 3", "above the modes"]
    assert check.rows[0].frequency_Hz == pytest.approx(0.5 * every[0], rel=1e-12)
    assert check.rows[2].frequency_Hz == pytest.approx(2.0 * every[-1], rel=1e-12) and every[-1] > 100.0
    assert check.strut_mass == 0.0  # no strut: nothing is given MuJoCo's strut mass
    for r in check.rows:
        assert r.agree and r.mujoco.settled and max(r.differences.values()) <= tol.FRF_REL
        assert any(q.startswith("b") for q in r.differences)  # the bushings are compared
    assert check.all_agree
