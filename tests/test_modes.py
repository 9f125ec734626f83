"""Known answers for the modes at an operating point (pms_analytic/linear/modes.py, docs/method.md
section 7.2): systems whose stiffness and frequencies are written out by hand, in closed form
or as K = sum T^T A^T diag(k) A T built here from the mount data, independently of
pms_analytic's assembly.

Units in the model files are the field's (mm, N/mm, N m/deg, kg, kg m^2); the hand-built
matrices below are SI, with the two conversions written out here (not taken from
pms_analytic.model.units, so that a wrong conversion there would show).

Tolerances:
- ROUND_OFF = 1e-9 relative, for a closed form against a 6 x 6 eigen solve: the matrices have
  a condition number below 1e3 and double precision gives ~1e-13; 1e-9 leaves room for the
  condensation and the orthogonalisation in the eigen solver, and is still 1e4 times below
  any modelling difference tested here (the geometric stiffness changes frequencies by >1e-5).
- EXACT_FD = 1e-9 relative, for the exact kinematics, whose tangent stiffness is a central
  difference of the residual with a step h = 1e-7 (solver.FD_STEP): truncation ~h^2 = 1e-14;
  round-off ~eps |r| / h = 2.2e-16 x 0.3 m / 1e-7 ~ 7e-10 relative on the stiffness entries
  (a deflection is a difference of mount positions of size |r| ~ 0.3 m from the CG); measured
  up to 2.6e-10 on the frequencies here.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.linalg import eig, eigh
from scipy.spatial.transform import Rotation

from pms_analytic.model import tolerances as tol
from pms_analytic.statics.analysis import analyse
from pms_analytic.linear.modes import COORDINATES, is_stable, operating_modes
from pms_analytic.model.options import Options
from pms_analytic.model.reader import parse_model, read_model
from tests.conftest import PAPER_MODEL, ROOT, run_pms

N_PER_MM = 1.0e3  #: N/m per N/mm
NM_PER_DEG = 180.0 / np.pi  #: N m/rad per N m/deg
G = 9.81  #: m/s^2
ROUND_OFF = 1e-9
EXACT_FD = 1e-9
#: the angle between two unit vectors that agree to round-off: arccos(1 - d) ~ sqrt(2 d) with d a
#: few eps (1e-15) gives 4.5e-8 rad = 2.6e-6 deg
ANGLE_ROUND_OFF_DEG = 1e-5

CG_MM = np.array([1200.0, 30.0, 400.0])  #: a CG off the origin, so that arms are positions - CG
EXAMPLES = sorted((ROOT / "models").glob("*.toml"))  #: every example model (at least the three below)
assert {"shangguan2011", "longitudinal_4mount", "transverse_3mount_inclined"} <= {p.stem for p in EXAMPLES}


# -- model construction ------------------------------------------------------------------------

@dataclass(frozen=True)
class LinearMount:
    """A linear mount for the known answers: arm from the CG (mm), LCS matrix (rows u v w in PCS),
    stiffnesses along/about u v w (N/mm, N m/deg), and a dynamic_factor inline table (TOML)."""

    name: str
    arm_mm: tuple
    kt: tuple
    kr: tuple = (0.0, 0.0, 0.0)
    A: np.ndarray | None = None
    dynamic: str | None = None


def _l(v) -> str:
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"


def model_text(mounts, *, mass, inertia, gravity=G, crank_axis=None, struts="") -> str:
    """TOML text of a model with the powertrain at CG_MM and the given linear mounts."""
    out = ["[model]", 'name = "known answer"', f"gravity = {gravity!r}", "", "[powertrain]",
           f"mass = {mass!r}", f"cg = {_l(CG_MM)}", f"inertia = {_l(inertia)}"]
    if crank_axis is not None:
        out.append(f"crank_axis = {_l(crank_axis)}")
    for m in mounts:
        out += ["", "[[mount]]", f'name = "{m.name}"', f"position = {_l(CG_MM + np.array(m.arm_mm))}"]
        out += _mount_body(m)
    return "\n".join(out) + "\n" + struts


def _mount_body(m: LinearMount) -> list[str]:
    out = []
    if m.A is not None:
        out.append("orientation = { matrix = [" + ", ".join(_l(r) for r in m.A) + "] }")
    out.append("translational = { " + ", ".join(f"{d} = {{ linear = {k!r} }}" for d, k in zip("uvw", m.kt)) + " }")
    if any(m.kr):
        out.append("rotational = { " + ", ".join(f"{d} = {{ linear = {k!r} }}" for d, k in zip("uvw", m.kr)) + " }")
    if m.dynamic:
        out.append(f"dynamic_factor = {m.dynamic}")
    return out


def tensor(inertia) -> np.ndarray:
    """[Ixx, Iyy, Izz, Ixy, Ixz, Iyz] -> the 3 x 3 tensor (products as tensor components)."""
    ixx, iyy, izz, ixy, ixz, iyz = inertia
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)


def mass_matrix(mass, inertia) -> np.ndarray:
    M6 = np.zeros((6, 6))
    M6[:3, :3] = mass * np.eye(3)
    M6[3:, 3:] = tensor(inertia)
    return M6


def skew(r) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def hand_stiffness(mounts, factors=None) -> np.ndarray:
    """K (6, 6), SI, at the CG: sum over mounts of T^T (A^T diag(kt) A) T + blkdiag(0, A^T diag(kr) A),
    T = [I, -[r~]] (the mount point moves t + theta x r).  ``factors``: per mount, six dynamic
    factors (u v w translational, u v w rotational) multiplying the LCS stiffnesses."""
    K = np.zeros((6, 6))
    for i, m in enumerate(mounts):
        A = np.eye(3) if m.A is None else np.asarray(m.A)
        f = np.ones(6) if factors is None else np.asarray(factors[i], dtype=float)
        r = np.array(m.arm_mm) * 1e-3
        T = np.hstack([np.eye(3), -skew(r)])
        K += T.T @ A.T @ np.diag(f[:3] * np.array(m.kt) * N_PER_MM) @ A @ T
        K[3:, 3:] += A.T @ np.diag(f[3:] * np.array(m.kr) * NM_PER_DEG) @ A
    return K


def preload_geometric_stiffness(mounts, mass, gravity=G) -> np.ndarray:
    """The geometric stiffness of the dead weight's preload in exact kinematics, derived here.

    Static: K q0 = W, W = (0, 0, -m g, 0, 0, 0); mount i's reaction on the powertrain is
    P_i = -A^T diag(kt) A T_i q0 (N, fixed in the ground-fixed LCS).  Its moment about the
    current CG is m_i = (R r_i) x P_i; a virtual rotation d theta changes it by
    (d theta x r_i) x P_i = r_i (P_i . d theta) - (P_i . r_i) d theta, so
    K_geo = -dm/d theta = sum_i (P_i . r_i) I - r_i P_i^T in the rotation block (the rotational
    springs' preload and the weight at the current CG add nothing at the reference pose)."""
    K = hand_stiffness(mounts)
    q0 = np.linalg.solve(K, np.array([0.0, 0.0, -mass * gravity, 0.0, 0.0, 0.0]))
    Kg = np.zeros((6, 6))
    for m in mounts:
        A = np.eye(3) if m.A is None else np.asarray(m.A)
        r = np.array(m.arm_mm) * 1e-3
        T = np.hstack([np.eye(3), -skew(r)])
        P = -A.T @ np.diag(np.array(m.kt) * N_PER_MM) @ A @ T @ q0
        Kg[3:, 3:] += (P @ r) * np.eye(3) - np.outer(r, P)
    return Kg


def hand_frequencies(K, M6) -> np.ndarray:
    """Frequencies (Hz) of K phi = w^2 M phi, ascending, by scipy's generalized symmetric solver."""
    lam = eigh(K, M6, eigvals_only=True)
    return np.sign(lam) * np.sqrt(np.abs(lam)) / (2 * np.pi)


def solve(text: str, kinematics: str = "paper", cases=None, gravity=None):
    model = parse_model(text, "known.toml")
    if gravity is not None:
        model = dataclasses.replace(model, gravity=gravity)
    return analyse(model, cases if cases is not None else [], options=Options(kinematics=kinematics))


def static_modes(text: str, kinematics: str = "paper", *, dynamic: bool = True, gravity=None):
    return operating_modes(solve(text, kinematics, gravity=gravity), [None], dynamic=dynamic)[0]


def by_coordinate(md) -> dict[str, float]:
    """Frequency (Hz) by dominant coordinate; each coordinate must dominate exactly one mode."""
    assert sorted(md.dominant) == sorted(COORDINATES), md.dominant
    return dict(zip(md.dominant, md.frequencies_Hz))


def rel(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b) / np.abs(b)))


# -- the symmetric four-mount system -------------------------------------------------------------

MASS = 120.0
INERTIA = (6.0, 9.0, 11.0, 0.0, 0.0, 0.0)
KT = (100.0, 150.0, 250.0)  # ku, kv, kw, N/mm (u, v, w parallel to Xp, Yp, Zp)
KR = (0.5, 0.7, 0.9)  # N m/deg
A_MM, B_MM = 200.0, 150.0


def four_mounts(h_mm=0.0, b_mm=B_MM, kt=KT, kr=KR, dynamic=None) -> list[LinearMount]:
    """Four identical mounts at (+-a, +-b, -h) from the CG, LCS parallel to the PCS."""
    return [LinearMount(f"m{i}", (sx * A_MM, sy * b_mm, -h_mm), kt, kr, dynamic=dynamic)
            for i, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)])]


def symmetric_closed_form(kt=KT, kr=KR, b_mm=B_MM) -> dict[str, float]:
    """Frequencies (Hz) of the symmetric system with the mounts in the CG's horizontal plane.

    A mount at r = (x, y, 0) with Kt = diag(ku, kv, kw) adds T^T Kt T, T = [I, -[r~]]:
    K_tt = Kt; K_t,theta = -Kt [r~], which sums to zero over (+-a, +-b) (every entry is linear
    in x or y); K_theta,theta = [r~]^T Kt [r~] + Kr, whose diagonal is (kw y^2, kw x^2,
    ku y^2 + kv x^2) and whose off-diagonal entries (-kw x y) cancel.  So K is diagonal:

        x: 4 ku,  y: 4 kv,  z: 4 kw,
        rx: 4 kw b^2 + 4 kru,  ry: 4 kw a^2 + 4 krv,  rz: 4 (ku b^2 + kv a^2) + 4 krw

    and, with M = diag(m, m, m, Ixx, Iyy, Izz), f = sqrt(K_ii / M_ii) / 2 pi."""
    ku, kv, kw = (k * N_PER_MM for k in kt)
    kru, krv, krw = (k * NM_PER_DEG for k in kr)
    a, b = A_MM * 1e-3, b_mm * 1e-3
    Ixx, Iyy, Izz = INERTIA[:3]
    k = {"x": 4 * ku, "y": 4 * kv, "z": 4 * kw, "rx": 4 * kw * b ** 2 + 4 * kru,
         "ry": 4 * kw * a ** 2 + 4 * krv, "rz": 4 * (ku * b ** 2 + kv * a ** 2) + 4 * krw}
    inertia = {"x": MASS, "y": MASS, "z": MASS, "rx": Ixx, "ry": Iyy, "rz": Izz}
    return {c: np.sqrt(k[c] / inertia[c]) / (2 * np.pi) for c in COORDINATES}


@pytest.mark.parametrize("kinematics", ["paper", "exact"])
def test_symmetric_four_mounts_decouple_with_closed_form_frequencies(kinematics):
    # exact kinematics: with the mounts in the CG's plane, P_i . r_i = 0 and sum_i r_i P_i^T = 0
    # (P_i = (0, 0, m g / 4)), so the preload's geometric stiffness vanishes: the same answers
    md = static_modes(model_text(four_mounts(), mass=MASS, inertia=INERTIA), kinematics)
    want = symmetric_closed_form()
    got = by_coordinate(md)
    assert rel([got[c] for c in COORDINATES], [want[c] for c in COORDINATES]) < \
        (ROUND_OFF if kinematics == "paper" else EXACT_FD)
    assert md.stable
    # decoupled: each mode's KED is 100 % in one coordinate and its shape has one component
    assert np.all(np.abs(np.array(md.decoupling_percent) - 100.0) < 100 * ROUND_OFF)
    for j in range(6):
        shape = np.abs(md.shapes[j])
        assert shape.max() == 1.0 and np.sort(shape)[-2] < 1e-6, md.shapes[j]
        assert COORDINATES[int(np.argmax(shape))] == md.dominant[j]


def _two_by_two(k11, k12, k22, m1, m2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The generalized eigenvalues (ascending) of [[k11, k12], [k12, k22]] against diag(m1, m2),
    from det(K - lam M) = 0: m1 m2 lam^2 - (k11 m2 + k22 m1) lam + (k11 k22 - k12^2) = 0; per
    root the KED share of coordinate 1, m1 x1^2 / (m1 x1^2 + m2 x2^2), and the ratio x1 / x2
    (m/rad), with (x1, x2) = (k12, lam m1 - k11) (the first row of (K - lam M) x = 0)."""
    p = k11 * m2 + k22 * m1
    d = np.sqrt(p ** 2 - 4 * m1 * m2 * (k11 * k22 - k12 ** 2))
    lam = np.array([(p - d), (p + d)]) / (2 * m1 * m2)
    x1, x2 = k12, lam * m1 - k11
    return lam, m1 * x1 ** 2 / (m1 * x1 ** 2 + m2 * x2 ** 2), x1 / x2


def _hz(lam):
    return np.sign(lam) * np.sqrt(np.abs(lam)) / (2 * np.pi)


def below_cg_blocks(h_mm, *, geometric: bool, b_mm=B_MM):
    """The symmetric mounts a height h below the CG: r = (x, y, -h).

    K_t,theta = -sum Kt [r~] = -4 [[0, ku h, 0], [-kv h, 0, 0], [0, 0, 0]] (the x and y terms
    cancel), and [r~]^T Kt [r~] gains kv h^2 on rx and ku h^2 on ry.  So z and rz keep their
    closed forms and two 2 x 2 blocks couple:

        (x, ry): [[4 ku, -4 ku h], [-4 ku h, 4 ku h^2 + 4 kw a^2 + 4 krv]]   against diag(m, Iyy)
        (y, rx): [[4 kv,  4 kv h], [ 4 kv h, 4 kv h^2 + 4 kw b^2 + 4 kru]]   against diag(m, Ixx)

    ``geometric``: exact kinematics, where the preload adds sum (P_i . r_i) I - r_i P_i^T =
    -m g h I + diag(0, 0, m g h) = diag(-m g h, -m g h, 0) to the rotations (mounts below the
    CG: the inverted pendulum).  Returns {block: (lam (2,), KED share of the translation (2,))}
    and the z and rz eigenvalues."""
    ku, kv, kw = (k * N_PER_MM for k in KT)
    kru, krv, krw = (k * NM_PER_DEG for k in KR)
    a, b, h = A_MM * 1e-3, b_mm * 1e-3, h_mm * 1e-3
    Ixx, Iyy, Izz = INERTIA[:3]
    mgh = MASS * G * h if geometric else 0.0
    blocks = {"x-ry": _two_by_two(4 * ku, -4 * ku * h, 4 * ku * h ** 2 + 4 * kw * a ** 2 + 4 * krv - mgh, MASS, Iyy),
              "y-rx": _two_by_two(4 * kv, 4 * kv * h, 4 * kv * h ** 2 + 4 * kw * b ** 2 + 4 * kru - mgh, MASS, Ixx)}
    single = {"z": 4 * kw / MASS, "rz": (4 * (ku * b ** 2 + kv * a ** 2) + 4 * krw) / Izz}
    return blocks, single


@pytest.mark.parametrize("kinematics", ["paper", "exact"])
def test_mounts_below_the_cg_couple_fore_aft_with_pitch_and_lateral_with_roll(kinematics):
    h = 80.0
    md = static_modes(model_text(four_mounts(h), mass=MASS, inertia=INERTIA), kinematics)
    blocks, single = below_cg_blocks(h, geometric=kinematics == "exact")
    tolerance = ROUND_OFF if kinematics == "paper" else EXACT_FD
    f = np.array(md.frequencies_Hz)
    E = md.ked_percent
    c = {name: i for i, name in enumerate(COORDINATES)}
    for name, lam in single.items():  # uncoupled: one mode, 100 % in its coordinate
        j = int(np.argmin(np.abs(f - _hz(lam))))
        assert rel(f[j], _hz(lam)) < tolerance
        assert abs(E[c[name], j] - 100.0) < 100 * tolerance
    for name, (lam, share, ratio) in blocks.items():
        t, r = name.split("-")
        for lam_k, share_k, ratio_k in zip(lam, share, ratio):
            j = int(np.argmin(np.abs(f - _hz(lam_k))))
            assert rel(f[j], _hz(lam_k)) < tolerance
            # the shape in the field's units: translation mm over rotation deg
            assert rel(md.shapes[j, c[t]] / md.shapes[j, c[r]], ratio_k * 1e3 / (180 / np.pi)) < tolerance
            # the pair shares the mode's kinetic energy and nothing else takes any
            assert abs(E[c[t], j] - 100 * share_k) < 100 * tolerance
            assert abs(E[c[t], j] + E[c[r], j] - 100.0) < 100 * tolerance
        assert 5.0 < 100 * share.min() < 95.0  # really coupled (not a trivial check of 100 %)
    # and the coupled system is not the decoupled one
    assert rel(sorted(f), sorted(symmetric_closed_form().values())) > 1e-3


def test_exact_kinematics_adds_the_inverted_pendulum_term_below_the_cg():
    # the stiffness matrices themselves: exact - paper = diag(0, 0, 0, -m g h, -m g h, 0)
    h = 80.0
    text = model_text(four_mounts(h), mass=MASS, inertia=INERTIA)
    Kp = solve(text, "paper").tangent_stiffness()
    Ke = solve(text, "exact").tangent_stiffness()
    want = np.diag([0, 0, 0, -MASS * G * h * 1e-3, -MASS * G * h * 1e-3, 0])
    assert np.abs(Kp - hand_stiffness(four_mounts(h))).max() < ROUND_OFF * np.abs(Kp).max()
    assert np.abs((Ke - Kp) - want).max() < EXACT_FD * np.abs(Kp).max()


# -- stability ---------------------------------------------------------------------------------

def test_a_tall_powertrain_on_a_narrow_base_is_unstable_in_exact_kinematics():
    # mounts 400 mm below the CG, +-15 mm apart laterally: the roll block's Schur complement
    # 4 kw b^2 + 4 kru - m g h = 225 + 114.6 - 470.9 N m/rad < 0 (an inverted pendulum); the
    # paper kinematics has no geometric stiffness and calls it stable; at h = 250 mm
    # (m g h = 294.3) the exact one is stable too.
    b = 15.0
    for h, stable_exact in ((400.0, False), (250.0, True)):
        text = model_text(four_mounts(h, b_mm=b), mass=MASS, inertia=INERTIA)
        assert static_modes(text, "paper").stable
        md = static_modes(text, "exact")
        assert md.stable is stable_exact
        lam = below_cg_blocks(h, geometric=True, b_mm=b)[0]["y-rx"][0]
        assert bool(lam[0] < 0) is (not stable_exact)
        # the lowest 'frequency' is -sqrt(|w^2|) / 2 pi for a negative eigenvalue: it sorts first.
        # Compared as w^2: the eigenvalue is a difference of terms 1e3 times larger (4 kv h^2 ~
        # 1e5 against 131 N m/rad), so a relative bound on it means nothing; for a symmetric
        # pencil |d lam| <= |dK|_2 / min eig(M), with |dK|_2 <= 6 EXACT_FD max|K|.
        w2 = np.sign(md.frequencies_Hz[0]) * (2 * np.pi * md.frequencies_Hz[0]) ** 2
        K = solve(text, "exact").tangent_stiffness()
        assert abs(w2 - lam[0]) < 6 * EXACT_FD * np.abs(K).max() / min(INERTIA[:3])
        assert bool(md.frequencies_Hz[0] < 0) is (not stable_exact)


def test_is_stable_on_matrices():
    # scaled to a unit diagonal, then the smallest eigenvalue of the symmetric part against
    # -tolerances.STABILITY_TOL
    eps = tol.STABILITY_TOL
    cases = [
        (np.diag([1.0, 2.0, 3.0]), True),
        (np.diag([1.0, -1e-3, 3.0]), False),
        (np.array([[1.0, 2.0], [2.0, 1.0]]), False),  # positive diagonal, eigenvalues 3 and -1
        (np.diag([1e6, 1e-3]), True),  # units differ by 1e9: the scaling keeps it stable
        (np.array([[1.0, 5.0], [-5.0, 1.0]]), True),  # skew part ignored: sym = I
        (np.array([[1.0, 1.0 + 2 * eps], [1.0 + 2 * eps, 1.0]]), False),  # min eig -2 eps
        (np.array([[1.0, 1.0 + 0.5 * eps], [1.0 + 0.5 * eps, 1.0]]), True),  # min eig -eps / 2
    ]
    def padded(K):  # one batch of 3 x 3: the 2 x 2 ones get a unit third row and column
        out = np.eye(3)
        out[:len(K), :len(K)] = K
        return out
    got = is_stable(np.array([padded(K) for K, _ in cases]))
    assert got.tolist() == [want for _, want in cases]


# -- a rotated mount, products of inertia ------------------------------------------------------

ROT = Rotation.from_euler("zyx", [35.0, -20.0, 50.0], degrees=True).as_matrix().T  # rows: u v w in PCS
PRODUCTS = (6.0, 9.0, 11.0, 0.4, -1.1, 0.6)


def general_mounts(dynamic=None) -> list[LinearMount]:
    """Three linear mounts at no symmetric places, one of them turned by ROT (a general rotation)."""
    return [LinearMount("front", (-180.0, 250.0, 120.0), (120.0, 90.0, 260.0), (0.4, 0.6, 0.5), ROT, dynamic),
            LinearMount("rear", (210.0, -40.0, 60.0), (80.0, 140.0, 200.0), (0.3, 0.3, 0.8), None, dynamic),
            LinearMount("side", (-60.0, -300.0, 150.0), (150.0, 60.0, 180.0), (0.2, 0.9, 0.4), None, dynamic)]


def test_a_rotated_mount_gives_the_hand_built_stiffness_and_frequencies():
    mounts = general_mounts()
    system = solve(model_text(mounts, mass=MASS, inertia=PRODUCTS))
    md = operating_modes(system, [None])[0]
    K = hand_stiffness(mounts)
    assert np.abs(system.tangent_stiffness() - K).max() < ROUND_OFF * np.abs(K).max()
    assert rel(md.frequencies_Hz, hand_frequencies(K, mass_matrix(MASS, PRODUCTS))) < ROUND_OFF
    # the turn matters: the same mount left parallel to the PCS gives other frequencies
    unturned = [dataclasses.replace(m, A=None) for m in mounts]
    assert rel(hand_frequencies(hand_stiffness(unturned), mass_matrix(MASS, PRODUCTS)), md.frequencies_Hz) > 1e-3


def test_with_products_of_inertia_ked_entries_go_negative_and_columns_sum_to_100():
    mounts = general_mounts()
    md = static_modes(model_text(mounts, mass=MASS, inertia=PRODUCTS))
    M6 = mass_matrix(MASS, PRODUCTS)
    lam, phi = eigh(hand_stiffness(mounts), M6)  # M-normalised: phi^T M phi = I
    want = 100.0 * phi * (M6 @ phi)  # KED_ij = 100 phi_ij (M phi_j)_i
    assert np.abs(md.ked_percent - want).max() < 100 * ROUND_OFF
    assert md.ked_percent.min() < -1e-3  # some entry clearly negative (products couple rx, ry, rz)
    assert np.abs(md.ked_percent.sum(axis=0) - 100.0).max() < 100 * ROUND_OFF
    # the decoupling is the largest entry of each column, the dominant coordinate its row
    assert md.decoupling_percent == tuple(md.ked_percent.max(axis=0))
    assert md.dominant == tuple(COORDINATES[i] for i in md.ked_percent.argmax(axis=0))


@pytest.mark.parametrize("kinematics", ["paper", "exact"])
@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_models_ked_and_frequencies_at_every_operating_point(path, kinematics):
    model = read_model(path)
    if model.powertrain.inertia is None:
        pytest.skip("no powertrain.inertia: no modes")
    system = analyse(model, options=Options(kinematics=kinematics))
    points = [None] + [c.name for c in system.cases]
    assert all(c.converged for c in system.cases)
    out = operating_modes(system, points)
    assert [m.name for m in out] == ["static"] + points[1:]
    K = system.tangent_stiffnesses(points, dynamic=True)
    for md, Kb, p in zip(out, K, points):
        M = system.mass_matrix(p)
        if not model.bodies:
            assert np.abs(md.ked_percent.sum(axis=0) - 100.0).max() < 100 * ROUND_OFF, md.name
        # the frequencies of an independent solve: the massless struts condensed by least
        # squares, scipy's generalized (non-symmetric) eigen solver on the bodies with a mass
        keep = np.flatnonzero(np.diag(M) > 0)
        drop = np.setdiff1d(np.arange(len(M)), keep)
        Kkk, Kkd, Kdk, Kdd = Kb[np.ix_(keep, keep)], Kb[np.ix_(keep, drop)], Kb[np.ix_(drop, keep)], Kb[np.ix_(drop, drop)]
        Kc = Kkk - Kkd @ np.linalg.lstsq(Kdd, Kdk, rcond=1e-12)[0] if drop.size else Kkk
        Mk = M[np.ix_(keep, keep)]
        lam, vec = eig(Kc, Mk)
        order = np.argsort(lam.real)
        lam, vec = lam.real[order], vec[:, order]
        if not model.bodies:
            assert rel(md.frequencies_Hz, _hz(lam)) < ROUND_OFF, md.name
        else:  # the powertrain's six among all the modes; a subframe takes some of their energy
            every = _hz(lam)
            for f, ked in zip(md.frequencies_Hz, md.ked_percent.T):
                j = int(np.argmin(np.abs(every - f)))
                assert abs(every[j] - f) < ROUND_OFF * f, md.name
                v = vec[:, j] * np.conj(vec[np.argmax(np.abs(vec[:, j])), j])
                v = v.real
                share = 100.0 * (v[:6] @ Mk[:6, :6] @ v[:6]) / (v @ Mk @ v)
                assert ked.sum() == pytest.approx(share, abs=1e-6), md.name
        assert md.stable, md.name


# -- paper against exact kinematics: the preload's geometric stiffness ---------------------------

def test_paper_and_exact_differ_only_by_the_preloads_geometric_stiffness():
    mounts = general_mounts()
    text = model_text(mounts, mass=MASS, inertia=PRODUCTS)
    Kp = solve(text, "paper").tangent_stiffness()
    Ke = solve(text, "exact").tangent_stiffness()
    Kg = preload_geometric_stiffness(mounts, MASS)
    scale = np.abs(Kp).max()
    assert np.abs(Kg).max() > 1e-4 * scale  # a real difference, far above the tolerance
    assert np.abs((Ke - Kp) - Kg).max() < EXACT_FD * scale
    # the difference scales with gravity, and vanishes with it
    Kp2 = solve(text, "paper", gravity=2 * G).tangent_stiffness()
    Ke2 = solve(text, "exact", gravity=2 * G).tangent_stiffness()
    assert np.abs(Kp2 - Kp).max() < ROUND_OFF * scale  # linear mounts: the paper's K is the elastic one
    assert np.abs((Ke2 - Kp2) - 2 * Kg).max() < EXACT_FD * scale
    f = {kin: static_modes(text, kin, gravity=0.0).frequencies_Hz for kin in ("paper", "exact")}
    assert rel(f["exact"], f["paper"]) < EXACT_FD
    with_weight = {kin: static_modes(text, kin).frequencies_Hz for kin in ("paper", "exact")}
    assert rel(with_weight["exact"], with_weight["paper"]) > 1e-5
    assert rel(with_weight["paper"], f["paper"]) < ROUND_OFF


# -- the torque roll axis ----------------------------------------------------------------------

@pytest.mark.parametrize("axis", [0, 1, 2])
def test_tra_along_a_principal_axis_is_that_axis_and_the_symmetric_etra_too(axis):
    e = np.eye(3)[axis]
    md = static_modes(model_text(four_mounts(), mass=MASS, inertia=INERTIA, crank_axis=2.5 * e))
    t = md.tra
    assert np.allclose(t.crank_axis, e, rtol=0, atol=1e-15)  # normalised
    assert np.abs(np.array(t.direction) - e).max() < ROUND_OFF
    assert np.abs(np.array(t.etra_direction) - e).max() < ROUND_OFF
    assert t.angle_deg < ANGLE_ROUND_OFF_DEG
    # the decoupled roll mode about e is all roll about the TRA; the others none
    share = np.array(t.roll_share_percent)
    roll = md.dominant.index(COORDINATES[3 + axis])
    assert abs(share[roll] - 100.0) < 100 * ROUND_OFF
    assert np.abs(np.delete(share, roll)).max() < 100 * ROUND_OFF


def test_tra_of_a_principal_axis_of_an_inertia_with_products():
    I = tensor(PRODUCTS)
    for e in np.linalg.eigh(I)[1].T:
        md = static_modes(model_text(general_mounts(), mass=MASS, inertia=PRODUCTS, crank_axis=e))
        assert abs(abs(np.array(md.tra.direction) @ e) - 1.0) < ROUND_OFF
        assert np.array(md.tra.direction) @ e > 0  # oriented with e


def test_tra_and_etra_at_a_known_angle():
    # the symmetric system (K = diag(Kx .. Krz), diagonal inertia) with the crank in the
    # horizontal plane at beta = 30 deg from Xp, e = (cos b, sin b, 0):
    #   TRA  ~ I^-1 e         = (cos b / Ixx, sin b / Iyy, 0)
    #   eTRA ~ rot. of K^-1 e = (cos b / Krx, sin b / Kry, 0)
    # the angle between them is the difference of their polar angles; a mode that is pure rx
    # (unit rotation) has the roll share (u^T M phi)^2 / (u^T M u phi^T M phi) =
    # Ixx tx^2 / (Ixx tx^2 + Iyy ty^2) with u = (0, TRA), pure ry Iyy ty^2 / (...), the rest 0.
    beta = np.radians(30.0)
    e = np.array([np.cos(beta), np.sin(beta), 0.0])
    md = static_modes(model_text(four_mounts(), mass=MASS, inertia=INERTIA, crank_axis=e))
    Ixx, Iyy = INERTIA[:2]
    kw = KT[2] * N_PER_MM
    kru, krv = KR[0] * NM_PER_DEG, KR[1] * NM_PER_DEG
    Krx = 4 * kw * (B_MM * 1e-3) ** 2 + 4 * kru
    Kry = 4 * kw * (A_MM * 1e-3) ** 2 + 4 * krv
    tra = np.array([np.cos(beta) / Ixx, np.sin(beta) / Iyy, 0.0])
    etra = np.array([np.cos(beta) / Krx, np.sin(beta) / Kry, 0.0])
    tra, etra = tra / np.linalg.norm(tra), etra / np.linalg.norm(etra)
    angle = np.degrees(np.arctan2(etra[1], etra[0]) - np.arctan2(tra[1], tra[0]))
    assert abs(angle) > 1.0  # a real angle (3.04 deg here)
    assert np.abs(np.array(md.tra.direction) - tra).max() < ROUND_OFF
    assert np.abs(np.array(md.tra.etra_direction) - etra).max() < ROUND_OFF
    assert abs(md.tra.angle_deg - abs(angle)) < 1e-7
    share = np.array(md.tra.roll_share_percent)
    denom = Ixx * tra[0] ** 2 + Iyy * tra[1] ** 2
    rx, ry = md.dominant.index("rx"), md.dominant.index("ry")
    assert abs(share[rx] - 100 * Ixx * tra[0] ** 2 / denom) < 100 * ROUND_OFF
    assert abs(share[ry] - 100 * Iyy * tra[1] ** 2 / denom) < 100 * ROUND_OFF
    assert np.abs(np.delete(share, [rx, ry])).max() < 100 * ROUND_OFF


def test_a_product_of_inertia_tilts_the_tra_by_a_known_angle():
    # crank along Xp, inertia with Ixz only: I^-1 e ~ (Izz, 0, -Ixz) (the inverse of the x-z
    # block [[Ixx, Ixz], [Ixz, Izz]] is [[Izz, -Ixz], [-Ixz, Ixx]] / det), tilted from Xp by
    # atan(|Ixz| / Izz); the symmetric mounts keep the eTRA on Xp, so the angle is that tilt
    Ixz = 1.5
    inertia = (INERTIA[0], INERTIA[1], INERTIA[2], 0.0, Ixz, 0.0)
    md = static_modes(model_text(four_mounts(), mass=MASS, inertia=inertia, crank_axis=[1, 0, 0]))
    want = np.array([inertia[2], 0.0, -Ixz]) / np.hypot(inertia[2], Ixz)
    assert np.abs(np.array(md.tra.direction) - want).max() < ROUND_OFF
    assert np.abs(np.array(md.tra.etra_direction) - [1, 0, 0]).max() < ROUND_OFF
    assert abs(md.tra.angle_deg - np.degrees(np.arctan(Ixz / inertia[2]))) < 1e-7


def test_no_crank_axis_no_tra():
    assert static_modes(model_text(four_mounts(), mass=MASS, inertia=INERTIA)).tra is None


# -- the dynamic factor ------------------------------------------------------------------------

def test_a_uniform_dynamic_factor_scales_every_frequency_by_its_square_root():
    # K = 1.3 K_static exactly in paper kinematics at the dead weight (no geometric stiffness):
    # w^2 scales by 1.3, the shapes and the KED do not change
    dyn = "{ translational = 1.3, rotational = 1.3 }"
    plain = static_modes(model_text(general_mounts(), mass=MASS, inertia=PRODUCTS))
    text = model_text(general_mounts(dyn), mass=MASS, inertia=PRODUCTS)
    scaled = static_modes(text)
    assert rel(scaled.frequencies_Hz, np.sqrt(1.3) * np.array(plain.frequencies_Hz)) < ROUND_OFF
    assert np.abs(scaled.ked_percent - plain.ked_percent).max() < 100 * ROUND_OFF
    # dynamic=False (pms modes --no-dynamic) is the static tangent stiffness
    assert rel(static_modes(text, dynamic=False).frequencies_Hz, plain.frequencies_Hz) < ROUND_OFF


def test_per_direction_dynamic_factors_act_in_each_mounts_local_frame():
    factors = [(1.2, 1.5, 2.0, 1.1, 1.3, 1.7)] * 3
    dyn = "{ translational = [1.2, 1.5, 2.0], rotational = [1.1, 1.3, 1.7] }"
    mounts = general_mounts(dyn)
    system = solve(model_text(mounts, mass=MASS, inertia=PRODUCTS))
    K = hand_stiffness(mounts, factors)
    assert np.abs(system.tangent_stiffness(dynamic=True) - K).max() < ROUND_OFF * np.abs(K).max()
    md = operating_modes(system, [None])[0]
    assert rel(md.frequencies_Hz, hand_frequencies(K, mass_matrix(MASS, PRODUCTS))) < ROUND_OFF
    # the symmetric system in closed form: each coordinate's stiffness takes its own factors
    sym = static_modes(model_text(four_mounts(dynamic=dyn), mass=MASS, inertia=INERTIA))
    want = symmetric_closed_form(kt=np.multiply(KT, factors[0][:3]), kr=np.multiply(KR, factors[0][3:]))
    got = by_coordinate(sym)
    assert rel([got[c] for c in COORDINATES], [want[c] for c in COORDINATES]) < ROUND_OFF


def test_the_dynamic_factor_leaves_the_geometric_stiffness_alone():
    # exact kinematics: the factors scale the slopes, not the preload's forces
    dyn = "{ translational = [1.2, 1.5, 2.0], rotational = [1.1, 1.3, 1.7] }"
    mounts = general_mounts(dyn)
    text = model_text(mounts, mass=MASS, inertia=PRODUCTS)
    Kp = solve(text, "paper").tangent_stiffness(dynamic=True)
    Ke = solve(text, "exact").tangent_stiffness(dynamic=True)
    Kg = preload_geometric_stiffness(mounts, MASS)
    assert np.abs(Kp - hand_stiffness(mounts, [(1.2, 1.5, 2.0, 1.1, 1.3, 1.7)] * 3)).max() < \
        ROUND_OFF * np.abs(Kp).max()
    assert np.abs((Ke - Kp) - Kg).max() < EXACT_FD * np.abs(Kp).max()


def _pms(args, cwd):
    """``pms ARGS`` in ``cwd`` (in the test process: ``run_pms`` of tests/conftest.py)."""
    return run_pms(*args, cwd=cwd)


def test_the_static_solve_ignores_the_dynamic_factor(tmp_path):
    # the paper's model (five-range curves, a strut) with a factor on every mount, strut mounts too
    plain = PAPER_MODEL.read_text()
    lines = []
    for line in plain.splitlines():
        lines.append(line)
        if line.startswith("orientation = "):
            lines.append("dynamic_factor = { translational = 1.3, rotational = 1.3 }")
    assert sum("dynamic_factor" in x for x in lines) == 4
    for name, text in (("plain", plain), ("dynamic", "\n".join(lines) + "\n")):
        (tmp_path / name).mkdir()
        (tmp_path / name / "m.toml").write_text(text)
    for fmt in ("text", "json", "csv"):
        out = [_pms(["solve", "m.toml", "--format", fmt], tmp_path / d) for d in ("plain", "dynamic")]
        assert out[0].returncode == out[1].returncode == 0, out[1].stderr
        assert out[0].stdout == out[1].stdout
    # ... and the modes take it: at the dead weight in paper kinematics every frequency times sqrt 1.3
    f = [json.loads(_pms(["modes", "m.toml", "--format", "json"], tmp_path / d).stdout)
         ["operating_points"][0]["frequencies_Hz"] for d in ("plain", "dynamic")]
    assert rel(f[1], np.sqrt(1.3) * np.array(f[0])) < ROUND_OFF


# -- a torque strut: condensation --------------------------------------------------------------

def test_a_pin_ended_strut_condenses_to_its_axial_series_spring():
    # a strut along Xp with translational stiffness only at both ends (no rotational): as a
    # two-force member it carries no lateral load (it pivots about P2 and follows P1 for free)
    # and axially its two bushes act in series, k = k1 k2 / (k1 + k2): the powertrain sees one
    # axial spring at P1.  The strut's free roll about P1P2 drops out of the condensation.
    k1, k2 = 1500.0, 300.0
    p1, p2 = CG_MM + [300.0, 0.0, -120.0], CG_MM + [450.0, 0.0, -120.0]
    strut = (f'[[strut]]\nname = "dogbone"\n'
             f'mount1 = {{ position = {_l(p1)}, translational = {{ u = {{ linear = {k1} }}, v = {{ linear = 400.0 }}, '
             f'w = {{ linear = 700.0 }} }} }}\n'
             f'mount2 = {{ position = {_l(p2)}, translational = {{ u = {{ linear = {k2} }}, v = {{ linear = 90.0 }}, '
             f'w = {{ linear = 120.0 }} }} }}\n')
    base = four_mounts(h_mm=50.0)
    md = static_modes(model_text(base, mass=MASS, inertia=PRODUCTS, struts=strut))
    series = LinearMount("series", tuple(p1 - CG_MM), (k1 * k2 / (k1 + k2), 0.0, 0.0))
    K = hand_stiffness(base + [series])
    assert rel(md.frequencies_Hz, hand_frequencies(K, mass_matrix(MASS, PRODUCTS))) < ROUND_OFF
    assert rel(md.frequencies_Hz, hand_frequencies(hand_stiffness(base), mass_matrix(MASS, PRODUCTS))) > 1e-3


def test_in_exact_kinematics_the_crank_axis_and_the_inertia_turn_with_the_powertrain(paper_model):
    # at a loaded point the powertrain has turned by R = exp(theta): the crank axis is R e and
    # the inertia R I R^T (scipy's rotation here, not the package's)
    system = analyse(paper_model, ["large_torque"], options=Options(kinematics="exact"))
    R = Rotation.from_rotvec(system.solution("large_torque")[3:6]).as_matrix()
    assert np.degrees(np.linalg.norm(system.solution("large_torque")[3:6])) > 1.0  # a real turn
    md = operating_modes(system, ["large_torque"])[0]
    e = R @ paper_model.powertrain.crank_axis
    assert np.abs(np.array(md.tra.crank_axis) - e).max() < 1e-12
    I = R @ paper_model.powertrain.inertia @ R.T
    tra = np.linalg.solve(I, e)
    assert np.abs(np.array(md.tra.direction) - tra / np.linalg.norm(tra)).max() < ROUND_OFF
