"""Independent checks of a solved case that use only what a result reports and the model's
data (geometry, curves, loads): the checker of the tests and the fuzzing.  Nothing here
calls the solver's kinematics or residual.

- ``imbalance`` (``static_imbalance`` for the static step): from the reported reactions
  (force_N, moment_Nm), the static deflections and the powertrain motion it rebuilds each
  body's balance in the kinematics' own terms; each strut's motion is recovered from its
  mount 2 deflections (mount 2 joins the strut to the fixed body);
- ``curve_error``: every reported reaction is the model's curve at the reported deflection,
  turned into PCS axes (constitutive law, eq 3 and 8-11);
- ``compatibility_error``: every reported deflection is what the reported motion of the
  bodies gives (eq 4, 7, 14-15 in the paper kinematics; finite rotations in the exact one).

Together: the reported motion produces the reported deflections, they produce the reported
reactions, and those balance the load.

``from_solution`` wraps a raw solver answer (unknowns x of a kinematics) as such a report,
for the tests that call the solver directly.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from scipy.spatial.transform import Rotation

from pms_analytic.model import tolerances as tol
from pms_analytic.model.model import GROUND, Model, connections
from pms_analytic.model.units import DEG, MM, deg, mm

#: Round-off of the re-check, N or N m.  It adds the same reactions as the solver in another
#: order and from values rounded through mm and deg: each term carries a relative error of a
#: few 1e-16, and there are at most ~30 terms of at most 1e6 N (100 times the paper model's
#: largest load, tests/test_hard_cases.py) or N m: below 3e-8; 1e-8 is met with room on
#: every model of the tests (measured: the re-check and the solver's residual differ by
#: < 1e-10 on the fuzz models).
ROUND_OFF_N = 1e-8
#: A converged answer must balance, re-checked, to the solver's own requirement.
CHECK_TOL = tol.RESIDUAL_TOL + ROUND_OFF_N
#: Round-off of a deflection rebuilt from the reported motion, mm or deg: positions of at
#: most 1e3 mm and angles of at most 180 deg carry relative errors of a few 1e-16 through the
#: unit conversions and the rotation maps: below 1e-11; 1e-9 leaves room.
ROUND_OFF_MM = 1e-9
ROUND_OFF_DEG = 1e-9


def _vec(v):
    return np.asarray(v, dtype=float)


def _rot(rotvec):
    return Rotation.from_rotvec(rotvec).as_matrix()


def imbalance(model: Model, res, case, load=None) -> float:
    """Largest unbalanced force (N) or moment (N m) of any body in ``case``, under its load
    case in ``model`` (or ``load``: (force, moment), N and N m, in addition to the weight)."""
    lc = model.case(case.name) if load is None else SimpleNamespace(force=_vec(load[0]), moment=_vec(load[1]))
    cg = model.powertrain.cg
    kin, strut_model = res.options.kinematics, res.options.strut
    weight = np.array([0.0, 0.0, -model.powertrain.mass * model.gravity])
    t = _vec(case.cg_translation_mm) * MM
    th = _vec(case.cg_rotation_deg) * DEG
    R_pt = _rot(th) if kin == "exact" else None
    worst = []

    def pt_point(p):
        """Current position of a powertrain point (VCS reference p), relative to the current CG."""
        r = p - cg
        return R_pt @ r if kin == "exact" else r

    def paper_arm(p, U):
        return (p - cg) + (0.0 if strut_model == "simplified" else U)

    # the powertrain: ordinary mounts, strut mount 1 (or the simplified strut mount)
    force = lc.force + weight
    moment = _vec(lc.moment).copy()
    on_pt = [(m.name, m.position) for m in model.mounts]
    if strut_model == "generic":
        on_pt += [(f"{s.name}/mount1", s.mount1.position) for s in model.struts]
    else:
        on_pt += [(s.name, s.simplified.position) for s in model.struts]
    for name, p in on_pt:
        m = case.mount(name)
        F, C = _vec(m.force_N), _vec(m.moment_Nm)
        force = force + F
        if kin == "exact":
            moment += np.cross(pt_point(p), F) + C
        else:
            F0 = _vec(res.static.mount(name).force_N)
            U = t + np.cross(th, p - cg)  # eq 4 about the Table 2 geometry
            moment += np.cross(p - cg, F0) + np.cross(paper_arm(p, U), F - F0) + C
    worst += [np.abs(force).max(), np.abs(moment).max()]

    # each strut: mount 1 acts on it with the opposite of its reaction on the powertrain
    if strut_model == "generic":
        for s in model.struts:
            m1, m2 = case.mount(f"{s.name}/mount1"), case.mount(f"{s.name}/mount2")
            dU2, dphi2 = _strut_motion(s, case, res)
            c0 = s.centre
            F1, C1 = -_vec(m1.force_N), -_vec(m1.moment_Nm)
            F2, C2 = _vec(m2.force_N), _vec(m2.moment_Nm)
            worst.append(np.abs(F1 + F2).max())
            if kin == "exact":
                Rs = _rot(dphi2)
                p2 = s.mount2.position + dU2  # the strut's point at P2, now
                cs = p2 - Rs @ (s.mount2.position - c0)
                p1 = cg + t + pt_point(s.mount1.position)  # mount 1's force acts at the powertrain point
                mom = np.cross(p1 - cs, F1) + C1 + np.cross(p2 - cs, F2) + C2
            else:
                F10 = -_vec(res.static.mount(f"{s.name}/mount1").force_N)
                F20 = _vec(res.static.mount(f"{s.name}/mount2").force_N)
                r1, r2 = s.mount1.position - c0, s.mount2.position - c0
                U2 = dU2
                U1 = U2 + np.cross(dphi2, r1 - r2)  # the strut point at P1 (eq 4)
                mom = (np.cross(r1, F10) + np.cross(r1 + U1, F1 - F10) + C1
                       + np.cross(r2, F20) + np.cross(r2 + U2, F2 - F20) + C2)
            worst.append(np.abs(mom).max())
    return float(max(worst))


def static_imbalance(model: Model, res) -> float:
    """Largest unbalanced force (N) or moment (N m) of any body under the weight alone, with
    the reported static reactions at the reference geometry (the Table 2 arms; the bodies
    have not moved from it)."""
    static = SimpleNamespace(name="static", cg_translation_mm=(0.0, 0.0, 0.0), cg_rotation_deg=(0.0, 0.0, 0.0),
                             mount=res.static.mount)
    return imbalance(model, res, static, load=(np.zeros(3), np.zeros(3)))


def _strut_motion(s, case, res):
    """The strut's motion from its mount 2 (strut to fixed body): the displacement of its
    point at P2 (m, PCS) and its rotation vector (rad)."""
    m2, st2 = case.mount(f"{s.name}/mount2"), res.static.mount(f"{s.name}/mount2")
    A2 = s.mount2.orientation
    dU2 = A2.T @ ((_vec(m2.deflection_mm) - _vec(st2.deflection_mm)) * MM)
    dphi2 = A2.T @ ((_vec(m2.rotation_deg) - _vec(st2.rotation_deg)) * DEG)
    return dU2, dphi2


def _base_rotations(model: Model, res, case) -> dict[int, np.ndarray]:
    """Rotation matrix of every body a mount's frame is fixed to (its side B): the ground and,
    in exact kinematics, each strut (recovered from its mount 2)."""
    R = {GROUND: np.eye(3)}
    if res.options.strut == "generic":
        for j, s in enumerate(model.struts):
            R[j + 1] = _rot(_strut_motion(s, case, res)[1]) if res.options.kinematics == "exact" else np.eye(3)
    return R


def curve_error(model: Model, res, case) -> float:
    """Largest difference (N or N m) between a reported reaction and the reaction that the
    model's curves give at the reported deflection: -R_B A^T f(U), -R_B A^T m(phi) (R_B the
    rotation of the mount's side B: identity in the paper kinematics)."""
    RB = _base_rotations(model, res, case)
    worst = 0.0
    for conn in connections(model, res.options.strut, res.options.rotational):
        m = case.mount(conn.name)
        AT = RB[conn.body_b] @ conn.mount.orientation.T
        f = [cv.force(d * MM) for cv, d in zip(conn.mount.translational, m.deflection_mm)]
        c = [cv.force(r * DEG) for cv, r in zip(conn.mount.rotational, m.rotation_deg)]
        worst = max(worst, np.abs(_vec(m.force_N) + AT @ f).max(), np.abs(_vec(m.moment_Nm) + AT @ c).max())
    return float(worst)


def compatibility_error(model: Model, res, case) -> tuple[float, float]:
    """Largest difference between a reported deflection and the one the reported motion
    gives: (mm, deg).  The powertrain moves by the reported CG translation and rotation; a
    strut by the motion its mount 2 reports (so mount 2 itself is not checked)."""
    exact = res.options.kinematics == "exact"
    cg = model.powertrain.cg
    t = _vec(case.cg_translation_mm) * MM
    th = _vec(case.cg_rotation_deg) * DEG
    struts = {}  # body index -> (reference point p2 (PCS), its displacement, rotation vector)
    if res.options.strut == "generic":
        for j, s in enumerate(model.struts):
            struts[j + 1] = (s.mount2.position - cg, *_strut_motion(s, case, res))

    def rotation(body):
        if body == GROUND:
            return np.zeros(3)
        return th if body == 0 else struts[body][2]

    def displacement(body, p):
        """Displacement of the point of ``body`` at PCS reference p: eq 4, or finite rotations."""
        if body == GROUND:
            return np.zeros(3)
        if body == 0:
            return t + (_rot(th) @ p - p if exact else np.cross(th, p))
        p2, dU2, dphi2 = struts[body]
        return dU2 + (_rot(dphi2) @ (p - p2) - (p - p2) if exact else np.cross(dphi2, p - p2))

    worst_mm = worst_deg = 0.0
    for conn in connections(model, res.options.strut, res.options.rotational):
        if conn.name.endswith("/mount2"):
            continue
        A, p = conn.mount.orientation, conn.position
        a, b = conn.body_a, conn.body_b
        if exact:  # U = A R_B^T (p_A - p_B), phi = A log(R_B^T R_A)
            RBt = _rot(rotation(b)).T
            dU = A @ RBt @ (displacement(a, p) - displacement(b, p))
            dphi = A @ Rotation.from_matrix(RBt @ _rot(rotation(a))).as_rotvec()
        else:  # eq 7, 14-15: U = A (U_A - U_B), phi = A (theta_A - theta_B)
            dU = A @ (displacement(a, p) - displacement(b, p))
            dphi = A @ (rotation(a) - rotation(b))
        m, st = case.mount(conn.name), res.static.mount(conn.name)
        worst_mm = max(worst_mm, np.abs(_vec(m.deflection_mm) - _vec(st.deflection_mm) - mm(dU)).max())
        worst_deg = max(worst_deg, np.abs(_vec(m.rotation_deg) - _vec(st.rotation_deg) - deg(dphi)).max())
    return float(worst_mm), float(worst_deg)


def assert_verified(model: Model, res, case) -> None:
    """A converged answer passes all three checks (balance, curves, compatibility)."""
    err = imbalance(model, res, case)
    assert err < CHECK_TOL, f"{case.name}: converged but unbalanced by {err:.3g} N or N m"
    err = curve_error(model, res, case)
    assert err < ROUND_OFF_N, f"{case.name}: a reported reaction is off its curve by {err:.3g} N or N m"
    e_mm, e_deg = compatibility_error(model, res, case)
    assert e_mm < ROUND_OFF_MM and e_deg < ROUND_OFF_DEG, (
        f"{case.name}: a reported deflection does not follow from the motion: {e_mm:.3g} mm, {e_deg:.3g} deg")


class _Mounts:
    """Named mount states in the units of a result (mm, deg, N, N m)."""

    def __init__(self, names, states):
        self._by_name = {
            n: SimpleNamespace(name=n, deflection_mm=tuple(mm(states.deflection[i])),
                               rotation_deg=tuple(deg(states.rotation[i])), force_N=tuple(states.force[i]),
                               moment_Nm=tuple(states.moment[i]))
            for i, n in enumerate(names)}

    def mount(self, name):
        return self._by_name[name]


def from_solution(kin, x: np.ndarray, case_name: str, kinematics: str, strut: str = "generic",
                  rotational: str = "all"):
    """(res, case) for the checks above from a kinematics ``kin`` and its unknowns x (n,) of
    one case: the report a result would hold (reactions and deflections from ``kin.mounts``,
    the static ones at x = 0, the reference pose)."""
    names = kin.asm.names
    t, th = kin.cg(x)
    case = _Mounts(names, kin.mounts(x))
    case.name, case.cg_translation_mm, case.cg_rotation_deg = case_name, tuple(mm(t)), tuple(deg(th))
    res = SimpleNamespace(options=SimpleNamespace(kinematics=kinematics, strut=strut, rotational=rotational),
                          static=_Mounts(names, kin.mounts(np.zeros_like(x))))
    return res, case
