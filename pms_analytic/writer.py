"""Writing a model back to a model file (TOML, docs/model-format.md), at full precision.

``model_toml(model)`` is the text that ``reader.parse_model`` reads back into the same
model (to round-off of the unit conversion): every number is written with ``repr``, every
mount's position and orientation (as a matrix) explicitly, a five-range curve as its
stiffnesses and tuning points, a tabulated or pchip curve as the points of its law.  It is
how a design (``design.apply_design``) or an optimum becomes a file that ``pms solve`` and
``pms modes`` can re-check.
"""

from __future__ import annotations

import json

import numpy as np

from . import units
from .curves import Curve, Pchip
from .model import Model, Mount
from .requirements import Requirement


def _num(x: float) -> str:
    x = float(x)
    return repr(x) if x != 0.0 else "0.0"


def _vec(v) -> str:
    return "[" + ", ".join(_num(x) for x in np.asarray(v, dtype=float).reshape(-1)) + "]"


def _str(s: str) -> str:
    return json.dumps(s)  # a TOML basic string is a JSON string


def curve_toml(curve: Curve | Pchip, x_unit: float, k_unit: float) -> str | None:
    """One curve as an inline table in the file's units (x_unit: SI per file unit of
    deflection, k_unit: of stiffness); None for a curve with no stiffness."""
    if curve.is_zero:
        return None
    f_unit = x_unit * k_unit
    if isinstance(curve, Curve) and curve.kind == "five-range":
        k = [s / k_unit for s in curve.slopes]
        t = [b / x_unit for b in curve.breakpoints]
        return f"{{ stiffness = {_vec(k)}, tuning = {_vec(t)} }}"
    if isinstance(curve, Curve) and curve.kind == "linear":
        return f"{{ linear = {_num(curve.slopes[0] / k_unit)} }}"
    xs = sorted(set([*curve.breakpoints, *curve.data_range]))
    pts = ", ".join(f"[{_num(x / x_unit)}, {_num(curve.force(x) / f_unit)}]" for x in xs)
    interp = ', interpolation = "pchip"' if isinstance(curve, Pchip) else ""
    return f"{{ points = [{pts}]{interp} }}"


def _mount_lines(m: Mount, head: str, named: bool, rotational: bool = True) -> list[str]:
    lines = [head]
    if named:
        lines.append(f"name = {_str(m.name)}")
    lines.append(f"position = {_vec(np.asarray(m.position) / units.MM)}")
    lines.append("orientation = { matrix = [" + ", ".join(_vec(r) for r in np.asarray(m.orientation)) + "] }")
    groups = [("translational", m.translational, units.MM, units.N_PER_MM)]
    if rotational:
        groups.append(("rotational", m.rotational, units.DEG, units.NM_PER_DEG))
    for group, curves, xu, ku in groups:
        for d, c in zip("uvw", curves):
            text = curve_toml(c, xu, ku)
            if text is not None:
                lines.append(f"{group}.{d} = {text}")
    damp = []
    if m.damping_translational is not None:
        damp.append(f"translational = {_vec(np.asarray(m.damping_translational) / units.N_PER_MM)}")
    if m.damping_rotational is not None:
        damp.append(f"rotational = {_vec(np.asarray(m.damping_rotational) / units.NM_PER_DEG)}")
    if damp:
        lines.append("damping = { " + ", ".join(damp) + " }")
    if any(f != 1.0 for f in m.dynamic_factor):
        lines.append(f"dynamic_factor = {{ translational = {_vec(m.dynamic_factor[:3])}, "
                     f"rotational = {_vec(m.dynamic_factor[3:])} }}")
    return lines


def _requirement_line(r: Requirement) -> tuple[str, str]:
    """(table, inline table) of one requirement in the [requirements] layout."""
    parts = []
    if r.quantity == "mount_deflection_mm":
        table = "travel"
        parts += [f"mount = {_str(r.mount)}", f"direction = {_str(r.component)}"]
    elif r.quantity == "mount_force_N":
        table = "force"
        parts += [f"mount = {_str(r.mount)}", f"component = {_str(r.component)}"]
    elif r.quantity in ("cg_translation_mm", "cg_rotation_deg"):
        table = "cg"
        comp = r.component if r.component != "magnitude" else (
            "translation" if r.quantity == "cg_translation_mm" else "rotation")
        parts.append(f"component = {_str(comp)}")
    elif r.quantity == "frequency_Hz":
        table = "frequency"
        parts.append(f"mode = {r.mode}")
    elif r.quantity == "decoupling_percent":
        table = "decoupling"
        parts.append(f"mode = {r.mode}")
    else:  # mount_travel_mm has no [requirements] table of its own: written as a deflection window
        table = "travel"
        parts += [f"mount = {_str(r.mount)}", f"direction = {_str(r.component)}"]
    if r.cases is not None:
        parts.append("cases = [" + ", ".join(_str(c) for c in r.cases) + "]")
    if r.min is not None:
        parts.append(f"min = {_num(r.min)}")
    if r.max is not None:
        parts.append(f"max = {_num(r.max)}")
    return table, "{ " + ", ".join(parts) + " }"


def model_toml(model: Model, header: str = "") -> str:
    """The model as a model file's text (see the module docstring); ``header`` becomes
    comment lines at the top."""
    out = [f"# {line}" for line in header.splitlines()]
    out += ["[model]", f"name = {_str(model.name)}", f"gravity = {_num(model.gravity)}", "", "[powertrain]"]
    pt = model.powertrain
    out += [f"mass = {_num(pt.mass)}", f"cg = {_vec(np.asarray(pt.cg) / units.MM)}"]
    if pt.inertia is not None:
        I = np.asarray(pt.inertia)
        out.append(f"inertia = {_vec([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])}")
        if pt.inertia_assumed:
            out.append("inertia_assumed = true")
    if pt.crank_axis is not None:
        out.append(f"crank_axis = {_vec(pt.crank_axis)}")
    for m in model.mounts:
        out += [""] + _mount_lines(m, "[[mount]]", True)
    for s in model.struts:
        out += ["", "[[strut]]", f"name = {_str(s.name)}"]
        out += [""] + _mount_lines(s.mount1, "[strut.mount1]", False)
        out += [""] + _mount_lines(s.mount2, "[strut.mount2]", False)
        if s.simplified is not None:
            out += [""] + _mount_lines(s.simplified, "[strut.simplified]", False, rotational=False)
    for c in model.load_cases:
        out += ["", "[[load_case]]", f"name = {_str(c.name)}"]
        if c.description:
            out.append(f"description = {_str(c.description)}")
        out += [f"force = {_vec(c.force)}", f"moment = {_vec(c.moment)}"]
    if model.requirements:
        tables: dict[str, list[str]] = {}
        for r in model.requirements:
            t, line = _requirement_line(r)
            tables.setdefault(t, []).append(line)
        out += ["", "[requirements]"]
        for t, lines in tables.items():
            out.append(f"{t} = [")
            out += [f"  {line}," for line in lines]
            out.append("]")
    return "\n".join(out) + "\n"
