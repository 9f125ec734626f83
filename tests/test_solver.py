"""The solver's functions called directly (pms_analytic.statics.newton), on systems whose answers are
known independently:

- one mount under the CG, a vertical load: the deflection follows from Table 1 in closed
  form, for a load in each of the five ranges; newton and range_iteration must find it;
- a case that needs load stepping: a soft linear range, a stiff end stop and no stiffness
  beyond it.  Newton at the full load steps from the soft range far onto the flat piece
  (slope 0: no direction reduces the residual there) and fails; load stepping, in
  increments, reaches the stop from the soft range and converges to the Table 1 answer;
- a random model (tests/data/hard_random.toml, case c1, exact kinematics) that needs load
  stepping, checked against an independent continuation (scipy's MINPACK hybrd);
- a load beyond what the curve can carry: load stepping stops at the load the curve can
  carry, says so, and within the time limit.

Every converged answer also passes the independent checks of ``equilibrium`` (balance,
curves, compatibility), which are themselves shown to reject a wrong answer."""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import root

from pms_analytic.model import tolerances as tol
from pms_analytic.statics.analysis import case_kinematics
from pms_analytic.statics.assembly import assemble
from pms_analytic.model.reader import parse_model, read_model
from pms_analytic.statics.newton import load_stepping, newton, range_iteration
from pms_analytic.model.units import DEG, MM, N_PER_MM, deg, mm

from .equilibrium import CHECK_TOL, ROUND_OFF_MM, ROUND_OFF_N, assert_verified, compatibility_error, \
    curve_error, from_solution, imbalance

DATA = Path(__file__).parent / "data"
G = 9.81


def one_mount(stiffness, tuning, mass, loads):
    """A powertrain of ``mass`` kg on one mount 100 mm under its CG, the w curve five-range
    (N/mm, mm), the other directions linear; ``loads``: vertical forces (N), one case each."""
    text = f"""
[model]
name = "one mount"
gravity = {G}
[powertrain]
mass = {mass}
cg = [0, 0, 0]
[[mount]]
name = "m"
position = [0, 0, -100]
translational.u = {{ linear = 100 }}
translational.v = {{ linear = 100 }}
translational.w = {{ stiffness = {list(stiffness)}, tuning = {list(tuning)} }}
rotational.u = {{ linear = 10 }}
rotational.v = {{ linear = 10 }}
rotational.w = {{ linear = 10 }}
"""
    for i, fz in enumerate(loads):
        text += f'[[load_case]]\nname = "c{i}"\nforce = [0, 0, {fz!r}]\n'
    return parse_model(text, "one_mount.toml")


def kinematics(model, name="paper"):
    return case_kinematics(assemble(model), list(model.load_cases), name)


def table1(k, t):
    """Table 1 written out (N/mm, mm): the force at each tuning point, and the deflection
    (mm) that carries a force y (N) with the range it lies in."""
    k1, k2, k3, k4, k5 = k
    a, b, c, d = t
    fb, fc = k3 * b, k3 * c
    fa, fd = fb + k2 * (a - b), fc + k4 * (d - c)

    def deflection(y):
        if y <= fa:
            return a + (y - fa) / k1, 1
        if y <= fb:
            return b + (y - fb) / k2, 2
        if y <= fc:
            return y / k3, 3
        if y <= fd:
            return c + (y - fc) / k4, 4
        return d + (y - fd) / k5, 5

    return (fa, fb, fc, fd), deflection


def deflection_tol(k_n_per_mm):
    """m: an answer that balances to RESIDUAL_TOL on a spring of slope k is that close to
    the exact deflection."""
    return tol.RESIDUAL_TOL / (k_n_per_mm * N_PER_MM)


# --- one mount, five ranges: newton and range_iteration against Table 1 -----------------

K = (800.0, 300.0, 60.0, 300.0, 800.0)  # the paper's engine mount w curve, N/mm
T = (-14.0, -9.0, 2.0, 5.0)  # mm
MASS = 40.0  # kg: the static sag, -6.54 mm, is in the linear range (-9, 2]
LOADS = (-2600.0, -600.0, 200.0, 900.0, 2400.0)  # N: the spring carries Fz - m g, one case per range


@pytest.fixture(scope="module")
def five_ranges():
    return one_mount(K, T, MASS, LOADS)


def _check_one_mount(kin, outcomes, k, t, mass, loads):
    _, deflection = table1(k, t)
    e0 = -mass * G / k[2] * MM  # the static sag on k3, m
    for i, (out, fz) in enumerate(zip(outcomes, loads)):
        assert out.converged, out.message
        e_mm, rng = deflection(fz - mass * G)
        e, slope = e_mm * MM, k[rng - 1]
        states = kin.mounts(out.x)
        assert abs(states.deflection[0, 2] - e) <= deflection_tol(slope), (i, states.deflection[0, 2], e)
        assert states.range_t[0, 2] == rng
        assert abs(out.x[2] - (e - e0)) <= deflection_tol(slope)  # the CG moves with the mount
        # nothing else moves: the load is along the axis through the mount and the CG
        others = np.abs(out.x[[0, 1, 3, 4, 5]]).max()
        assert others <= tol.RESIDUAL_TOL / (10.0 / DEG), others  # the softest spring: 10 N m/deg
        res, case = from_solution(kin, out.x, f"c{i}", kin.name)
        assert_verified(kin.asm.model, res, case)


def test_table1_ranges_of_the_loads():
    """The loads of the five-range tests do land one in each range (else the tests below
    would test less than they say)."""
    _, deflection = table1(K, T)
    assert [deflection(fz - MASS * G)[1] for fz in LOADS] == [1, 2, 3, 4, 5]
    assert T[1] < -MASS * G / K[2] <= T[2]  # the static sag in the linear range


@pytest.mark.parametrize("name", ["paper", "exact"])
def test_newton_finds_the_table1_deflection_in_every_range(five_ranges, name):
    kin = kinematics(five_ranges, name)
    outcomes = newton(kin, np.zeros((len(LOADS), kin.n)))  # the five cases as one batch
    _check_one_mount(kin, outcomes, K, T, MASS, LOADS)


@pytest.mark.parametrize("name", ["paper", "exact"])
def test_range_iteration_finds_the_table1_deflection_in_every_range(five_ranges, name):
    kin = kinematics(five_ranges, name)
    outcomes = [range_iteration(kin, np.zeros(kin.n), i) for i in range(len(LOADS))]
    _check_one_mount(kin, outcomes, K, T, MASS, LOADS)
    # the paper's procedure: one fixed-range solve per range set; the linear range needs
    # one, every other load at least one more (the first assumed range set is the static one)
    assert outcomes[2].iterations == 1
    assert all(o.iterations >= 2 for i, o in enumerate(outcomes) if i != 2)


# --- a case that needs load stepping --------------------------------------------------

#: soft linear range (10 N/mm) to 5 mm, a stiff end stop (1000 N/mm) to 10 mm, nothing
#: beyond (k5 = 0): the curve carries at most 10 * 5 + 1000 * 5 = 5050 N in rebound
K_STOP = (800.0, 300.0, 10.0, 1000.0, 0.0)
T_STOP = (-20.0, -15.0, 5.0, 10.0)
MASS_STOP = 10.0  # static sag -9.81 mm, in the linear range (-15, 5]
CAP = 5050.0  # N
F_STOP = 3000.0 + MASS_STOP * G  # the spring carries 3000 N: 7.95 mm, on the stop (range 4)
F_BEYOND = 6000.0  # the spring would have to carry 5902 N


@pytest.mark.parametrize("name", ["paper", "exact"])
def test_full_load_newton_fails_where_load_stepping_is_needed(name):
    kin = kinematics(one_mount(K_STOP, T_STOP, MASS_STOP, [F_STOP]), name)
    out = newton(kin, np.zeros((1, kin.n)))[0]
    why = "newton now solves this case at the full load: it no longer shows load stepping is needed"
    assert not out.converged, why
    # it stopped on the flat piece, past the stop, where the slope is zero
    assert kin.mounts(out.x).deflection[0, 2] > T_STOP[3] * MM
    assert out.max_residual > tol.RESIDUAL_TOL


@pytest.mark.parametrize("name", ["paper", "exact"])
def test_load_stepping_converges_to_the_table1_answer(name):
    model = one_mount(K_STOP, T_STOP, MASS_STOP, [F_STOP])
    kin = kinematics(model, name)
    out = load_stepping(kin, np.zeros(kin.n), 0)
    assert out.converged, out.message
    assert out.strategy.startswith("load stepping")
    assert kin.ext.scale[0] == 1.0  # the full load is restored in the kinematics
    _, deflection = table1(K_STOP, T_STOP)
    e_mm, rng = deflection(F_STOP - MASS_STOP * G)
    assert rng == 4 and e_mm == pytest.approx(5.0 + 2950.0 / 1000.0, abs=1e-12)  # Table 1 by hand
    _check_one_mount(kin, [out], K_STOP, T_STOP, MASS_STOP, [F_STOP])


@pytest.mark.parametrize("name", ["paper", "exact"])
def test_load_stepping_stops_at_the_load_the_curve_can_carry(name):
    """Beyond the stop k = 0: no equilibrium at the full load.  Load stepping must fail, say
    why, return the last equilibrium it found, and that one must lie just below the largest
    load factor the curve can carry, lambda* = (5050 + m g) / 6000 = 0.858: each failed
    increment is halved until it is below MIN_LOAD_STEP, so the last one that failed was
    below 2 MIN_LOAD_STEP."""
    model = one_mount(K_STOP, T_STOP, MASS_STOP, [F_BEYOND])
    kin = kinematics(model, name)
    t0 = time.perf_counter()
    out = load_stepping(kin, np.zeros(kin.n), 0)
    assert time.perf_counter() - t0 < tol.MAX_SOLVE_SECONDS
    assert not out.converged
    assert "load stepping stalled" in out.message
    assert kin.ext.scale[0] == 1.0
    e = kin.mounts(out.x).deflection[0, 2]
    carried = 10.0 * 5.0 + 1000.0 * (mm(e) - 5.0)  # N, on the stop (range 4)
    assert T_STOP[2] * MM < e <= T_STOP[3] * MM
    lam_star = (CAP + MASS_STOP * G) / F_BEYOND
    lam = (carried + MASS_STOP * G) / F_BEYOND
    assert lam_star - 2 * tol.MIN_LOAD_STEP < lam <= lam_star + tol.RESIDUAL_TOL / F_BEYOND


def test_load_stepping_honours_its_deadline():
    kin = kinematics(one_mount(K_STOP, T_STOP, MASS_STOP, [F_STOP]))
    out = load_stepping(kin, np.zeros(kin.n), 0, deadline=time.perf_counter() - 1.0)
    assert not out.converged and "time limit" in out.message
    assert kin.ext.scale[0] == 1.0


# --- a random model that needs load stepping, against an independent continuation -----


def _continuation(kin, x0, row, increments=20):
    """Equal load increments, each solved by scipy's hybrd (MINPACK's Powell hybrid method,
    finite-difference Jacobian): nothing of the package's solver."""
    rows = np.array([row])
    x, full = np.array(x0, dtype=float), kin.ext.scale[row]
    try:
        for lam in np.linspace(0.0, 1.0, increments + 1)[1:]:
            kin.ext.scale[row] = full * lam
            x = root(lambda y: kin.residual(y[None], rows, jacobian=False)[0][0], x, method="hybr",
                     options={"xtol": 1e-13}).x
    finally:
        kin.ext.scale[row] = full
    return x


def test_load_stepping_on_a_random_model_agrees_with_an_independent_continuation():
    """Case c1 of hard_random.toml moves the powertrain 66 mm, turns it 18 deg and its strut
    42 deg (exact kinematics): Newton at the full load does not converge in its 50
    iterations (residual 3.3e3 N); load stepping does, in 8 increments."""
    model = read_model(DATA / "hard_random.toml")
    kin = case_kinematics(assemble(model), [model.case("c1")], "exact")
    x0 = np.zeros(kin.n)
    assert not newton(kin, x0[None])[0].converged, "newton now solves c1 at the full load"
    out = load_stepping(kin, x0, 0)
    assert out.converged, out.message
    res, case = from_solution(kin, out.x, "c1", "exact")
    assert_verified(model, res, case)
    ref = _continuation(kin, x0, 0)
    res_ref, case_ref = from_solution(kin, ref, "c1", "exact")
    assert_verified(model, res_ref, case_ref)  # the reference balances too
    q, q_ref = out.x.reshape(-1, 6), ref.reshape(-1, 6)  # every body: translation, rotation
    assert np.abs(mm(q[:, :3] - q_ref[:, :3])).max() <= tol.METHODS_AGREE_MM
    assert np.abs(deg(q[:, 3:] - q_ref[:, 3:])).max() <= tol.METHODS_AGREE_DEG
    assert np.abs(mm(q[0, :3])).max() > 50.0  # the large motion the case is about


# --- the independent checks reject a wrong answer --------------------------------------


def test_the_checks_reject_a_wrong_answer():
    model = one_mount(K_STOP, T_STOP, MASS_STOP, [F_STOP])
    kin = kinematics(model)
    x = load_stepping(kin, np.zeros(kin.n), 0).x
    res, case = from_solution(kin, x, "c0", "paper")
    assert imbalance(model, res, case) < CHECK_TOL
    # 0.01 mm further up, everything consistent but the balance: 1000 N/mm * 0.01 mm = 10 N
    wrong = x.copy()
    wrong[2] += 0.01 * MM
    res_w, case_w = from_solution(kin, wrong, "c0", "paper")
    assert imbalance(model, res_w, case_w) == pytest.approx(10.0, rel=1e-6)
    assert curve_error(model, res_w, case_w) < ROUND_OFF_N
    # a reaction that is not the curve's at the deflection
    m = case.mount("m")
    m.force_N = (m.force_N[0], m.force_N[1], m.force_N[2] + 1.0)
    assert curve_error(model, res, case) == pytest.approx(1.0, rel=1e-9)
    # a deflection that the motion does not give
    m.deflection_mm = (m.deflection_mm[0] + 0.001, m.deflection_mm[1], m.deflection_mm[2])
    assert compatibility_error(model, res, case)[0] == pytest.approx(0.001, rel=1e-6)
    assert compatibility_error(model, res_w, case_w)[0] < ROUND_OFF_MM


def test_load_stepping_never_retries_an_increment_that_failed(monkeypatch):
    """An increment that fails is halved as tried: the last increment, cut to reach the full
    load, is not retried unchanged (the same Newton from the same state fails the same way).
    On the paper model with a load Newton fails at in full (exact kinematics; case r110 of
    benchmarks/bench_exact.py, whose stepping retried three increments), every round of the
    stepping solves a (start, target) pair of its own, and the case converges."""
    import pms_analytic.statics.newton as solver

    model = read_model(Path(__file__).parents[1] / "models" / "shangguan2011.toml")
    hard = replace(model.load_cases[0], force=np.array([4903.994724708471, -4467.664214164285, 2932.3440882767886]),
                   moment=np.array([-98.74253648450602, -1487.1681774615452, -538.0893197612941]))
    kin = kinematics(replace(model, load_cases=(hard,)), "exact")
    assert not newton(kin, np.zeros((1, kin.n)))[0].converged
    rounds: list[tuple[bytes, float]] = []
    inner = solver.newton

    def recording(k, x0, rows=None, **kw):
        rounds.append((np.asarray(x0).tobytes(), float(k.ext.scale[rows[0]])))
        return inner(k, x0, rows, **kw)

    monkeypatch.setattr(solver, "newton", recording)
    out = load_stepping(kin, np.zeros(kin.n), 0)
    assert out.converged, out.message
    assert len(rounds) >= 3 and len(set(rounds)) == len(rounds)
