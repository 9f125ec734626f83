"""modes.eigen solves a symmetric stiffness as the symmetric generalized eigenproblem (the
Cholesky factor of M, eigh) and any other by the general one (eig): on the example models'
operating points the two give the same frequencies and mode shapes."""

import numpy as np
import pytest

from pms_analytic.statics.analysis import analyse
from pms_analytic.linear.modes import SYMMETRY_RTOL, condense, eigen, eigen_general, eigen_symmetric
from pms_analytic.model.reader import read_model

from .conftest import ROOT

MODELS = [p for p in sorted((ROOT / "models").glob("*.toml")) if read_model(p).powertrain.inertia is not None]


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.stem)
@pytest.mark.parametrize("kinematics", ["paper", "exact"])
def test_symmetric_and_general_eigensolvers_agree(path, kinematics):
    model = read_model(path)
    names = [c.name for c in model.load_cases]
    system = analyse(model, names, kinematics=kinematics)
    points = [None] + names
    K = condense(system.tangent_stiffnesses(points))
    M = np.array([system.mass_matrix(p)[:6, :6] for p in points])
    symmetric = 0.5 * (K + np.swapaxes(K, -1, -2))
    lam_g, vec_g, _ = eigen_general(symmetric, M)
    lam_s, vec_s, imag = eigen_symmetric(symmetric, M)
    assert np.all(imag == 0.0)
    scale = np.abs(lam_g).max(axis=-1, keepdims=True)
    assert np.max(np.abs(lam_s - lam_g) / scale) < 1e-10
    # the shapes (unit length, largest component positive) where the frequencies are apart
    apart = np.min(np.diff(lam_g, axis=-1) / scale, axis=-1) > 1e-6
    assert apart.sum() >= 1
    assert np.max(np.abs(vec_s[apart] - vec_g[apart])) < 1e-7
    # the paper kinematics' stiffness at the dead-weight point is symmetric (eigen solves it
    # as such: the modes of a design study), under load it is not; eigen gives the general
    # answer whichever path it takes
    asym = np.max(np.abs(K - np.swapaxes(K, -1, -2)), axis=(-2, -1)) / np.max(np.abs(K), axis=(-2, -1))
    if kinematics == "paper":
        assert asym[0] <= SYMMETRY_RTOL < asym[1:].max()
    lam, vec, _ = eigen(K, M)
    lam_k, _, _ = eigen_general(K, M)
    assert np.max(np.abs(lam - lam_k) / scale) < 1e-9
