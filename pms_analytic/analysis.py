"""The model chain: model + options -> static step -> each load case solved -> results.

    result = analyse(read_model("models/shangguan2011.toml"), strut="generic")
    result.case("typical1").cg_translation_mm
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .assembly import Assembly, StaticState, assemble, static_step
from .exact import ExactKinematics
from .kinematics import Kinematics, MountStates, PaperKinematics
from .model import ROTATIONAL_SETS, STRUT_MODELS, Model, ModelError
from .results import CaseResult, ModelResult, Options, StaticResult, body_poses, cg_result, mount_results
from .solver import METHODS, solve_step
from . import tolerances as tol
from .units import deg, mm

KINEMATICS: dict[str, type] = {"paper": PaperKinematics, "exact": ExactKinematics}


def check_options(options: Options) -> None:
    """Raise ModelError for an option value that does not exist."""
    for key, value, allowed in (("kinematics", options.kinematics, tuple(KINEMATICS)),
                                ("strut", options.strut, STRUT_MODELS),
                                ("rotational", options.rotational, ROTATIONAL_SETS),
                                ("method", options.method, METHODS)):
        if value not in allowed:
            raise ModelError(f"option {key}: must be one of {', '.join(allowed)}, got '{value}'")


def static_ranges_check(asm: Assembly, static: StaticState) -> None:
    """The paper's static step assumes every spring in its linear range; a static deflection
    outside it is an error that names the mount and direction."""
    curves = asm.springs
    flat = np.concatenate([static.e0_t.reshape(-1), static.e0_r.reshape(-1)])
    nt = static.e0_t.size
    lin = curves.segments(np.zeros_like(flat))
    low = curves.segments(flat - tol.STATIC_RANGE_SLACK)
    high = curves.segments(flat + tol.STATIC_RANGE_SLACK)
    for i in np.flatnonzero((low != lin) & (high != lin)):
        kind, unit, conv = ("translational", "mm", mm) if i < nt else ("rotational", "deg", deg)
        c, k = divmod(int(i) % nt, 3)
        bp = curves.breakpoints[i]
        lo = conv(bp[lin[i] - 1]) if lin[i] > 0 else -np.inf
        hi = conv(bp[lin[i]]) if lin[i] < bp.size else np.inf
        src = asm.model.source or asm.model.name
        raise ModelError(
            f"{src}: mount '{asm.conns[c].name}' {kind}.{'uvw'[k]}: the static deflection "
            f"{conv(flat[i]):.4g} {unit} lies outside the linear range ({lo:g}, {hi:g}] {unit}; "
            "the paper's method assumes the dead weight inside it"
        )


def analyse(model: Model, cases: Sequence[str] | None = None, *, kinematics: str = "paper",
            strut: str = "generic", rotational: str | None = None, method: str = "newton") -> ModelResult:
    """Solve the load cases of ``model`` (all of them, or those named in ``cases``).

    Args:
        model: the system (SI, from ``reader.read_model``).
        cases: load case names, or None for every case in the file.
        kinematics: 'paper' (method.md section 5) or 'exact' (finite rotations).
        strut: 'generic' or 'simplified' (the conventional model).
        rotational: 'all', 'strut-mount1' or 'none' for generic (None: 'all'); the simplified
            model has no rotational stiffness, so only None or 'none' go with it.
        method: 'newton' or 'range-iteration'.
    Returns:
        ModelResult in mm, deg, N, N m.
    """
    if strut == "simplified" and rotational not in (None, "none"):
        raise ModelError(f"option rotational: '{rotational}' does not apply to the simplified strut model "
                         "(it has no rotational stiffness at all)")
    rotational = rotational or ("none" if strut == "simplified" else "all")
    options = Options(kinematics, strut, rotational, method)
    check_options(options)
    asm = assemble(model, strut, rotational)
    static = static_step(asm)
    static_ranges_check(asm, static)
    singular = static.free_modes.shape[1] > 0
    selected = [model.case(name) for name in cases] if cases else list(model.load_cases)
    kin: Kinematics = KINEMATICS[kinematics](asm, static, selected)
    outcomes = solve_step(kin, np.zeros((len(selected), asm.n)), method, singular=singular)
    results = []
    for case, out in zip(selected, outcomes):
        warnings = list(kin.warnings)
        turn = _largest_turn_deg(out.x)
        if kinematics == "paper" and turn > tol.SMALL_ANGLE_LIMIT_DEG:
            warnings.append(f"a body turns {turn:.1f} deg, beyond the small-angle range of the paper kinematics "
                            f"({tol.SMALL_ANGLE_LIMIT_DEG:g} deg): this root of eq 29 may not be unique or "
                            "physical; use --kinematics exact")
        if not out.converged:
            warnings.append(f"NOT CONVERGED: {out.message}; max residual {out.max_residual:.3g} N or N m")
        t, r = cg_result(*kin.cg(out.x))
        results.append(CaseResult(case.name, out.converged, out.iterations, out.max_residual, t, r,
                                  mount_results(asm.names, kin.mounts(out.x)), tuple(warnings), out.message,
                                  out.strategy, body_poses(["powertrain"] + asm.strut_names, out.x)))
    return ModelResult(model.name, model.source, options, _static_result(asm, static), tuple(results))


def _largest_turn_deg(x: np.ndarray) -> float:
    """Largest rotation of any body in x (n,), deg."""
    return float(deg(np.linalg.norm(x.reshape(-1, 6)[:, 3:], axis=1).max()))


def _static_result(asm: Assembly, static: StaticState) -> StaticResult:
    """The static step in the result's units; every spring is in its linear range there."""
    AT = np.transpose(asm.A, (0, 2, 1))
    nc = len(asm.conns)

    linear = (asm.springs.segments(np.zeros(6 * nc)) + asm.springs.range_base).reshape(2, nc, 3)
    states = MountStates(static.e0_t, static.e0_r,
                         -np.einsum("cij,cj->ci", AT, static.f0_t), -np.einsum("cij,cj->ci", AT, static.f0_r),
                         linear[0], linear[1])
    t, r = cg_result(static.q[:3], static.q[3:6])
    return StaticResult(t, r, mount_results(asm.names, states))

