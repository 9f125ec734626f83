"""Property-based tests: random valid models (2 to 6 mounts, 0 to 2 struts, random
orientations and curves) and loads, written as TOML and read back.  Whatever the solver
calls converged must balance by the independent check in ``equilibrium``; a case that does
not converge must say so clearly; newton and range-iteration agree where both converge.
The counts are collected in FUZZ_COUNTS and printed at the end of the session."""

from __future__ import annotations

import math
import os
from collections import Counter

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from pms_analytic.analysis import analyse
from pms_analytic.model import ModelError
from pms_analytic.reader import parse_model

from .equilibrium import imbalance

FUZZ_COUNTS: Counter = Counter()
CHECK_TOL = 1e-5  #: independent re-check of a converged answer, N and N m (solver: 1e-6)
AGREE_MM = 1e-4  #: newton and range-iteration, where both converge


def _fmt(v) -> str:
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"


@st.composite
def curves(draw, k_lo, k_hi, t_lo, t_hi):
    """A TOML curve: five-range, linear or tabulated."""
    kind = draw(st.sampled_from(["five", "five", "linear", "points"]))
    k3 = draw(st.floats(k_lo, k_hi))
    if kind == "linear":
        return f"{{ linear = {k3!r} }}"
    b = -draw(st.floats(t_lo, t_hi))
    c = draw(st.floats(t_lo, t_hi))
    a = b - draw(st.floats(0.5, t_hi))
    d = c + draw(st.floats(0.5, t_hi))
    k2, k4 = k3 * draw(st.floats(1.0, 4.0)), k3 * draw(st.floats(1.0, 4.0))
    k1, k5 = k2 * draw(st.floats(1.0, 3.0)), k4 * draw(st.floats(1.0, 3.0))
    if kind == "five":
        return f"{{ stiffness = {_fmt([k1, k2, k3, k4, k5])}, tuning = {_fmt([a, b, c, d])} }}"
    fa = k3 * b + k2 * (a - b)
    pts = [[a - 5, fa - 5 * k1], [a, fa], [b, k3 * b], [0.0, 0.0], [c, k3 * c], [d, k3 * c + k4 * (d - c)]]
    return "{ points = [" + ", ".join(_fmt(p) for p in pts) + "] }"


@st.composite
def orientation(draw):
    q = draw(st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda v: sum(x * x for x in v) > 0.05))
    m = Rotation.from_quat(q).as_matrix()
    return "{ matrix = [" + ", ".join(_fmt(r) for r in m) + "] }"


@st.composite
def mount_body(draw, pos, k_scale=1.0, rot=True):
    lines = [f"position = {_fmt(pos)}", f"orientation = {draw(orientation())}"]
    for d in "uvw":
        lines.append(f"translational.{d} = {draw(curves(100 * k_scale, 500 * k_scale, 4.0, 12.0))}")
    if rot:
        for d in "uvw":
            lines.append(f"rotational.{d} = {draw(curves(0.2, 5.0, 3.0, 15.0))}")
    return lines


@st.composite
def models(draw):
    mass = draw(st.floats(40, 250))
    n_mounts = draw(st.integers(2, 6))
    n_struts = draw(st.integers(0, 2))
    text = ["[model]", 'name = "fuzz"', "gravity = 9.81", "[powertrain]", f"mass = {mass!r}", "cg = [0.0, 0.0, 0.0]"]
    point = st.floats(-500, 500)
    for i in range(n_mounts):
        pos = [draw(point), draw(point), draw(st.floats(-200, 300))]
        text += ["[[mount]]", f'name = "m{i}"'] + draw(mount_body(pos, k_scale=mass / 100, rot=draw(st.booleans())))
    for j in range(n_struts):
        p1 = np.array([draw(point), draw(point), draw(st.floats(-300, 100))])
        direction = Rotation.from_rotvec(draw(st.lists(st.floats(-3, 3), min_size=3, max_size=3))).apply([1.0, 0, 0])
        p2 = p1 + draw(st.floats(100, 250)) * direction
        m1 = draw(mount_body(list(p1), k_scale=8.0))  # mount 1 keeps rotational stiffness: set I is well posed
        m2 = draw(mount_body(list(p2), k_scale=1.5))
        text += ["[[strut]]", f'name = "s{j}"', "[strut.mount1]"] + m1 + ["[strut.mount2]"] + m2
        text += ["[strut.simplified]", f"translational.u = {draw(curves(60, 400, 2.0, 8.0))}",
                 "translational.v = { linear = 15 }", "translational.w = { linear = 15 }"]
    g = mass * 9.81
    for k in range(3):
        f = [draw(st.floats(-3, 3)) * g for _ in range(3)]
        m = [draw(st.floats(-1000, 1000)) for _ in range(3)]
        text += ["[[load_case]]", f'name = "c{k}"', f"force = {_fmt(f)}", f"moment = {_fmt(m)}"]
    return "\n".join(text) + "\n"


def _run(text: str, **options):
    model = parse_model(text, "fuzz.toml")
    try:
        return model, analyse(model, **options)
    except ModelError as exc:  # a mechanism or a static deflection beyond the linear range
        msg = str(exc)
        assert msg.startswith("fuzz.toml: ") and "\n" not in msg
        assert "mechanism" in msg or "linear range" in msg, msg
        FUZZ_COUNTS["model refused clearly: " + ("mechanism" if "mechanism" in msg else "static deflection")] += 1
        return model, None


def _tally(model, res):
    for c in res.cases:
        FUZZ_COUNTS["cases run"] += 1
        if c.converged:
            FUZZ_COUNTS["converged"] += 1
            err = imbalance(model, res, c)
            if not err < CHECK_TOL:
                FUZZ_COUNTS["WRONG"] += 1
            assert err < CHECK_TOL, f"{c.name}: converged but unbalanced by {err:.3g}"
        else:
            FUZZ_COUNTS["failed clearly"] += 1
            assert c.message and math.isfinite(c.max_residual) or "NaN" in c.message
            assert any(w.startswith("NOT CONVERGED") for w in c.warnings)


#: examples per property; PMS_FUZZ_EXAMPLES raises it for a long run
EXAMPLES = int(os.environ.get("PMS_FUZZ_EXAMPLES", "60"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@FUZZ
@given(models(), st.sampled_from(["paper", "exact"]), st.sampled_from(["generic", "simplified"]))
def test_converged_answers_balance(text, kinematics, strut):
    model, res = _run(text, kinematics=kinematics, strut=strut)
    if res is not None:
        _tally(model, res)


@FUZZ
@given(models())
def test_newton_and_range_iteration_agree_where_both_converge(text):
    model, a = _run(text)
    if a is None:
        return
    _, b = _run(text, method="range-iteration")
    for ca, cb in zip(a.cases, b.cases):
        if ca.converged and cb.converged:
            FUZZ_COUNTS["newton = range-iteration checked"] += 1
            assert np.abs(np.subtract(ca.cg_translation_mm, cb.cg_translation_mm)).max() < AGREE_MM
            for ma, mb in zip(ca.mounts, cb.mounts):
                assert np.abs(np.subtract(ma.deflection_mm, mb.deflection_mm)).max() < AGREE_MM
        elif ca.converged:
            FUZZ_COUNTS["range-iteration failed where newton converged"] += 1


@pytest.fixture(scope="module", autouse=True)
def _report():
    yield
    print("\nfuzz counts: " + ", ".join(f"{k}: {v}" for k, v in sorted(FUZZ_COUNTS.items())))
