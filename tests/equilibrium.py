"""An equilibrium check that uses only what a result reports and the model's geometry: the
independent residual of the tests and the fuzzing.

From the reported reactions (force_N, moment_Nm), the static deflections and the powertrain
motion it rebuilds each body's balance in the kinematics' own terms; each strut's motion is
recovered from its mount 2 deflections (mount 2 joins the strut to the fixed body).  It does
not call the solver's kinematics.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from pms_analytic.model import Model
from pms_analytic.results import CaseResult, ModelResult
from pms_analytic.units import DEG, MM


def _vec(v):
    return np.asarray(v, dtype=float)


def _rot(rotvec):
    return Rotation.from_rotvec(rotvec).as_matrix()


def imbalance(model: Model, res: ModelResult, case: CaseResult) -> float:
    """Largest unbalanced force (N) or moment (N m) of any body in ``case``."""
    lc = model.case(case.name)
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
            st2 = res.static.mount(f"{s.name}/mount2")
            A2 = s.mount2.orientation
            dU2 = A2.T @ ((_vec(m2.deflection_mm) - _vec(st2.deflection_mm)) * MM)
            dphi2 = A2.T @ ((_vec(m2.rotation_deg) - _vec(st2.rotation_deg)) * DEG)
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
                F20 = _vec(st2.force_N)
                r1, r2 = s.mount1.position - c0, s.mount2.position - c0
                U2 = dU2
                U1 = U2 + np.cross(dphi2, r1 - r2)  # the strut point at P1 (eq 4)
                mom = (np.cross(r1, F10) + np.cross(r1 + U1, F1 - F10) + C1
                       + np.cross(r2, F20) + np.cross(r2 + U2, F2 - F20) + C2)
            worst.append(np.abs(mom).max())
    return float(max(worst))
