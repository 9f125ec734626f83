"""A mount with the ground on its side A (``between = ["ground", "powertrain"]``).

Swapping a mount's sides flips the sign of its deflection, so the paper's mount with its
sides swapped and its curves mirrored (F'(x) = -F(-x): the tuning points negated and
reversed) is the same spring: in the paper kinematics (a fixed LCS) every answer is the
same to round-off.  In the exact kinematics the LCS turns with side B, here the powertrain,
so the preload's direction turns with it: the answers differ to first order in the rotation
(measured: 0.0028 mm at 1 % of the loads, 0.51 mm at the full loads, CG up to 12 mm), never
by tens of millimetres.  (The ground's arm was taken from the last body's CG: the exact
kinematics then moved the powertrain 74 mm to find an equilibrium, and needed 25-42 Newton
iterations from the dead weight's.)
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from pms_analytic.model.options import Options
from pms_analytic.model.reader import parse_model
from pms_analytic.statics.analysis import analyse
from pms_analytic.statics.assembly import assemble
from tests.conftest import PAPER_MODEL, run_pms

AS_IS = PAPER_MODEL.read_text(encoding="utf-8")
W = "translational.w = { stiffness = [800, 300, 60, 300, 800], tuning = [-14, -9, 2, 5] }"
MIRRORED_W = "translational.w = { stiffness = [800, 300, 60, 300, 800], tuning = [-5, -2, 9, 14] }"
REVERSED = AS_IS.replace('name = "engine"\n', 'name = "engine"\nbetween = ["ground", "powertrain"]\n', 1).replace(
    W, MIRRORED_W, 1)  # u and v are symmetric already


def _models(load_scale: float = 1.0):
    def scaled(m):
        return replace(m, load_cases=tuple(replace(c, force=c.force * load_scale, moment=c.moment * load_scale)
                                           for c in m.load_cases))

    return scaled(parse_model(AS_IS, "as_is.toml")), scaled(parse_model(REVERSED, "reversed.toml"))


def _largest(a, b, field: str) -> float:
    return max(float(np.max(np.abs(np.subtract(getattr(x, field), getattr(y, field))))) for x, y in zip(a.cases, b.cases))


def test_the_ground_on_side_a_has_its_arm_from_the_world_origin():
    a, b = _models()
    asm = assemble(b)
    engine = [c.name for c in asm.conns].index("engine")
    assert asm.body_a[engine] == -1 and asm.body_b[engine] == 0
    assert np.array_equal(asm.arm_a[engine], asm.conns[engine].position)  # the world position of the mount point
    assert np.array_equal(asm.arm_b[engine], assemble(a).arm_a[engine])  # from the powertrain's CG, as before


def test_paper_kinematics_gives_the_same_answers_with_the_sides_swapped_and_the_curve_mirrored():
    a, b = (analyse(m, options=Options(kinematics="paper")) for m in _models())
    assert REVERSED != AS_IS and all(c.converged for c in (*a.cases, *b.cases))
    assert _largest(a, b, "cg_translation_mm") <= 1e-9
    assert _largest(a, b, "cg_rotation_deg") <= 1e-9
    for x, y in zip(a.cases, b.cases):  # the swapped mount's own deflection and force change sign
        for m, n in zip(x.mounts, y.mounts):
            sign = -1.0 if m.name == "engine" else 1.0
            assert np.max(np.abs(np.subtract(m.force_N, sign * np.array(n.force_N)))) <= 1e-6, (x.name, m.name)
            assert np.max(np.abs(np.subtract(m.deflection_mm, sign * np.array(n.deflection_mm)))) <= 1e-9


@pytest.mark.parametrize("load_scale, bound_mm", [(1.0, 1.0), (0.01, 0.01)])
def test_exact_kinematics_differs_only_by_the_turning_lcs(load_scale, bound_mm):
    a, b = (analyse(m, options=Options(kinematics="exact")) for m in _models(load_scale))
    assert all(c.converged for c in (*a.cases, *b.cases))
    assert _largest(a, b, "cg_translation_mm") <= bound_mm
    assert [c.iterations for c in a.cases] == pytest.approx([c.iterations for c in b.cases], abs=2)


def test_the_dead_weight_is_the_exact_kinematics_equilibrium_too():
    """At x = 0 (the static step's answer) the exact residual balances: no iteration."""
    _, b = _models()
    zero = replace(b, load_cases=(replace(b.load_cases[0], name="dead", force=0.0 * b.load_cases[0].force,
                                          moment=0.0 * b.load_cases[0].moment),))
    res = analyse(zero, options=Options(kinematics="exact"))
    assert res.cases[0].converged and res.cases[0].iterations == 0
    assert max(abs(v) for v in res.cases[0].cg_translation_mm) <= 1e-9


def test_the_mujoco_model_refuses_the_ground_on_side_a_in_one_line(tmp_path):
    """The MuJoCo side (its sites and mount callback) takes the ground on side B only: one
    line naming the file and the mount, exit status 2, no file written."""
    path = tmp_path / "reversed.toml"
    path.write_text(REVERSED, encoding="utf-8")
    rc, out, err = run_pms("mjcf", path, "-o", tmp_path / "m.xml")
    assert rc == 2 and out == "" and not (tmp_path / "m.xml").exists()
    assert err == (f"error: {path}: mount 'engine': between = [\"ground\", ...]: the MuJoCo model takes the ground "
                   "on side B only: swap the sides and mirror the curves\n")
