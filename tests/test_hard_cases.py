"""Systems that are hard to solve: either a converged, verified equilibrium or a clear
failure (converged false, the residual and what was tried, exit 3), and never a hang."""

import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pms_analytic.model import tolerances as tol
from pms_analytic.statics.analysis import analyse
from pms.cli.main import main
from pms_analytic.model.model import LoadCase
from pms_analytic.model.reader import parse_model, read_model

from .equilibrium import ROUND_OFF_N, assert_verified

DATA = Path(__file__).parent / "data"

SMALL = """
[powertrain]
mass = 100.0
cg = [0, 0, 0]

[[mount]]
name = "left"
position = [0, 300, 100]
translational.u = { stiffness = [K1, 250, 100, 250, K5], tuning = [-8, -3, 3, 8] }
translational.v = { stiffness = [500, 250, 100, 250, 500], tuning = [-8, V_B, V_C, 8] }
translational.w = { stiffness = [800, 300, 200, 300, 800], tuning = [-14, -9, 2, 5] }

[[mount]]
name = "right"
position = [0, -300, 100]
translational.u = { stiffness = [K1, 250, 100, 250, K5], tuning = [-8, -3, 3, 8] }
translational.v = { stiffness = [500, 250, 100, 250, 500], tuning = [-8, V_B, V_C, 8] }
translational.w = { stiffness = [800, 300, 200, 300, 800], tuning = [-14, -9, 2, 5] }

[[mount]]
name = "rear"
position = [400, 0, -50]
translational.u = { stiffness = [K1, 250, 100, 250, K5], tuning = [-8, -3, 3, 8] }
translational.v = { linear = 100 }
translational.w = { linear = 100 }

[[load_case]]
name = "load"
force = [FX, FY, 0]
"""


def small(fx=0.0, fy=0.0, v_b=-3.0, v_c=3.0, k1=500.0, k5=500.0):
    text = SMALL
    for key, val in (("FX", fx), ("FY", fy), ("V_B", v_b), ("V_C", v_c), ("K1", k1), ("K5", k5)):
        text = text.replace(key, repr(float(val)))
    return parse_model(text, "small.toml")


def _assert_verified_or_clear(model, res):
    for c in res.cases:
        if c.converged:
            assert_verified(model, res, c)  # balance, curves and compatibility, re-checked
        else:
            assert c.message and any(w.startswith("NOT CONVERGED") for w in c.warnings)


@pytest.mark.parametrize("kinematics", ["paper", "exact"])
@pytest.mark.parametrize("factor", [10.0, 100.0])
def test_loads_far_past_the_last_tuning_point(paper_model, kinematics, factor):
    big = replace(paper_model, load_cases=tuple(replace(c, force=c.force * factor, moment=c.moment * factor)
                                                for c in paper_model.load_cases))
    t0 = time.perf_counter()
    res = analyse(big, kinematics=kinematics)
    assert time.perf_counter() - t0 < 2 * len(big.load_cases) * tol.MAX_SOLVE_SECONDS
    _assert_verified_or_clear(big, res)
    assert any(5 in m.range_translational or 1 in m.range_translational for c in res.cases for m in c.mounts)
    if factor == 10.0 and kinematics == "paper":  # stiff end ranges: an equilibrium to find
        assert all(c.converged for c in res.cases)
    # (exact, 10x: at 110 g the strut, 50 kN in compression, buckles sideways at about 0.73 of
    # the longitudinal impact, a limit point; the case fails and says where)
    if kinematics == "paper":  # far outside the small-angle range: flagged, never quietly
        for c in res.cases:
            if c.converged and max(abs(v) for v in c.cg_rotation_deg) > tol.SMALL_ANGLE_LIMIT_DEG:
                assert any("beyond the small-angle range" in w for w in c.warnings)


@pytest.mark.parametrize("v_b, v_c", [(0.0, 3.0), (-3.0, 0.0)])
@pytest.mark.parametrize("fy", [500.0, -500.0])
def test_breakpoint_at_the_start_point(v_b, v_c, fy):
    """The v curves have a breakpoint exactly at the static deflection (zero by symmetry):
    the load step starts on a kink, in either direction."""
    m = small(fy=fy, v_b=v_b, v_c=v_c)
    for kin in ("paper", "exact"):
        for method in ("newton", "range-iteration"):
            res = analyse(m, kinematics=kin, method=method)
            # on the kink: the static v deflection is zero by symmetry, to the round-off of
            # the static solve (a sag of some 10 mm with a relative error of a few 1e-16)
            assert res.static.mount("left").deflection_mm[1] == pytest.approx(0.0, abs=1e-12)
            assert all(c.converged for c in res.cases)
            _assert_verified_or_clear(m, res)


def test_a_load_no_mount_can_carry_fails_clearly_and_quickly(capsys, tmp_path):
    """Beyond their end stops the u curves have no stiffness (k1 = k5 = 0) and only they
    resist Xp: each carries 100 * 3 + 250 * 5 = 1550 N at most, so a longitudinal load of
    1e5 N has no equilibrium (in the paper kinematics, which cannot turn the body out of the
    way): whatever the last state, at least 1e5 - 3 * 1550 N are unbalanced along Xp."""
    m = small(fx=1e5, k1=0.0, k5=0.0)
    t0 = time.perf_counter()
    res = analyse(m)
    assert time.perf_counter() - t0 < 2 * tol.MAX_SOLVE_SECONDS
    c = res.cases[0]
    assert not c.converged
    assert c.max_residual >= 1e5 - 3 * 1550.0 and "load stepping stalled" in c.message
    assert all(abs(mt.force_N[0]) <= 1550.0 + ROUND_OFF_N for mt in c.mounts)
    f = tmp_path / "sat.toml"
    f.write_text(SMALL.replace("FX", "1e5").replace("FY", "0.0").replace("V_B", "-3.0").replace("V_C", "3.0")
                 .replace("K1", "0.0").replace("K5", "0.0"))
    assert main(["solve", str(f), "--format", "json"]) == 3
    assert '"converged": false' in capsys.readouterr().out


def test_zero_stiffness_ranges_inside_the_travel_still_solve():
    """k1 = k5 = 0 outside the end stops but a load the stops can carry: converges."""
    m = small(fx=1000.0, k1=0.0, k5=0.0)
    res = analyse(m)
    assert res.cases[0].converged
    _assert_verified_or_clear(m, res)


@pytest.mark.parametrize("kinematics", ["paper", "exact"])
def test_snap_through_strut_converges_or_fails_clearly(kinematics):
    model = read_model(DATA / "snap_through_strut.toml")
    t0 = time.perf_counter()
    res = analyse(model, ["reverse_max", "drive_max"], kinematics=kinematics)
    assert time.perf_counter() - t0 < 4 * tol.MAX_SOLVE_SECONDS
    _assert_verified_or_clear(model, res)


def test_weight_only_case_is_the_static_equilibrium(paper_model):
    still = replace(paper_model, load_cases=(LoadCase("still", np.zeros(3), np.zeros(3)),))
    for kin in ("paper", "exact"):
        c = analyse(still, kinematics=kin).cases[0]
        assert c.converged and c.iterations == 0 and c.cg_translation_mm == (0.0, 0.0, 0.0)


#: loads (N, N m) on the paper model that Newton fails at the full load in exact kinematics
#: and load stepping solves (in 3 to 6 increments)
HARD_LOADS = [([335.9, -5891.8, 6907.7], [286.9, -1983.2, 1095.5]), ([6743.0, -6143.0, 4032.0], [-98.7, -1487.2, -538.1]),
              ([7091.2, 4115.3, 2475.7], [-925.4, -1239.7, -1648.8]), ([4737.8, -1473.7, 5238.4], [980.5, -1201.5, -1668.2])]


def _stepped_together_and_alone(model, kinematics):
    from pms_analytic.statics.analysis import case_kinematics
    from pms_analytic.statics.assembly import assemble
    from pms_analytic.statics.newton import load_stepping, load_stepping_rows, newton

    asm = assemble(model)
    kin = case_kinematics(asm, list(model.load_cases), kinematics)
    x0 = np.zeros((len(model.load_cases), asm.n))
    hard = np.array([i for i, o in enumerate(newton(kin, x0)) if not o.converged])
    assert len(hard) == len(model.load_cases)
    together = load_stepping_rows(kin, x0[hard], hard)
    assert np.array_equal(kin.ext.scale, np.ones(len(hard)))  # every full load restored
    alone = [load_stepping(kin, x0[i], int(i)) for i in hard]
    for a, b in zip(together, alone):
        assert (a.converged, a.iterations, a.message, a.strategy) == (b.converged, b.iterations, b.message, b.strategy)
        assert np.abs(a.x - b.x).max() <= 1e-12  # m and rad: the same steps, to round-off
    return together


def test_load_stepping_on_a_batch_gives_each_case_what_it_gets_alone(paper_model, monkeypatch):
    """The cases Newton fails at the full load stepped all at once, each with its own load
    factor, increment and stop, against each stepped alone: the same states, iterations,
    convergence, messages and increments; on the paper model (exact kinematics: every case
    converges, in different numbers of increments) and on loads no mount can carry (each
    stalls at its own load factor).  The wall-clock limit is lifted: where a busy machine
    reaches it is not what is compared."""
    monkeypatch.setattr(tol, "MAX_SOLVE_SECONDS", 600.0)
    cases = tuple(LoadCase(f"h{i}", np.array(f), np.array(m)) for i, (f, m) in enumerate(HARD_LOADS))
    outs = _stepped_together_and_alone(replace(paper_model, load_cases=cases), "exact")
    assert all(o.converged for o in outs) and len({o.strategy for o in outs}) > 1
    m = small(fx=1e5, k1=0.0, k5=0.0)
    stall = replace(m, load_cases=(m.load_cases[0], replace(m.load_cases[0], name="less", force=np.array([8e3, 0, 0]))))
    outs = _stepped_together_and_alone(stall, "paper")
    assert not any(o.converged for o in outs) and outs[0].message != outs[1].message
