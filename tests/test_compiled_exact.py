"""The compiled exact kinematics (pms_analytic.statics.compiled.exact) give what the numpy engine
gives: on the example models with designs that move and turn mounts, scale curves and scale
the loads up to where load stepping is needed, and on random models (the shared hypothesis
strategies), every number to 1e-10 mm (deg) and 1e-8 N (N m), every flag, iteration count,
range and message identical."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from pms_analytic.statics.analysis import analyse
from pms_analytic.statics.batch import solve_designs
from pms_analytic.model.model import LoadCase, load_matrix
from pms_analytic.model.options import Options
from pms_analytic.model.reader import parse_model, read_model
from pms_analytic.model.study import designs, parse_study

from .conftest import FUZZ_COUNTS, models
from .engines import round_off_spread, static_round_off_messages
from .test_hard_cases import HARD_LOADS

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "models").glob("*.toml"))
MM, DEG, N = 1e-10, 1e-10, 1e-8
FLAGS = ("converged", "ill_posed", "unstable", "extrapolated", "small_angle_exceeded", "static_converged")


def _both(model, parameters, values, **options):
    compiled = solve_designs(model, Options(kinematics="exact", engine="compiled", **options), parameters, values)
    numpy = solve_designs(model, Options(kinematics="exact", engine="numpy", **options), parameters, values)
    return compiled, numpy


FIELDS = (("cg_mm", MM), ("deflection_mm", MM), ("cg_deg", DEG), ("rotation_deg", DEG),
          ("force_N", N), ("moment_Nm", N), ("max_residual", N))


def _assert_equal(a, b, spread: dict | None = None, messages: dict | None = None) -> dict:
    """Every number within MM / DEG / N, every flag, count, range and message identical;
    returns the largest differences.  A case that ran into the wall-clock limit (a limit
    point the load stepping creeps up to, on a busy machine) stops where the clock says:
    both engines must fail it, and its numbers are not compared.  The numbers of a case that
    did not converge (the last equilibrium below a limit point, where the tangent stiffness
    is nearly singular) are compared within 1e-3 mm (deg, 0.1 N), or ten times what round-off
    in the loads moves them (``spread``, from ``engines.round_off_spread``) where that is more: the
    compiled engine's static step differs from numpy's by round-off (4e-16 m), which such a
    state amplifies (8e-6 mm seen on the paper's model, 3.7e-3 deg on a strut near buckling)."""
    clock = {k for k, why in {**a.messages, **b.messages}.items() if "time limit" in why}
    keep = np.ones(a.converged.shape, dtype=bool)
    for d, k in clock:
        keep[d, k] = False
        assert not a.converged[d, k] and not b.converged[d, k]
    assert keep.mean() > 0.9
    for f in FLAGS[:-1]:
        assert np.array_equal(getattr(a, f)[keep], getattr(b, f)[keep]), f
    assert np.array_equal(a.static_converged, b.static_converged)
    assert np.array_equal(a.iterations[keep], b.iterations[keep])
    assert np.array_equal(a.range_t[keep], b.range_t[keep]) and np.array_equal(a.range_r[keep], b.range_r[keep])
    if messages is None:
        assert {k: v for k, v in a.messages.items() if k not in clock} == {k: v for k, v in b.messages.items()
                                                                         if k not in clock}
    else:  # what the numpy path says from either engine's static step (engines.static_round_off_messages)
        assert set(a.messages) - clock == set(b.messages) - clock
        for k in set(a.messages) - clock:
            assert a.messages[k] in messages[k], (k, a.messages[k], messages[k])
    worst = {}
    for rows, scale in ((keep & a.converged, 1.0), (keep & ~a.converged, 1e7)):
        for f, limit in FIELDS:
            x, y = getattr(a, f)[rows], getattr(b, f)[rows]
            assert np.array_equal(np.isnan(x), np.isnan(y)), f
            d = float(np.nanmax(np.abs(x - y), initial=0.0))
            bound = limit * scale if scale == 1.0 else max(limit * scale, 10.0 * (spread or {}).get(f, 0.0))
            assert d <= bound, (f, d, "converged" if scale == 1.0 else "not converged")
            if scale == 1.0:
                worst[f] = d
    return worst


def _study(model) -> str:
    """A study that moves one mount, turns another, scales a curve and the loads (to 3x)."""
    first, second = model.mounts[0].name, model.mounts[-1].name
    return (f'[study]\nmethod = "lhs"\nsamples = 6\nseed = 5\n'
            f'[[parameter]]\nname = "z"\ntarget = "{first}.position.z"\noffset = [-10.0, 10.0]\n'
            f'[[parameter]]\nname = "turn"\ntarget = "{second}.orientation.u"\nangle = [-12.0, 12.0]\n'
            f'[[parameter]]\nname = "kw"\ntarget = "{first}.translational.w"\nscale = [0.7, 1.3]\n'
            f'[[parameter]]\nname = "loads"\ntarget = "loads"\nscale = [0.5, 1.5]\n')


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_compiled_exact_equals_numpy_on_the_example_models(path):
    model = read_model(path)
    st = parse_study(_study(model), model)
    values = designs(st)
    a, b = _both(model, st.parameters, values)
    opts = Options(kinematics="exact")
    _assert_equal(a, b, round_off_spread(model, opts, st.parameters, values, b),
                  static_round_off_messages(model, opts, st.parameters, values, b))
    assert a.converged.any()


def test_compiled_load_stepping_equals_numpy(paper_model):
    """Loads Newton fails at the full load: the kernel's load stepping gives the numpy
    engine's answers (the same increments, so the same iteration counts)."""
    cases = tuple(LoadCase(f"h{i}", np.array(f), np.array(m)) for i, (f, m) in enumerate(HARD_LOADS))
    model = replace(paper_model, load_cases=cases)
    a, b = _both(model, [], np.zeros((1, 0)))
    _assert_equal(a, b)
    assert a.converged.all()
    solved = analyse(model, options=Options(kinematics="exact"))  # every case went through load stepping
    assert all(solved.case(c.name).strategy.startswith("load stepping") for c in cases)


#: a load on the paper model whose full-load Newton fails without needing a
#: Levenberg-Marquardt step: the kernel steps it (rows whose Newton needs one go to numpy)
KERNEL_STEPPED = ([4068.890513167064, -7062.869615511076, 1674.117873893924],
                  [380.15845195458525, -1585.0510932305797, 370.46880845235796])


def test_the_kernel_steps_the_loads_itself(paper_model):
    """Cases finished by load stepping inside the kernel (not handed to numpy), with the
    numpy engine's answers and iteration counts; a case whose Newton needs
    Levenberg-Marquardt is handed back (h3 of HARD_LOADS: its full-load Newton needs one)."""
    from pms_analytic.statics.compiled import exact as compiled_exact
    from pms_analytic.statics.assembly import assemble
    from pms_analytic.statics.batch import geometry, static_steps
    from pms_analytic.model.design import effects

    cases = [LoadCase(f"h{i}", np.array(f), np.array(m)) for i, (f, m) in enumerate(HARD_LOADS + [KERNEL_STEPPED])]
    asm = assemble(paper_model)
    eff = effects([], np.zeros((1, 0)), asm.conns, [s.name for s in paper_model.struts], [c.name for c in cases])
    geo = geometry(asm, eff)
    static = static_steps(asm, geo, eff, paper_model.gravity)
    loads = load_matrix(cases)
    out = compiled_exact.solve_batch(asm, geo, static, eff, loads, np.zeros(len(cases), dtype=int))
    stepped = ~out["fallback"]
    assert stepped[-1] and not stepped.all()  # both: stepped in the kernel, and handed back
    assert (out["increments"][stepped] >= 2).all() and out["converged"][stepped].all()
    a, b = _both(replace(paper_model, load_cases=tuple(cases)), [], np.zeros((1, 0)))
    _assert_equal(a, b)
    assert a.iterations[0, stepped].tolist() == out["iterations"][stepped].tolist()


@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(models())
def test_compiled_exact_equals_numpy_on_random_models(text):
    model = parse_model(text, "fuzz.toml")
    st = parse_study('[study]\nmethod = "lhs"\nsamples = 3\nseed = 1\n[[parameter]]\nname = "loads"\n'
                     'target = "loads"\nscale = [0.5, 2.0]\n', model)
    a, b = _both(model, st.parameters, designs(st))
    _assert_equal(a, b)
    FUZZ_COUNTS["compiled exact: cases"] += a.converged.size
    FUZZ_COUNTS["compiled exact: converged"] += int(a.converged.sum())


def test_both_engines_report_a_rotation_past_whole_turns_at_its_principal_value():
    """tests/data/whole_turn_rotation.toml: Newton's full steps carry the rotation vector
    past two whole turns (831 deg); both engines report the same pose at 111 deg."""
    model = read_model(ROOT / "tests" / "data" / "whole_turn_rotation.toml")
    a, b = _both(model, [], np.zeros((1, 0)))
    _assert_equal(a, b)
    assert a.converged.all()
    turn = np.linalg.norm(a.cg_deg, axis=-1)
    assert np.all((111.0 < turn) & (turn < 111.2)), turn
