"""The analytic Jacobians of the equilibrium residual (paper kinematics,
pms_analytic/statics/paper.py, and exact kinematics, exact.py) against central differences of
the residual itself, at random states of every example model, under every strut model and
rotational set.

Each spring law is held on the segment (range, cubic) it is on at the state
(``residual(x, rows, segments)``), so the residual is smooth there and a central difference
converges to the derivative the Newton solver uses; the states are drawn with seeded
generators (tens of millimetres and degrees from the static equilibrium, across ranges of the
curves), several per load case.
"""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np
import pytest

from pms_analytic.model.reader import read_model
from pms_analytic.statics.analysis import case_kinematics
from pms_analytic.statics.assembly import assemble

ROOT = Path(__file__).resolve().parents[1]
MODELS = sorted((ROOT / "models").glob("*.toml"))
CONFIGS = [("generic", "all"), ("generic", "strut-mount1"), ("simplified", "all")]

H = 1e-6  #: m or rad: the central-difference step
#: |analytic - central difference| allowed, relative to the largest |entry| of the same block
#: (N/m, N/rad, N m/m or N m/rad): the differences' round-off (~1e-16 |r| / H) and truncation
#: (extrapolated: ~H^4 of the fifth derivatives) are below 2e-9 of it (measured); a slope off by 0.1 %
#: is 1e-3 of it
RELATIVE = 1e-7


def _states(kin, rng: np.random.Generator, per_case: int, mm: float, deg: float) -> tuple[np.ndarray, np.ndarray]:
    """``per_case`` random states of every row: translations uniform in +-``mm`` mm and
    rotation vectors in +-``deg`` deg per body axis."""
    rows = np.repeat(np.arange(len(kin.design)), per_case)
    X = np.empty((len(rows), kin.n))
    X.reshape(len(rows), -1, 6)[..., :3] = rng.uniform(-mm, mm, (len(rows), kin.nb, 3)) * 1e-3
    X.reshape(len(rows), -1, 6)[..., 3:] = np.radians(rng.uniform(-deg, deg, (len(rows), kin.nb, 3)))
    return X, rows


def central_differences(kin, X: np.ndarray, rows: np.ndarray, segments: np.ndarray, h: float = H) -> np.ndarray:
    """(R, n, n): column j the derivative of the residual along unknown j by central
    differences with steps h and h/2, extrapolated (Richardson: (4 D(h/2) - D(h)) / 3, its
    error of order h^4; the cubic segments of measured curves give a plain central difference
    an error of order h^2 that reaches 1e-6 of the block), every spring held on ``segments``."""
    R, n = X.shape

    def central(step: float) -> np.ndarray:
        D = np.empty((R, n, n))
        for j in range(n):
            dx = np.zeros(n)
            dx[j] = step
            plus = kin.residual(X + dx, rows, segments, jacobian=False)[0]
            minus = kin.residual(X - dx, rows, segments, jacobian=False)[0]
            D[:, :, j] = (plus - minus) / (2.0 * step)
        return D

    return (4.0 * central(h / 2) - central(h)) / 3.0


def block_scale(J: np.ndarray) -> np.ndarray:
    """(R, n, n): each entry's scale, the largest |entry| of its row of states and of its
    block (force or moment rows x translation or rotation columns)."""
    R, n, _ = J.shape
    kind = (np.arange(n) % 6) >= 3  # a moment row / a rotation column
    scale = np.empty_like(J)
    for rk in (False, True):
        for ck in (False, True):
            block = np.ix_(np.arange(R), kind == rk, kind == ck)
            scale[block] = np.abs(J[block]).max(axis=(1, 2), keepdims=True)
    return scale


def segments_at(kin, X: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The segment (0-based) every spring law is on at the states X of ``rows``."""
    return kin.asm.springs.segments(kin.states(X, rows)[0])


def _check(kin, X: np.ndarray, rows: np.ndarray) -> float:
    segments = segments_at(kin, X, rows)
    r, J = kin.residual(X, rows, segments)
    assert np.allclose(r, kin.residual(X, rows)[0], rtol=0, atol=1e-9 * np.abs(r).max())  # same segments
    fd = central_differences(kin, X, rows, segments)
    scale = block_scale(fd)
    assert np.all(scale > 0)
    err = np.abs(J - fd) / scale
    worst = np.unravel_index(np.argmax(err), err.shape)
    assert err.max() <= RELATIVE, f"row {worst[0]}: dr{worst[1]}/dx{worst[2]} analytic {J[worst]:.9g}, " \
                                  f"central difference {fd[worst]:.9g}"
    return err.max()


@pytest.mark.parametrize("kinematics", ["paper", "exact"])
@pytest.mark.parametrize("config", CONFIGS, ids=["-".join(c) for c in CONFIGS])
@pytest.mark.parametrize("path", MODELS, ids=[p.stem for p in MODELS])
def test_the_analytic_jacobian_is_the_derivative_of_the_residual(path, config, kinematics):
    model = read_model(path)
    kin = case_kinematics(assemble(model, *config), list(model.load_cases), kinematics)
    rng = np.random.default_rng(zlib.crc32(f"{path.stem} {config} {kinematics}".encode()))
    X, rows = _states(kin, rng, per_case=3, mm=15.0, deg=8.0)
    _check(kin, X, rows)
    # the segments the states are on differ: the check is not on one linear piece only
    assert len({tuple(s) for s in segments_at(kin, X, rows)}) > 1


@pytest.mark.parametrize("path", MODELS, ids=[p.stem for p in MODELS])
def test_the_exact_jacobian_holds_at_large_rotations(path):
    """Rotation vectors of up to 60 deg per axis (the exact kinematics' own range; the
    rotational maps' series and closed forms are both used: some states at 1e-5 rad)."""
    model = read_model(path)
    kin = case_kinematics(assemble(model), list(model.load_cases), "exact")
    rng = np.random.default_rng(len(path.stem))
    X, rows = _states(kin, rng, per_case=2, mm=40.0, deg=60.0)
    tiny, _ = _states(kin, rng, per_case=1, mm=1.0, deg=5e-4)
    _check(kin, np.vstack([X, tiny]), np.concatenate([rows, np.arange(len(kin.design))]))


def test_the_check_sees_a_wrong_jacobian(paper_model):
    """The check fails a Jacobian whose spring slopes are 0.1 % too stiff."""
    kin = case_kinematics(assemble(paper_model), list(paper_model.load_cases), "exact")
    X, rows = _states(kin, np.random.default_rng(3), per_case=1, mm=15.0, deg=8.0)
    segments = segments_at(kin, X, rows)
    _, J = kin.residual(X, rows, segments)
    fd = central_differences(kin, X, rows, segments)
    springs = kin.asm.springs
    original = springs.evaluate_in

    def stiffer(x, j):
        f, k = original(x, j)
        return f, 1.001 * k

    springs.evaluate_in = stiffer
    try:
        _, wrong = kin.residual(X, rows, segments)
    finally:
        springs.evaluate_in = original
    assert (np.abs(J - fd) / block_scale(fd)).max() <= RELATIVE
    assert (np.abs(wrong - fd) / block_scale(fd)).max() > 1000 * RELATIVE
