"""The paper kinematics against the exact ones, as ``pms solve`` reports beside a paper-
kinematics answer: ``paper_vs_exact`` solves the exact kinematics (what MuJoCo checks) and
names each case whose answers differ by more than ``tolerances.PAPER_EXACT_MM`` /
``PAPER_EXACT_DEG``; ``far_beyond_small_angles`` names each case whose bodies turn so far that
the paper kinematics' answer is not meaningful (exit status 6 of ``pms solve``)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from pms.checks.statics import largest
from pms_analytic.model import tolerances as tol
from pms_analytic.model.model import Model
from pms_analytic.model.options import Options
from pms_analytic.model.results import CaseResult, ModelResult
from pms_analytic.model.tolerances import SMALL_ANGLE_LIMIT_DEG
from pms_analytic.statics.analysis import analyse

SMALL_ANGLE_BROKEN = 10.0  #: a paper-kinematics answer that turns a body this many times its small-angle range


def far_beyond_small_angles(cases: Sequence[CaseResult]) -> list[tuple[str, float]]:
    """(name, largest turn deg) of every case (``CaseResult``) flagged ``small_angle_exceeded``
    whose bodies turn more than SMALL_ANGLE_BROKEN x tolerances.SMALL_ANGLE_LIMIT_DEG."""
    out = []
    for c in cases:
        turn = max((math.hypot(*b.rotation_deg) for b in c.bodies), default=math.hypot(*c.cg_rotation_deg))
        if c.small_angle_exceeded and turn > SMALL_ANGLE_BROKEN * SMALL_ANGLE_LIMIT_DEG:
            out.append((c.name, turn))
    return out


def paper_vs_exact(model: Model, res: ModelResult, cases: Sequence[str] | None,
                   options: Options) -> tuple[dict[str, Any], list[str]]:
    """The paper-kinematics answers ``res`` beside the exact kinematics' (solved here, in
    milliseconds): the JSON entry and the text lines naming each case that differs by more
    than ``tolerances.PAPER_EXACT_MM`` / ``PAPER_EXACT_DEG``."""
    exact = analyse(model, cases, options=options.with_(kinematics="exact"))
    rows: list[dict[str, Any]] = []
    beyond: list[str] = []
    unsolved: list[str] = []
    ill: list[str] = []
    for cp, ce in zip(res.cases, exact.cases):
        if not (cp.converged and ce.converged) or ce.ill_posed:
            (ill if ce.ill_posed else unsolved).append(cp.name)
            rows.append({"case": cp.name, "compared": False})
            continue
        d = largest(cp, ce)
        over = d.exceeds(tol.PAPER_EXACT_MM, tol.PAPER_EXACT_DEG)
        rows.append({"case": cp.name, "compared": True, "max_mm": d.mm, "max_mm_in": d.mm_where, "max_deg": d.deg,
                     "max_deg_in": d.deg_where, "exceeds": over})
        if over:
            beyond.append(f"{cp.name} ({d.mm:.3g} mm in {d.mm_where}, {d.deg:.3g} deg in {d.deg_where})")
    limits = f"{tol.PAPER_EXACT_MM:g} mm / {tol.PAPER_EXACT_DEG:g} deg"
    lines = [""]
    if beyond:
        lines.append(f"Kinematics: the exact kinematics (finite rotations, what MuJoCo checks) differ from these paper-"
                     f"kinematics answers by more than {limits} in: " + "; ".join(beyond)
                     + ". Solve with --kinematics exact for those cases.")
    elif len(unsolved) + len(ill) < len(res.cases):
        lines.append(f"Kinematics: the exact kinematics (what MuJoCo checks) agree with these paper-kinematics answers "
                     f"within {limits} in every compared case.")
    if unsolved:
        lines.append("Kinematics: not compared (a kinematics did not converge): " + ", ".join(unsolved))
    if ill:
        lines.append("Kinematics: not compared (ill-posed in exact kinematics: a strut's roll is not determined): "
                     + ", ".join(ill))
    return {"tolerance_mm": tol.PAPER_EXACT_MM, "tolerance_deg": tol.PAPER_EXACT_DEG, "cases": rows}, lines
