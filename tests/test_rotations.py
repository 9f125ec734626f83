"""The SO(3) maps of pms_analytic/model/rotations.py as properties (hypothesis): expmap
against an independent implementation (scipy's rotation vectors), orthonormal with det 1;
logmap its inverse below pi; the left Jacobian the derivative of expmap (central
differences) and its inverse the inverse; each near zero (the series forms, below
``SMALL_ANGLE``, and across the switch) and near pi."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from pms_analytic.model.rotations import (
    expmap,
    left_jacobian,
    left_jacobian_inverse,
    logmap,
    virtual_rotation_columns,
)
from pms_analytic.model.tolerances import SMALL_ANGLE

EPS = np.finfo(float).eps
I3 = np.eye(3)
#: a 3-vector and an angle range: sixty draws each (hypothesis adds its edge cases) cover it
FEW = settings(max_examples=60, deadline=None)

directions = st.lists(st.floats(-1, 1), min_size=3, max_size=3).map(np.array).filter(
    lambda d: np.linalg.norm(d) > 0.1).map(lambda d: d / np.linalg.norm(d))


def vectors(lo: float, hi: float):
    """Rotation vectors of angle in [lo, hi] rad, any direction."""
    return st.tuples(directions, st.floats(lo, hi)).map(lambda da: da[0] * da[1])


ANY = vectors(0.0, 3.0)  #: every angle up to near pi
NEAR_ZERO = vectors(0.0, 10 * SMALL_ANGLE)  #: the series forms and the switch to the closed forms
NEAR_PI = vectors(np.pi - 1e-3, np.pi - 1e-6)  #: up to where logmap is defined


def skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def vee(S: np.ndarray) -> np.ndarray:
    """The vector of the skew part of S."""
    return 0.5 * np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]])


def expmap_derivative(v: np.ndarray, h: float = 1e-4) -> np.ndarray:
    """(3, 3): column j the small rotation (world axes) of expmap(v) per unit change of v_j,
    (dR/dv_j) R^T by central differences with steps h and h/2, extrapolated (Richardson)."""
    R = expmap(v)
    cols = []
    for j in range(3):
        def central(step: float, j: int = j) -> np.ndarray:
            dv = np.zeros(3)
            dv[j] = step
            return (expmap(v + dv) - expmap(v - dv)) / (2 * step)
        dR = (4 * central(h / 2) - central(h)) / 3
        cols.append(vee(dR @ R.T))
    return np.array(cols).T


@FEW
@given(vectors(0.0, 12.0))
def test_expmap_is_scipys_rotation_and_orthonormal(v):
    """To round-off that grows with the angle (Rodrigues' terms are of size a and a^2 before
    their coefficients bring them back to size 1)."""
    R = expmap(v)
    assert np.abs(R - Rotation.from_rotvec(v).as_matrix()).max() <= 4 * EPS * max(1.0, np.linalg.norm(v))
    assert np.abs(R.T @ R - I3).max() <= 4 * EPS * max(1.0, np.linalg.norm(v))
    assert abs(np.linalg.det(R) - 1.0) <= 8 * EPS


@FEW
@given(NEAR_ZERO)
def test_expmap_near_zero(v):
    R = expmap(v)
    assert np.abs(R - Rotation.from_rotvec(v).as_matrix()).max() <= 4 * EPS
    assert np.abs(R - (I3 + skew(v))).max() <= np.dot(v, v)  # first order: I + [v~]


@FEW
@given(ANY)
def test_logmap_inverts_expmap(v):
    assert np.abs(logmap(expmap(v)) - v).max() <= 8 * EPS * max(1.0, np.linalg.norm(v))


@FEW
@given(NEAR_ZERO)
def test_logmap_inverts_expmap_near_zero_to_relative_precision(v):
    assert np.abs(logmap(expmap(v)) - v).max() <= 8 * EPS * np.linalg.norm(v)


@FEW
@given(NEAR_PI)
def test_logmap_inverts_expmap_near_pi(v):
    """Near pi the skew part of R is of size sin(a): logmap loses the digits of its round-off
    relative to it, no more."""
    a = np.linalg.norm(v)
    assert np.abs(logmap(expmap(v)) - v).max() <= 16 * EPS * a / np.sin(a)


@FEW
@given(st.one_of(ANY, NEAR_ZERO, NEAR_PI, vectors(3.0, 6.0)))
def test_the_left_jacobian_is_the_derivative_of_expmap(v):
    J = left_jacobian(v)
    assert np.abs(J - expmap_derivative(v)).max() <= 1e-9


@FEW
@given(st.one_of(ANY, NEAR_ZERO))
def test_the_left_jacobian_inverse_is_its_inverse(v):
    """To round-off, except just above SMALL_ANGLE: J_l's first-order coefficient
    (1 - cos a) / a^2 loses the digits of 1 - cos a there, an error of ~eps / a (at most
    ~1e-12 at a = SMALL_ANGLE; measured 1.9 eps / a)."""
    J, Ji = left_jacobian(v), left_jacobian_inverse(v)
    bound = 8 * EPS / min(1.0, np.linalg.norm(v) + 1e-300)
    assert np.abs(J @ Ji - I3).max() <= bound
    assert np.abs(Ji @ J - I3).max() <= bound


@FEW
@given(NEAR_PI)
def test_the_left_jacobian_inverse_near_pi(v):
    """(1 + cos a) / sin a loses the digits of 1 + cos a ~ (pi - a)^2 / 2."""
    d = np.pi - np.linalg.norm(v)
    J, Ji = left_jacobian(v), left_jacobian_inverse(v)
    assert np.abs(J @ Ji - I3).max() <= 4 * EPS / d  # measured: 0.25 eps / d


@FEW
@given(ANY)
def test_the_left_jacobian_inverse_is_the_derivative_of_logmap(v):
    """d(log Q) = J_l(log Q)^-1 (dQ Q^T)^v: a small world rotation w of Q changes log Q by
    J_l^-1 w."""
    Q = expmap(v)
    Ji = left_jacobian_inverse(v)
    h = 1e-5
    for j in range(3):
        w = np.zeros(3)
        w[j] = h
        central = (logmap(expmap(w) @ Q) - logmap(expmap(-w) @ Q)) / (2 * h)
        assert np.abs(central - Ji[:, j]).max() <= 1e-8 * max(1.0, np.abs(Ji).max())


@FEW
@given(st.lists(ANY, min_size=1, max_size=4))
def test_the_maps_on_stacks_are_the_maps_of_each(vs):
    V = np.array(vs)
    for f in (expmap, left_jacobian, left_jacobian_inverse):
        stacked = f(V)
        assert all(np.array_equal(stacked[i], f(V[i])) for i in range(len(V)))
    assert np.array_equal(logmap(expmap(V))[0], logmap(expmap(V[0])))


def test_the_series_and_the_closed_forms_meet_at_small_angle():
    """Either side of the switch (angles 2e-15 apart): the same values to round-off (the
    left Jacobian: to the closed form's ~eps / a, see above)."""
    d = np.array([0.48, -0.6, 0.64])
    below, above = d * SMALL_ANGLE * (1 - 1e-15), d * SMALL_ANGLE * (1 + 1e-15)
    for f, bound in ((expmap, 4 * EPS), (left_jacobian_inverse, 4 * EPS), (left_jacobian, 8 * EPS / SMALL_ANGLE)):
        assert np.abs(f(below) - f(above)).max() <= bound, f.__name__
    assert np.abs(logmap(expmap(below)) - below).max() <= 8 * EPS * SMALL_ANGLE


def test_virtual_rotation_columns_map_rotation_vector_columns_to_small_rotations():
    """M T^-1 with T = blkdiag(I, J_l): the columns of d/d(theta) become those of d/d(small
    rotation about the current pose) (here M = T itself gives the identity)."""
    rng = np.random.default_rng(4)
    x = rng.uniform(-1, 1, 12)
    T = np.zeros((12, 12))
    for b in range(2):
        T[6 * b:6 * b + 3, 6 * b:6 * b + 3] = I3
        T[6 * b + 3:6 * b + 6, 6 * b + 3:6 * b + 6] = left_jacobian(x[6 * b + 3:6 * b + 6])
    assert np.abs(virtual_rotation_columns(T, x) - np.eye(12)).max() <= 1e-14
