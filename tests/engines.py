"""What the engine-equality tests (tests/test_compiled_paper.py, tests/test_compiled_exact.py)
share: how well the answers of a case that did not converge are determined at all.

Such a case reports the last equilibrium below a limit point (load stepping stalled: a strut
buckling, a load the curves cannot carry), where the tangent stiffness is nearly singular,
so round-off moves its state, and the number of iterations it took to get there, far more
than a converged state's.  ``round_off_spread`` measures that on the numpy engine itself:
every load changed by ``NUDGE`` relative, the largest change of each field over the cases
that did not converge.  Measured: a strut near buckling on transverse_3mount_hydraulic
(exact kinematics) moves 1.1e-3 deg; a random model's stalled cases (paper kinematics) move
9e-4 mm and take 45 instead of 47 iterations.  ``static_round_off_messages`` gives what the
numpy path says of such a case from the compiled static step's state, which differs from
numpy's by round-off (6e-15 m on transverse_subframe): at a limit point that decides even
how the last load increment fails (there, "no convergence in 30 iterations" instead of "no
step reduces the residual", the same stall point).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from pms_analytic.model.design import effects
from pms_analytic.model.model import load_matrix
from pms_analytic.model.options import Options
from pms_analytic.statics import batch
from pms_analytic.statics.assembly import assemble
from pms_analytic.statics.batch import DesignResults, solve_designs

#: the relative change of every load with which ``round_off_spread`` probes a state
NUDGE = 1e-14
#: the fields ``round_off_spread`` measures
FIELDS = ("cg_mm", "deflection_mm", "cg_deg", "rotation_deg", "force_N", "moment_Nm", "max_residual", "iterations")


def round_off_spread(model, options: Options, parameters: Sequence, values: np.ndarray,
                     numpy: DesignResults) -> dict[str, float]:
    """Per field of FIELDS, the largest change of the numpy engine's answers ``numpy`` (of
    ``model``, ``options``, ``parameters``, ``values``) over the cases that did not converge
    when every load is changed by +-NUDGE relative; all zero when every case converged."""
    spread = dict.fromkeys(FIELDS, 0.0)
    designs = np.flatnonzero((~numpy.converged).any(axis=1))  # only these are solved again
    if not designs.size:
        return spread
    rows = ~numpy.converged[designs]
    values = np.asarray(values, dtype=float).reshape(numpy.converged.shape[0], -1)[designs]
    for k in (1.0 + NUDGE, 1.0 - NUDGE):
        cases = tuple(replace(c, force=c.force * k, moment=c.moment * k) for c in model.load_cases)
        nudged = solve_designs(replace(model, load_cases=cases), replace(options, engine="numpy"), parameters, values)
        for f in FIELDS:
            a = np.asarray(getattr(nudged, f), dtype=float)
            b = np.asarray(getattr(numpy, f), dtype=float)[designs]
            spread[f] = max(spread[f], float(np.nanmax(np.abs(a - b)[rows], initial=0.0)))
    return spread


def static_round_off_messages(model, options: Options, parameters: Sequence, values: np.ndarray,
                              numpy: DesignResults) -> dict[tuple[int, int], set[str]]:
    """Per case that did not converge in ``numpy`` (the numpy engine's answers), the messages
    the numpy path gives it: from its own static step and from the compiled one's (the
    round-off by which the two static steps differ)."""
    out = {k: {why} for k, why in numpy.messages.items()}
    if not out:
        return out
    asm = assemble(model, options.strut, options.rotational_set)
    cases = list(model.load_cases)
    eff = effects(parameters, values, asm.conns, [s.name for s in model.struts], [c.name for c in cases])
    geo = batch.geometry(asm, eff)
    static = batch.static_steps_compiled(asm, geo, eff, model.gravity)
    keys = sorted(out)
    design = np.array([d for d, _ in keys])
    base = load_matrix(cases)
    loads = np.array([base[k] * eff.load_scale[d, k] for d, k in keys])
    rows = batch._numpy_rows(asm, geo, static, eff, loads, design, options.kinematics, False)
    for i, key in enumerate(keys):
        if i in rows["messages"]:
            out[key].add(rows["messages"][i])
    return out
