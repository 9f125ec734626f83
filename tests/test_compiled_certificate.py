"""The compiled static step's certificate (pms_analytic.statics.compiled.static._certain_solve):
it solves only systems certainly far from singular, i.e. never one whose smallest singular
value is below MECHANISM_RCOND times its largest (those the numpy path solves minimum-norm),
and it still takes every example model's k3 system."""

from pathlib import Path

import numpy as np
import pytest

from pms_analytic.model.reader import read_model
from pms_analytic.model.tolerances import MECHANISM_RCOND
from pms_analytic.statics.assembly import assemble

pytest.importorskip("numba")
from pms_analytic.statics.compiled import static  # noqa: E402

MODELS = sorted((Path(__file__).resolve().parents[1] / "models").glob("*.toml"))


def certain_solve(K: np.ndarray, rhs: np.ndarray) -> np.ndarray | None:
    """The certificate's answer (its plain Python function: a helper has no compiled entry)."""
    n = K.shape[0]
    dx, LU, piv, col = np.empty(n), np.empty((n, n)), np.empty(n, dtype=np.int64), np.empty(n)
    return dx if static._certain_solve(K, rhs, dx, LU, piv, col) else None


def with_singular_values(rng: np.random.Generator, s: np.ndarray) -> np.ndarray:
    n = s.size
    Q1, _ = np.linalg.qr(rng.normal(size=(n, n)))
    Q2, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return (Q1 * s) @ Q2.T


def test_never_solves_what_the_numpy_path_cuts():
    """Random 12 x 12 systems with s_min / s_max from 1e-12 to 1e-3 about the cut: every one
    accepted is above the cut, and it solves them as numpy does; well-conditioned ones are
    all accepted."""
    rng = np.random.default_rng(3)
    accepted = 0
    for ratio in np.logspace(-12, -3, 60):
        s = np.geomspace(1.0, ratio, 12) * rng.uniform(1e2, 1e6)
        K = with_singular_values(rng, s)
        rhs = rng.normal(size=12)
        dx = certain_solve(K, rhs)
        if dx is None:
            continue
        accepted += 1
        assert ratio >= MECHANISM_RCOND, ratio
        assert np.allclose(K @ dx, rhs, rtol=0, atol=1e-6 * np.abs(rhs).max() / ratio)
    assert accepted >= 20  # those far above the cut (ratio >= 1e-6 here) are taken
    for _ in range(20):
        K = with_singular_values(rng, rng.uniform(1.0, 10.0, 12) * 1e4)
        rhs = rng.normal(size=12)
        dx = certain_solve(K, rhs)
        assert dx is not None and np.allclose(dx, np.linalg.solve(K, rhs), rtol=1e-12, atol=0)


def test_a_mechanism_is_left_to_the_numpy_path():
    K = np.diag([1e5, 1e5, 1e5, 10.0, 10.0, 0.0])
    assert certain_solve(K, np.ones(6)) is None
    K[5, 5] = 1e-8  # nonzero, but far below the cut
    assert certain_solve(K, np.ones(6)) is None


@pytest.mark.parametrize("path", MODELS, ids=[p.stem for p in MODELS])
@pytest.mark.parametrize("strut", ["generic", "simplified"])
def test_every_example_k3_system_is_taken(path, strut):
    asm = assemble(read_model(path), strut)
    K = asm.B.T @ (asm.springs.origin_slopes[:, None] * asm.B)
    rhs = np.zeros(asm.n)
    rhs[2] = -1000.0
    dx = certain_solve(K, rhs)
    assert dx is not None
    assert np.allclose(dx, np.linalg.solve(K, rhs), rtol=1e-10, atol=0)
