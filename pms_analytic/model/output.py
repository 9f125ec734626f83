"""Writing results: text tables laid out like the paper's, JSON, and CSV."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Callable, Sequence
from typing import Any

from pms_analytic.model.operating import at_point, mount_laws, preloads
from pms_analytic.model.results import BodyPose, CaseResult, ModelResult, MountResult

FORMATS: tuple[str, ...] = ("text", "json", "csv")


def _mount_dict(m: MountResult) -> dict[str, Any]:
    return {
        "name": m.name,
        "deflection_mm": list(m.deflection_mm),
        "rotation_deg": list(m.rotation_deg),
        "force_N": list(m.force_N),
        "moment_Nm": list(m.moment_Nm),
        "range": {"translational": list(m.range_translational), "rotational": list(m.range_rotational)},
        "index_kind": {"translational": list(m.index_kind[:3]), "rotational": list(m.index_kind[3:])},
        "attachment_deflection_mm": list(m.attachment_deflection_mm),
        "attachment_rotation_deg": list(m.attachment_rotation_deg),
    }


FLAGS: tuple[str, ...] = ("ill_posed", "unstable", "extrapolated", "small_angle_exceeded")


def flags_dict(c: CaseResult) -> dict[str, bool]:
    """The case's flags by name (booleans; the warnings say the same in words)."""
    return {f: bool(getattr(c, f)) for f in FLAGS}


def case_dict(c: CaseResult) -> dict[str, Any]:
    """One case in the JSON schema of the CLI."""
    return {
        "name": c.name,
        "converged": c.converged,
        "iterations": c.iterations,
        "max_residual": c.max_residual,
        "cg": {"translation_mm": list(c.cg_translation_mm), "rotation_deg": list(c.cg_rotation_deg)},
        "mounts": [_mount_dict(m) for m in c.mounts],
        "warnings": list(c.warnings),
        "message": c.message,
        "strategy": c.strategy,
        "flags": flags_dict(c),
        "bodies": [{"name": b.name, "translation_mm": list(b.translation_mm), "rotation_deg": list(b.rotation_deg)}
                   for b in c.bodies],
    }


def result_dict(res: ModelResult) -> dict[str, Any]:
    """The whole result as the JSON schema of ``pms solve --format json``."""
    return {
        "model": res.model.name,
        "source": res.model.source,
        "options": res.options.as_dict(),
        "units": {"length": "mm", "angle": "deg", "force": "N", "moment": "N m", "residual": "N, N m"},
        "static": {
            "cg": {"translation_mm": list(res.static.cg_translation_mm), "rotation_deg": list(res.static.cg_rotation_deg)},
            "mounts": [_mount_dict(m) for m in res.static.mounts],
            "warnings": list(res.static.warnings),
            "extrapolated": res.static.extrapolated,
            "converged": res.static.converged,
            "iterations": res.static.iterations,
            "max_residual": res.static.max_residual,
            "bodies": [{"name": b.name, "translation_mm": list(b.translation_mm), "rotation_deg": list(b.rotation_deg)}
                       for b in res.static.bodies],
        },
        "cases": [case_dict(c) for c in res.cases],
    }


def json_text(obj: Any) -> str:
    """``json.dumps(obj, indent=2)``, the same text, written faster: with an indent the
    standard library encodes in Python, one generator per value; here each list of floats
    (most of a result) is joined in one go.  Anything but dicts with string keys, lists,
    tuples, strings, numbers, booleans and None goes to ``json.dumps`` itself."""
    try:
        out: list[str] = []
        _write_json(obj, "\n", out)
        return "".join(out)
    except _NotPlain:
        return json.dumps(obj, indent=2)


class _NotPlain(Exception):
    """A value ``json_text`` leaves to ``json.dumps``."""


_string: Callable[[str], str] = json.encoder.encode_basestring_ascii
_float = float.__repr__


def _json_float(v: float) -> str:
    if v != v:
        return "NaN"
    if v in (float("inf"), float("-inf")):
        return "Infinity" if v > 0 else "-Infinity"
    return _float(v)


#: the text of a scalar by its exact type (bool before int: a bool is an int)
_SCALARS: dict[type, Callable[[Any], str]] = {str: _string, float: _json_float, int: int.__repr__,
                                              bool: lambda v: "true" if v else "false", type(None): lambda v: "null"}
_FLOATS = {float}


def _scalars_text(o: list | tuple, sep: str) -> str | None:
    """The items of a non-empty list of scalars joined by ``sep``; None if some item is not one."""
    types = set(map(type, o))
    if types == _FLOATS:  # the common leaf: a vector
        text = sep.join(map(_float, o))
        return sep.join(map(_json_float, o)) if "n" in text else text  # nan or inf: their JSON names
    if types <= _SCALARS.keys():
        return sep.join([_SCALARS[type(v)](v) for v in o])
    return None


def _write_json(o: Any, nl: str, out: list[str]) -> None:
    """Append the JSON text of ``o`` (indented as ``json.dumps(indent=2)``) at the line break
    and indent ``nl`` of its level."""
    scalar = _SCALARS.get(type(o))
    if scalar is not None:
        out.append(scalar(o))
        return
    inner = nl + "  "
    sep = "," + inner
    if isinstance(o, (list, tuple)):
        if not o:
            out.append("[]")
            return
        text = _scalars_text(o, sep)
        if text is not None:
            out.append("[" + inner + text + nl + "]")
            return
        out.append("[" + inner)
        for i, v in enumerate(o):
            if i:
                out.append(sep)
            _write_json(v, inner, out)
        out.append(nl + "]")
    elif isinstance(o, dict):
        if not o:
            out.append("{}")
            return
        lead = "{" + inner
        for k, v in o.items():
            if type(k) is not str:
                raise _NotPlain
            key = lead + _string(k) + ": "
            lead = sep
            scalar = _SCALARS.get(type(v))
            if scalar is not None:
                out.append(key + scalar(v))
                continue
            if type(v) is list and v:  # a list of scalars in one piece
                text = _scalars_text(v, sep + "  ")
                if text is not None:
                    out.append(key + "[" + inner + "  " + text + inner + "]")
                    continue
            out.append(key)
            _write_json(v, inner, out)
        out.append(nl + "}")
    else:
        raise _NotPlain


def to_json(res: ModelResult) -> str:
    """JSON text of a result."""
    return json_text(result_dict(res)) + "\n"


CSV_COLUMNS = [
    "case", "converged", "iterations", "max_residual",
    "cg_x_mm", "cg_y_mm", "cg_z_mm", "cg_alpha_deg", "cg_beta_deg", "cg_gamma_deg",
    "mount", "u_mm", "v_mm", "w_mm", "ru_deg", "rv_deg", "rw_deg",
    "Fx_N", "Fy_N", "Fz_N", "Mx_Nm", "My_Nm", "Mz_Nm",
    "range_u", "range_v", "range_w", "range_ru", "range_rv", "range_rw",
    *FLAGS,
]
#: ``pms solve --format csv`` adds after CSV_COLUMNS (which a sweep's table shares) the tangent
#: rate of each curve at the operating deflection
TANGENT_COLUMNS = ["k_u_N_per_mm", "k_v_N_per_mm", "k_w_N_per_mm", "k_ru_Nm_per_deg", "k_rv_Nm_per_deg",
                   "k_rw_Nm_per_deg"]
#: then the deflection of each mount's attachment (body side, in series; 0 where it is rigid)
ATTACHMENT_COLUMNS = ["attachment_u_mm", "attachment_v_mm", "attachment_w_mm", "attachment_ru_deg",
                      "attachment_rv_deg", "attachment_rw_deg"]
SOLVE_CSV_COLUMNS = CSV_COLUMNS + TANGENT_COLUMNS + ATTACHMENT_COLUMNS  #: the columns of ``to_csv``

#: the static preload table (``pms solve --preloads``, and the spreadsheet's preloads sheet)
PRELOAD_COLUMNS = [
    "mount", "u_mm", "v_mm", "w_mm", "ru_deg", "rv_deg", "rw_deg",
    "Fu_N", "Fv_N", "Fw_N", "Mu_Nm", "Mv_Nm", "Mw_Nm",
    "k_u_N_per_mm", "k_v_N_per_mm", "k_w_N_per_mm", "k_ru_Nm_per_deg", "k_rv_Nm_per_deg", "k_rw_Nm_per_deg",
    "Fx_N", "Fy_N", "Fz_N", "Mx_Nm", "My_Nm", "Mz_Nm",
    "range_u", "range_v", "range_w", "range_ru", "range_rv", "range_rw",
]


def csv_bool(value: bool) -> str:
    """A boolean as CSV text: 'true' or 'false'."""
    return "true" if value else "false"


def _cell(v: Any) -> Any:
    """A value as CSV text: floats at full precision (repr), booleans 'true'/'false'."""
    if isinstance(v, bool):
        return csv_bool(v)
    return repr(v) if isinstance(v, float) else v


def csv_rows(res: ModelResult) -> list[list[Any]]:
    """The rows of ``to_csv`` (SOLVE_CSV_COLUMNS) as values: one per case and mount."""
    rows = []
    laws = mount_laws(res)
    for c in res.cases:
        head = [c.name, c.converged, c.iterations, c.max_residual, *c.cg_translation_mm, *c.cg_rotation_deg]
        for m, p in zip(c.mounts, at_point(res, c.mounts, laws)):
            rows.append(head + [m.name, *m.deflection_mm, *m.rotation_deg, *m.force_N, *m.moment_Nm,
                                *m.range_translational, *m.range_rotational, *(bool(getattr(c, f)) for f in FLAGS),
                                *p.tangent, *m.attachment_deflection_mm, *m.attachment_rotation_deg])
    return rows


def preload_rows(res: ModelResult) -> list[list[Any]]:
    """The rows of the static preload table (PRELOAD_COLUMNS) as values: one per mount."""
    return [[p.name, *p.deflection, *p.spring_force, *p.tangent, *p.force_N, *p.moment_Nm, *p.index]
            for p in preloads(res)]


def _csv(header: list[str], rows: list[list[Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows([[_cell(v) for v in r] for r in rows])
    return buf.getvalue()


def to_csv(res: ModelResult) -> str:
    """CSV text: one row per case and mount (the case's CG repeated on each of its rows)."""
    return _csv(SOLVE_CSV_COLUMNS, csv_rows(res))


def preloads_csv(res: ModelResult) -> str:
    """CSV text of the static preload table: one row per mount."""
    return _csv(PRELOAD_COLUMNS, preload_rows(res))


def preloads_json(res: ModelResult) -> str:
    """JSON text of the static preload table (``pms solve --preloads --format json``)."""
    return json.dumps({"model": res.model.name, "source": res.model.source, "options": res.options.as_dict(),
                       "static_converged": res.static.converged,
                       "preloads": [dict(zip(PRELOAD_COLUMNS, r)) for r in preload_rows(res)]}, indent=2) + "\n"


def num(value: float, decimals: int) -> str:
    """``value`` with ``decimals`` decimals, never '-0.00': a value that rounds to zero is
    printed without a sign."""
    text = f"{value:.{decimals}f}"
    return text[1:] if text.startswith("-") and float(text) == 0.0 else text


def indices_text(values: Sequence[int], kinds: Sequence[str]) -> str:
    """Ranges as '1 3 5'; a tabulated direction's segment as 's12' (its segment, not a Table 1
    range)."""
    return " ".join(f"s{v}" if k == "segment" else str(v) for v, k in zip(values, kinds))


def _row(cells: list[str], widths: list[int], label: bool) -> str:
    return "  ".join(c.ljust(w) if label and i == 0 else c.rjust(w)
                     for i, (c, w) in enumerate(zip(cells, widths))).rstrip()


def text_table(header: list[str], rows: list[list[str]], label: bool = True) -> list[str]:
    """Aligned text table; ``label``: the first column is a name (left-aligned)."""
    widths = [max(len(r[i]) for r in [header] + rows) for i in range(len(header))]
    return [_row(r, widths, label) for r in [header, ["-" * w for w in widths]] + rows]


def _rates(k: tuple[float, ...] | None, first: int) -> list[str]:
    return [] if k is None else [" ".join(_rate(v) for v in k[first:first + 3])]


def _rate(v: float) -> str:
    return num(v, 1) if abs(v) >= 10 else num(v, 3)


def _rate_head(rates: list, head: str) -> list[str]:
    return [] if not rates or rates[0] is None else [head]


def preload_text(res: ModelResult) -> list[str]:
    """The static (1 g) preload table as text lines: per mount, the deflection, the spring's
    force along its own axes (u v w) and the tangent rate of each curve at the dead weight,
    then the reaction in PCS; the rotational table too where a mount has a rotational
    deflection or couple."""
    pts = preloads(res)
    lines = ["Static preload at the dead weight (1 g): deflection in LCS (mm), the spring force along u v w (N), "
             "the tangent rate of each curve there (N/mm) and the reaction on the supported body (PCS, N)"]
    lines += text_table(["mount", "u", "v", "w", "Fu", "Fv", "Fw", "ku", "kv", "kw", "Fx", "Fy", "Fz"],
                    [[p.name, *(num(v, 3) for v in p.deflection[:3]), *(num(v, 2) for v in p.spring_force[:3]),
                      *(_rate(v) for v in p.tangent[:3]), *(num(v, 2) for v in p.force_N)] for p in pts])
    if any(any(v != 0.0 for v in p.deflection[3:] + p.moment_Nm) for p in pts):
        lines += ["", "Static preload, rotational: rotation in LCS (deg), the spring couple about u v w (N m), the "
                      "tangent rate (N m/deg) and the reaction couple (PCS, N m)"]
        lines += text_table(["mount", "ru", "rv", "rw", "Mu", "Mv", "Mw", "kru", "krv", "krw", "Mx", "My", "Mz"],
                        [[p.name, *(num(v, 4) for v in p.deflection[3:]), *(num(v, 3) for v in p.spring_force[3:]),
                          *(_rate(v) for v in p.tangent[3:]), *(num(v, 3) for v in p.moment_Nm)] for p in pts])
    return lines


def _body_lines(res: ModelResult | None, poses: Sequence[BodyPose], what: str) -> list[str]:
    """The [[body]] bodies' (subframes') displacements at their CG, PCS axes (none without
    such bodies)."""
    names = {b.name for b in res.model.bodies} if res is not None else set()
    rows = [[p.name, *(num(v, 3) for v in p.translation_mm), *(num(v, 4) for v in p.rotation_deg)]
            for p in poses if p.name in names]
    if not rows:
        return []
    return ["", f"Body {what}, at each body's CG (PCS)"] + text_table(
        ["body", "x (mm)", "y (mm)", "z (mm)", "rx (deg)", "ry (deg)", "rz (deg)"], rows)


def case_text(c: CaseResult, description: str = "", res: ModelResult | None = None) -> str:
    """One case as the paper lays out Tables 7 and 9 (CG table, then the mount table); with
    ``res`` (the result it belongs to) each direction's tangent rate beside its range."""
    what = f" ({description})" if description else ""
    status = (f"converged in {c.iterations} iterations ({c.strategy}), max residual {c.max_residual:.2g} N or N m"
              if c.converged else f"NOT CONVERGED after {c.iterations} iterations, max residual "
                                  f"{c.max_residual:.3g} N or N m: {c.message}")
    lines = [f"Load case {c.name}{what}: {status}", "",
             "CG displacement from the static equilibrium (PCS)"]
    t, r = c.cg_translation_mm, c.cg_rotation_deg
    lines += text_table(["xp (mm)", "yp (mm)", "zp (mm)", "alpha (deg)", "beta (deg)", "gamma (deg)"],
                    [[num(v, 3) for v in (*t, *r)]], label=False)
    lines += _body_lines(res, c.bodies, "displacement from the static equilibrium")
    own = _has_attachment(c.mounts)
    lines += ["", ("Mount deflection in LCS (the mount's own: static + load, mm; its attachment's below)" if own else
                   "Mount deflection in LCS (total: static + load, mm)")
              + " and reaction on the supported body (PCS, N); the tangent rate of each curve at that deflection (N/mm)"]
    rates = [p.tangent for p in at_point(res, c.mounts)] if res is not None else [None] * len(c.mounts)
    rows = [[m.name, *(num(v, 3) for v in m.deflection_mm), *(num(v, 2) for v in m.force_N),
             indices_text(m.range_translational, m.index_kind[:3]), *_rates(k, 0)] for m, k in zip(c.mounts, rates)]
    lines += text_table(["mount", "u", "v", "w", "Fx", "Fy", "Fz", "ranges u v w", *_rate_head(rates, "k u v w")], rows)
    if any(any(v != 0.0 for v in m.rotation_deg + m.moment_Nm) for m in c.mounts):
        lines += ["", "Mount rotation in LCS (total, deg) and reaction couple (PCS, N m); the tangent rate of each "
                      "curve there (N m/deg)"]
        rows = [[m.name, *(num(v, 4) for v in m.rotation_deg), *(num(v, 3) for v in m.moment_Nm),
                 indices_text(m.range_rotational, m.index_kind[3:]), *_rates(k, 3)] for m, k in zip(c.mounts, rates)]
        lines += text_table(["mount", "ru", "rv", "rw", "Mx", "My", "Mz", "ranges ru rv rw",
                         *_rate_head(rates, "k ru rv rw")], rows)
    if own:
        lines += [""] + attachment_text(c.mounts)
    for wmsg in c.warnings:
        lines.append(f"warning: {wmsg}")
    return "\n".join(lines) + "\n"


def _has_attachment(mounts: Sequence[MountResult]) -> bool:
    return any(any(v != 0.0 for v in m.attachment_deflection_m + m.attachment_rotation_rad) for m in mounts)


def attachment_text(mounts: Sequence[MountResult]) -> list[str]:
    """The attachments' (body side, in series) deflections as text lines: per mount with
    one, along u v w (mm) and about u v w (deg) of its LCS, and the total between the two
    bodies (the mount's own plus the attachment's)."""
    rows = [[m.name, *(num(v, 3) for v in m.attachment_deflection_mm), *(num(v, 4) for v in m.attachment_rotation_deg),
             *(num(a + b, 3) for a, b in zip(m.deflection_mm, m.attachment_deflection_mm))]
            for m in mounts if any(v != 0.0 for v in m.attachment_deflection_m + m.attachment_rotation_rad)]
    return (["Attachment (body side, in series) deflection in LCS (mm, deg) and the total u v w between the bodies "
             "(mount + attachment, mm)"]
            + text_table(["mount", "u", "v", "w", "ru", "rv", "rw", "total u", "total v", "total w"], rows))


def to_text(res: ModelResult, descriptions: dict[str, str] | None = None) -> str:
    """Text report of every case."""
    o = res.options
    head = [f"Model: {res.model.name} ({res.model.source})",
            f"Options: kinematics {o.kinematics}, strut {o.strut}, rotational {o.rotational}, method {o.method}",
            "Static equilibrium (weight alone, on the mount curves): CG sag "
            + ", ".join(num(v, 3) for v in res.static.cg_translation_mm) + " mm; rotation "
            + ", ".join(num(v, 4) for v in res.static.cg_rotation_deg) + " deg"
            + ("" if res.static.converged else " (NOT CONVERGED)")]
    head += _body_lines(res, res.static.bodies, "static sag under the weights (from the unloaded mounts)")
    head += [f"warning: {w}" for w in res.static.warnings]
    head += [""] + preload_text(res)
    if _has_attachment(res.static.mounts):
        head += ["", "At the dead weight:"] + attachment_text(res.static.mounts)
    if not res.cases:
        head.append("No load cases: the model has no [[load_case]] (or none was asked for); only the static "
                    "equilibrium is solved.")
    head.append("")
    descriptions = descriptions or {}
    return "\n".join(head) + "\n" + "\n".join(case_text(c, descriptions.get(c.name, ""), res) for c in res.cases)


def render(res: ModelResult, fmt: str, descriptions: dict[str, str] | None = None) -> str:
    """The result as ``fmt`` ('text', 'json' or 'csv')."""
    if fmt == "json":
        return to_json(res)
    if fmt == "csv":
        return to_csv(res)
    if fmt == "text":
        return to_text(res, descriptions)
    raise ValueError(f"format must be one of {', '.join(FORMATS)}: '{fmt}'")
