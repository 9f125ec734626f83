"""The requirements of a model checked on ``pms solve``'s answer: pass or fail per case, with
the margin, as text and as JSON.  (``pms sweep`` checks the same requirements on its arrays,
pms/studies/sweep.py.)"""

from __future__ import annotations

from typing import Any
from collections.abc import Sequence

import numpy as np

from pms_analytic.model.model import ModelError
from pms_analytic.model.requirements import CaseQuantities, Check, Requirement, check


def solved_quantities(system) -> CaseQuantities:
    """A solved system's cases as the (1, K, ...) arrays the requirements are checked on (SI)."""
    cases = system.cases
    mounts = tuple(m.name for m in cases[0].mounts) if cases else tuple(system.assembly.names)
    K, nc = len(cases), len(mounts)
    cg = np.array([c.cg_translation_m for c in cases]).reshape(1, K, 3)
    rot = np.array([c.cg_rotation_rad for c in cases]).reshape(1, K, 3)
    dfl = np.array([[m.deflection_m for m in c.mounts] for c in cases]).reshape(1, K, nc, 3)
    frc = np.array([[m.force_N for m in c.mounts] for c in cases]).reshape(1, K, nc, 3)
    conv = np.array([c.converged for c in cases], dtype=bool).reshape(1, K)
    return CaseQuantities(tuple(c.name for c in cases), mounts, cg, rot, dfl, frc, conv)


def check_solved(system, requirements: Sequence[Requirement]) -> list[Check]:
    """Every requirement checked on a ``SolvedSystem`` (the modes at its dead-weight point,
    with the dynamic factors, when a requirement needs them).  ModelError for a requirement
    on a mount the analysed system does not have."""
    freq = dec = None
    if any(r.per_mode for r in requirements):
        from pms_analytic.linear.modes import operating_modes

        m = operating_modes(system, [None])[0]
        freq = np.array(m.frequencies_Hz).reshape(1, 6)
        dec = np.array(m.decoupling_percent).reshape(1, 6)
    try:
        return check(tuple(requirements), solved_quantities(system), freq, dec)
    except KeyError as exc:
        raise ModelError(f"{system.model.source}: requirements: mount {exc.args[0]!r}: the analysed system has no "
                         f"such mount under --strut {system.options.strut}") from None


def check_rows(checks: list[Check], cases: Sequence[str]) -> list[dict[str, Any]]:
    """One entry per requirement and case it applies to (one per mode requirement): what
    was limited, the value, the limits, the margin (in the field's unit, ``unit``) and
    whether it holds; an engine-speed window also gives ``keep`` and its ``order``, ``rpm``
    and ``factor``."""
    out = []
    for c in checks:
        r = c.requirement
        base: dict[str, Any] = {"requirement": r.label, "quantity": r.quantity, "unit": r.unit, "mount": r.mount,
                "component": r.component, "mode": r.mode, "min": r.min_in_unit, "max": r.max_in_unit}
        if r.speed is not None:
            base |= {"keep": r.speed.keep, "order": r.speed.order, "rpm": [r.speed.rpm_min, r.speed.rpm_max],
                     "factor": r.speed.factor}
        if r.per_mode:
            items: list[tuple[str | None, int]] = [(None, 0)]
        else:
            items = [(name, k) for k, name in enumerate(cases) if c.applies[k]]
        values, margins = c.value_in_unit, c.margin_in_unit
        for name, k in items:
            v, m = float(values[0, k]), float(margins[0, k])
            out.append({**base, "case": name, "value": None if np.isnan(v) else v,
                        "margin": None if np.isnan(m) else m, "satisfied": bool(c.satisfied[0, k])})
    return out


def requirements_text(rows: list[dict[str, Any]]) -> str:
    """The table of ``check_rows`` for the text report."""
    if not rows:
        return ""
    head = ["requirement", "case", "value", "limits", "margin", ""]
    body = []
    for r in rows:
        lim = ((f"outside [{r['min']:g}, {r['max']:g}]" if r.get("keep") == "outside" else f"[{r['min']:g}, {r['max']:g}]")
               if r["min"] is not None and r["max"] is not None else
               f"<= {r['max']:g}" if r["max"] is not None else f">= {r['min']:g}")
        body.append([r["requirement"], r["case"] or "(modes)",
                     "n/a" if r["value"] is None else f"{r['value']:.4g}", f"{lim} {r['unit']}",
                     "n/a" if r["margin"] is None else f"{r['margin']:.4g}", "pass" if r["satisfied"] else "FAIL"])
    widths = [max(len(x[i]) for x in [head] + body) for i in range(len(head))]
    lines = ["Requirements (margin: the distance to the nearest limit, in its unit; negative fails)"]
    for row in [head, ["-" * w for w in widths]] + body:
        lines.append("  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))).rstrip())
    failed = sum(not r["satisfied"] for r in rows)
    lines.append(f"{len(rows) - failed} of {len(rows)} requirement checks pass" +
                 (f"; {failed} FAIL" if failed else ""))
    return "\n".join(lines) + "\n"


def solve_requirements(model, res, options, text: bool) -> tuple[dict[str, Any], list[str], bool]:
    """The model's [requirements] on ``pms solve``'s answer ``res`` (a ``SolvedSystem``):
    the JSON entries, the text lines (``text``: the text format; else none) and whether some
    requirement fails.  A requirement on a mount the strut model ``options.strut`` has not is
    not checked (named in the JSON and the text)."""
    from pms_analytic.model.requirements import on_mounts

    names = {m.name for m in res.cases[0].mounts} if res.cases else set(res.assembly.names)
    reqs, absent = on_mounts(model.requirements, names)
    rows = check_rows(check_solved(res, reqs), [c.name for c in res.cases])
    extra: dict[str, Any] = {"requirements": rows}
    if absent:
        extra["requirements_not_applicable"] = [r.label for r in absent]
    notes: list[str] = []
    if text:
        notes += ["", requirements_text(rows).rstrip("\n")] if rows else []
        if absent:
            notes.append(f"Not checked under --strut {options.strut} (the {options.strut} strut model has no such "
                         "mount; the exit status is as if they were absent): " + "; ".join(r.label for r in absent))
    return extra, notes, not all(r["satisfied"] for r in rows)
