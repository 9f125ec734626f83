"""The model reader: the example reads exactly, and every bad input is one clear line that
names the file, the table and the key; the CLI turns it into exit status 2."""

import math

import numpy as np
import pytest

from pms.cli.main import main
from pms_analytic.model.model import ModelError
from pms_analytic.model.reader import parse_model, read_model

from .conftest import PAPER_MODEL

BASE = """
[model]
name = "small"
gravity = 9.8

[powertrain]
mass = 100.0
cg = [0, 0, 0]
inertia = [5, 4, 6, 0, 0, 0]

[[mount]]
name = "left"
position = [0, 300, 100]
orientation = { direction_angles = [[0, 90, 90], [90, 0, 90], [90, 90, 0]] }
translational.u = { stiffness = [500, 250, 70, 250, 500], tuning = [-8, -3, 3, 8] }
translational.v = { linear = 100 }
translational.w = { stiffness = [800, 300, 200, 300, 800], tuning = [-14, -9, 2, 5] }
rotational.u = { linear = 1 }

[[mount]]
name = "right"
position = [0, -300, 100]
translational.u = { linear = 100 }
translational.v = { linear = 100 }
translational.w = { points = [[-10, -3000], [0, 0], [10, 2500]] }

[[mount]]
name = "rear"
position = [400, 0, -50]
orientation = { matrix = [[1, 0, 0], [0, 1, 0], [0, 0, 1]] }
translational.u = { linear = 100 }
translational.v = { linear = 100 }
translational.w = { linear = 100 }

[[strut]]
name = "rod"
mount1 = { position = [-300, 0, 0], translational = { u = { linear = 1000 } } }
mount2 = { position = [-450, 0, 0], translational = { u = { linear = 500 } } }
simplified = { translational = { u = { linear = 300 } } }

[[load_case]]
name = "bump"
force = [0, 0, 2943]
"""


def read(text, name="m.toml"):
    return parse_model(text, name)


def test_base_model_reads():
    m = read(BASE)
    assert [x.name for x in m.mounts] == ["left", "right", "rear"]
    assert m.struts[0].simplified.position.tolist() == m.struts[0].mount1.position.tolist()
    assert m.powertrain.inertia[0, 0] == 5.0
    # SI inside: 500 N/mm = 5e5 N/m, 8 mm = 8e-3 m, 1 N m/deg = 57.29... N m/rad; a unit
    # conversion is one multiplication: exact to its round-off (a few 1e-16)
    assert m.mounts[0].translational[0].slopes[0] == pytest.approx(5e5, rel=1e-15)
    assert m.mounts[0].translational[0].breakpoints[3] == pytest.approx(8e-3, rel=1e-15)
    assert m.mounts[0].rotational[0].slopes[0] == pytest.approx(180 / math.pi, rel=1e-15)


def test_paper_model_reads_as_written():
    m = read_model(PAPER_MODEL)
    assert m.gravity == 9.8 and m.powertrain.mass == 66.48
    assert [c.name for c in m.load_cases] == ["typical1", "typical2", "lateral", "vertical",
                                              "longitudinal_impact", "large_torque"]
    assert m.struts[0].simplified.translational[1].slopes == (15000.0,)
    assert np.allclose(m.mounts[0].orientation, np.eye(3), atol=1e-15)


def test_subtable_style_is_the_same_data():
    inline = read(BASE)
    sub = read(BASE.replace(
        'translational.u = { stiffness = [500, 250, 70, 250, 500], tuning = [-8, -3, 3, 8] }',
        '[mount.translational.u]\nstiffness = [500, 250, 70, 250, 500]\ntuning = [-8, -3, 3, 8]\n[mount.translational.v]\nlinear = 100\n'
        '[mount.translational.w]\nstiffness = [800, 300, 200, 300, 800]\ntuning = [-14, -9, 2, 5]\n[mount.rotational.u]\nlinear = 1\n#',
    ).replace('translational.v = { linear = 100 }\ntranslational.w = { stiffness = [800, 300, 200, 300, 800], tuning = [-14, -9, 2, 5] }\nrotational.u = { linear = 1 }\n', '', 1))
    assert sub.mounts[0].translational == inline.mounts[0].translational
    assert sub.mounts[0].rotational == inline.mounts[0].rotational


BAD = [
    # (replace this, with this, the message must contain all of these)
    ("tuning = [-14, -9, 2, 5]", "tuning = [-14, -9, 5, 2]", ["m.toml", "mount 'left' translational.w", "tuning points must increase", "[-14, -9, 5, 2]"]),
    ("tuning = [-8, -3, 3, 8]", "tuning = [-8, 1, 3, 8]", ["mount 'left' translational.u", "b <= 0 <= c"]),
    ("stiffness = [500, 250, 70, 250, 500]", "stiffness = [500, -250, 70, 250, 500]", ["translational.u.stiffness", "must not be negative"]),
    ("stiffness = [500, 250, 70, 250, 500]", "stiffness = [500, 250, 70]", ["translational.u.stiffness", "list of 5 numbers"]),
    ("mass = 100.0", "mass = 0", ["powertrain.mass", "must be positive"]),
    ("mass = 100.0", "mass = -3", ["powertrain.mass", "must be positive"]),
    ("mass = 100.0", 'mass = "heavy"', ["powertrain.mass", "must be a number", "'heavy'"]),
    ("mass = 100.0", "mass = nan", ["powertrain.mass", "finite"]),
    ("cg = [0, 0, 0]", "cg = [0, inf, 0]", ["powertrain.cg[1]", "finite"]),
    ("cg = [0, 0, 0]", "cg = [0, 0]", ["powertrain.cg", "list of 3 numbers"]),
    ("mass = 100.0\n", "mass = 100.0\nmas = 3\n", ["powertrain.mas", "unknown key", "did you mean 'mass'"]),
    ("name = \"left\"\n", "name = \"left\"\nstifness = 3\n", ["mount 'left' stifness", "unknown key"]),
    ("translational.v = { linear = 100 }\ntranslational.w = { stiffness", "translational.vv = { linear = 100 }\ntranslational.w = { stiffness", ["mount 'left' translational.vv", "unknown key"]),
    ("inertia = [5, 4, 6, 0, 0, 0]", "inertia = [5, 4, -6, 0, 0, 0]", ["powertrain.inertia", "positive definite"]),
    ("inertia = [5, 4, 6, 0, 0, 0]", "inertia = [1, 1, 6, 0, 0, 0]", ["powertrain.inertia", "triangle inequality"]),
    ("[[0, 90, 90], [90, 0, 90], [90, 90, 0]]", "[[0, 90, 90], [90, 0, 90], [90, 80, 0]]", ["mount 'left' orientation.direction_angles", "orthonormal"]),
    ("[[0, 90, 90], [90, 0, 90], [90, 90, 0]]", "[[0, 90, 90], [90, 0, 90], [90, 90, 180]]", ["mount 'left' orientation.direction_angles", "right-handed"]),
    ("matrix = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]", "matrix = [[1, 0, 0], [0, 1, 0], [0, 0, 2]]", ["mount 'rear' orientation.matrix", "orthonormal"]),
    ('name = "right"', 'name = "left"', ["mount 'left'", "duplicate"]),
    ('name = "bump"', 'name = ""', ["load_case[0].name", "non-empty string"]),
    ('[[load_case]]\nname = "bump"', '[[load_case]]\ndescription = "x"', ["load_case[0].name", "required key is missing"]),
    ("force = [0, 0, 2943]", "force = [0, 0, true]", ["load_case 'bump' force[2]", "must be a number", "true"]),
    ('mount2 = { position = [-450, 0, 0]', 'mount2 = { position = [-300, 0, 0]', ["strut 'rod' mount2.position", "coincides"]),
    ("[[-10, -3000], [0, 0], [10, 2500]]", "[[-10, -3000], [1, 100], [10, 2500]]", ["mount 'right' translational.w.points", "origin"]),
    ("[[-10, -3000], [0, 0], [10, 2500]]", "[[-10, -3000], [0, 0], [-1, 2500]]", ["translational.w.points", "a loop (a rising and a falling branch), not one curve"]),
    ("[[-10, -3000], [0, 0], [10, 2500]]", "[[-10, 3000], [0, 0], [10, 2500]]", ["translational.w.points", "negative stiffness"]),
    ("translational.v = { linear = 100 }\ntranslational.w = { points", "translational.v = { linear = 100, tuning = [1, 2, 3, 4] }\ntranslational.w = { points", ["mount 'right' translational.v.tuning", "goes only with"]),
    ("gravity = 9.8", "gravity = 0", ["model.gravity", "must be positive"]),
    ('position = [400, 0, -50]', 'position = [400, 0, -50]\nposition2 = 1', ["mount 'rear' position2", "did you mean 'position'"]),
    ("[powertrain]", "[powertrain]\n[powertrain.extra]", ["m.toml", "powertrain.extra"]),
    ("mass = 100.0", "mass = 100.0 kg", ["m.toml", "malformed TOML", "line"]),
]


@pytest.mark.parametrize("old, new, parts", BAD, ids=[b[2][-1][:40] for b in BAD])
def test_bad_input_is_one_clear_line(old, new, parts):
    assert old in BASE
    with pytest.raises(ModelError) as err:
        read(BASE.replace(old, new, 1))
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith("m.toml: ")
    for p in parts:
        assert p in msg, msg


def test_missing_required_keys():
    with pytest.raises(ModelError, match=r"m.toml: mount 'left' position: required key is missing"):
        read(BASE.replace('position = [0, 300, 100]\n', '', 1))
    with pytest.raises(ModelError, match=r"m.toml: powertrain.cg: required key is missing"):
        read(BASE.replace('cg = [0, 0, 0]\n', '', 1))


def test_cli_reports_bad_file_with_exit_2(tmp_path, capsys):
    f = tmp_path / "bad.toml"
    f.write_text(BASE.replace("mass = 100.0", "mass = -1"))
    assert main(["solve", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.toml: powertrain.mass: must be positive, got -1" in err
    assert "Traceback" not in err


def test_cli_unknown_case_and_missing_file(tmp_path, capsys):
    assert main(["solve", str(PAPER_MODEL), "--case", "nope"]) == 2
    assert "no load case 'nope'" in capsys.readouterr().err
    assert main(["solve", str(tmp_path / "none.toml")]) == 2
    assert "cannot read the file" in capsys.readouterr().err


def test_cli_usage_error_is_one_line(capsys):
    assert main(["solve", str(PAPER_MODEL), "--strut", "bogus"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "invalid choice" in err


def test_rotational_set_with_simplified_is_refused(capsys):
    assert main(["solve", str(PAPER_MODEL), "--strut", "simplified", "--rotational", "all"]) == 2
    assert "does not apply to the simplified" in capsys.readouterr().err


def test_mechanism_of_the_powertrain_names_the_free_direction():
    # three mounts with only vertical stiffness: nothing resists Xp, Yp or rotation about Zp
    text = BASE
    for d in ("u", "v"):
        text = text.replace(f"translational.{d} = {{ linear = 100 }}\n", "")
    text = text.replace("translational.u = { stiffness = [500, 250, 70, 250, 500], tuning = [-8, -3, 3, 8] }\n", "")
    text = text.replace("translational.v = { linear = 100 }\n", "")
    text = text.replace("rotational.u = { linear = 1 }\n", "")
    text = text[: text.index("[[strut]]")] + text[text.index("[[load_case]]"):]
    from pms_analytic.statics.analysis import analyse
    with pytest.raises(ModelError, match=r"m.toml: mount: the powertrain is a mechanism: no mount resists its (translation along Xp|translation along Yp|rotation about Zp)"):
        analyse(read(text))


@pytest.mark.parametrize("kinematics", ["paper", "exact"])
def test_static_deflection_outside_the_linear_range_is_carried_on_the_curve(kinematics):
    """A soft vertical linear range that the dead weight overruns: once an error, now the
    static step carries the weight on the curve (docs/method.md 7.1); the static state is an
    equilibrium on the curves and the load case a verified one."""
    text = BASE.replace("stiffness = [800, 300, 200, 300, 800], tuning = [-14, -9, 2, 5]",
                        "stiffness = [800, 300, 200, 300, 800], tuning = [-4, -0.1, 2, 5]")
    from pms_analytic.statics.analysis import analyse
    from pms_analytic.model.curves import five_range

    from .equilibrium import assert_verified

    model = read(text)
    res = analyse(model, kinematics=kinematics)
    st = res.static
    assert st.converged and st.max_residual < 1e-6 and st.iterations > 0 and not st.warnings
    left = st.mount("left")
    w = left.deflection_mm[2]
    assert -4 < w < -0.1 and left.range_translational[2] == 2  # beyond b: range 2, not 3
    # the static force is the curve's at that deflection (not k3 times it)
    on_curve = five_range((800, 300, 200, 300, 800), (-4, -0.1, 2, 5)).force(w)
    assert -left.force_N[2] == pytest.approx(on_curve, rel=1e-12)
    # the static reactions (at their Table 2 arms) carry the weight: forces and moments
    weight = np.array([0.0, 0.0, -model.powertrain.mass * model.gravity])
    arms = {m.name: m.position - model.powertrain.cg for m in model.mounts}
    arms["rod/mount1"] = model.struts[0].mount1.position - model.powertrain.cg
    total_f = weight + sum(np.array(st.mount(n).force_N) for n in arms)
    total_m = sum(np.cross(r, st.mount(n).force_N) + np.array(st.mount(n).moment_Nm) for n, r in arms.items())
    assert np.abs(total_f).max() < 1e-6 and np.abs(total_m).max() < 1e-6
    for case in res.cases:
        assert case.converged
        assert_verified(model, res, case)
