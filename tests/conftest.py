"""Shared fixtures and the shared hypothesis strategies.

- ``paper_model``: the paper's model, read once, from the project's own copy;
- ``curves``, ``orientation``, ``mount_body``, ``models``: random valid model files (TOML
  text) for the property-based tests (tests/test_fuzz.py, tests/test_crosscheck.py);
- ``FUZZ_COUNTS``: what the property-based tests tallied, printed in the terminal summary.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from pms_analytic.model.reader import read_model

ROOT = Path(__file__).resolve().parents[1]
PAPER_MODEL = ROOT / "models" / "shangguan2011.toml"

#: counts of the property-based tests (models drawn, cases run, converged, ...), by test
FUZZ_COUNTS: Counter = Counter()


@pytest.fixture(scope="session")
def paper_model():
    return read_model(PAPER_MODEL)


def pytest_terminal_summary(terminalreporter):
    if FUZZ_COUNTS:
        terminalreporter.write_line("fuzz counts: " + ", ".join(f"{k}: {v}" for k, v in sorted(FUZZ_COUNTS.items())))


def _fmt(v) -> str:
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"


@st.composite
def curves(draw, k_lo, k_hi, t_lo, t_hi):
    """A TOML curve (N/mm and mm, or N m/deg and deg): five-range, linear or tabulated;
    stiffer away from the origin (k3 <= k2, k4 and k2 <= k1, k4 <= k5)."""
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
    """A random mount orientation (a proper rotation matrix from a random quaternion)."""
    q = draw(st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda v: sum(x * x for x in v) > 0.05))
    m = Rotation.from_quat(q).as_matrix()
    return "{ matrix = [" + ", ".join(_fmt(r) for r in m) + "] }"


@st.composite
def mount_body(draw, pos, k_scale=1.0, rot=True):
    """The TOML lines of one mount at ``pos`` (mm): orientation, translational curves
    (100-500 N/mm times ``k_scale``) and, with ``rot``, rotational ones."""
    lines = [f"position = {_fmt(pos)}", f"orientation = {draw(orientation())}"]
    for d in "uvw":
        lines.append(f"translational.{d} = {draw(curves(100 * k_scale, 500 * k_scale, 4.0, 12.0))}")
    if rot:
        for d in "uvw":
            lines.append(f"rotational.{d} = {draw(curves(0.2, 5.0, 3.0, 15.0))}")
    return lines


@st.composite
def models(draw):
    """A random valid model file: 40-250 kg, 2 to 6 mounts, 0 to 2 struts, three load cases
    (forces up to 3 g per axis, moments up to 1000 N m)."""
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
