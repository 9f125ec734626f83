"""Writing a model back to a model file (TOML, docs/model-format.md), at full precision.

``model_toml(model)`` is the text that ``reader.parse_model`` reads back into the same
model (to round-off of the unit conversion): every number is written with ``repr``, every
mount's position and orientation (as a matrix) explicitly, a five-range curve as its
stiffnesses and tuning points, a tabulated or pchip curve as the points of its law, the
damping, dynamic and loss factors.  It is how a design (``design.apply_design``) or an optimum
becomes a file that ``pms solve`` and ``pms modes`` can re-check.

``model_toml(model, original=Original(...))`` writes a model edited from a file: every value
the edit left unchanged is written as the file wrote it (a curve's ``file`` with its
``interpolation``, ``zero`` and ``branch``, the path rebased to the new file's folder; an
orientation's direction angles; the descriptions; the requirements), so that the written
file reads back to exactly the edited model; a value the edit changed is written from the
model, and a measured curve the edit changed gets a comment saying that it is written as the
points of its law instead of its file.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pms_analytic.model import units
from pms_analytic.model.curves import Curve, Pchip, SpringLaw
from pms_analytic.model.dynamic import DIRECTIONS, DynamicTable, Hydraulic, Maxwell
from pms_analytic.model.model import DEFAULT_BETWEEN, Model, Mount
from pms_analytic.model.requirements import Requirement


def _num(x: float) -> str:
    x = float(x)
    return repr(x) if x != 0.0 else "0.0"


def _vec(v: Any) -> str:
    return "[" + ", ".join(_num(x) for x in np.asarray(v, dtype=float).reshape(-1)) + "]"


def _str(s: str) -> str:
    return json.dumps(s)  # a TOML basic string is a JSON string


@dataclass(frozen=True)
class Original:
    """The file a model was read from, for ``model_toml`` to keep what an edit left alone.

    Attributes:
        model: the model as read from the file (SI).
        raw: the file's TOML as parsed (``tomllib``), in the file's units.
        files: each curve ``file`` value of the file -> the path to write instead (relative to
            the written file's folder); a value not listed is written as it is.
    """

    model: Model
    raw: dict
    files: dict[str, str] = field(default_factory=dict)


def _key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else _str(k)


def raw_toml(value: Any) -> str:
    """A value parsed from TOML written back as inline TOML (tables inline, numbers with repr)."""
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_key(k)} = {raw_toml(v)}" for k, v in value.items()) + " }" if value else "{}"
    if isinstance(value, list):
        return "[" + ", ".join(raw_toml(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return _num(value)
    return _str(str(value))


def curve_files(raw: Any) -> list[str]:
    """Every curve ``file`` value in a parsed model file (``Original.files`` maps them)."""
    if isinstance(raw, dict):
        own = [raw["file"]] if isinstance(raw.get("file"), str) else []
        return own + [f for k, v in raw.items() if k != "file" for f in curve_files(v)]
    if isinstance(raw, list):
        return [f for v in raw for f in curve_files(v)]
    return []


def _same(a: Any, b: Any) -> bool:
    if a is None or b is None:
        return a is b
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.shape(a) == np.shape(b) and bool(np.array_equal(a, b))
    return a == b


def curve_toml(curve: SpringLaw, x_unit: float, k_unit: float) -> str | None:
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


class _Keep:
    """Which values of one table to write as the original file wrote them: ``raw`` the
    table's parsed TOML (or {}), ``old`` the object read from it (or None)."""

    def __init__(self, raw: Any, old: Any, files: dict[str, str]):
        self.raw = raw if isinstance(raw, dict) else {}
        self.old = old
        self.files = files

    def value(self, key: str, new: Any, old: Any) -> str | None:
        """The file's text of ``key`` when ``new`` equals ``old`` (unchanged), else None."""
        if self.old is not None and key in self.raw and _same(new, old):
            return raw_toml(self._rebased(self.raw[key]))
        return None

    def absent(self, key: str, new: Any, old: Any) -> bool:
        """True when the file left ``key`` out (its default) and the edit did not change it."""
        return self.old is not None and key not in self.raw and _same(new, old)

    def _rebased(self, value: Any) -> Any:
        if isinstance(value, dict):
            return {k: (self.files.get(v, v) if k == "file" and isinstance(v, str) else self._rebased(v))
                    for k, v in value.items()}
        return value

    def sub(self, group: str, d: str) -> Any:
        table = self.raw.get(group)
        return table.get(d) if isinstance(table, dict) else None


def _inertia(I: np.ndarray) -> str:
    """A 3x3 inertia tensor as the file's six numbers [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]."""
    I = np.asarray(I)
    return _vec([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])


def _mount_lines(m: Mount, head: str, named: bool, rotational: bool = True, keep: _Keep | None = None) -> list[str]:
    keep = keep or _Keep({}, None, {})
    old = keep.old
    lines = [head]
    if named:
        lines.append(f"name = {_str(m.name)}")
        if tuple(m.between) != DEFAULT_BETWEEN:
            lines.append(f"between = [{_str(m.between[0])}, {_str(m.between[1])}]")
    lines.append("position = " + (keep.value("position", m.position, old and old.position)
                                  or _vec(np.asarray(m.position) / units.MM)))
    if not keep.absent("orientation", m.orientation, old and old.orientation):
        lines.append("orientation = " + (keep.value("orientation", m.orientation, old and old.orientation) or
                                         "{ matrix = [" + ", ".join(_vec(r) for r in np.asarray(m.orientation)) + "] }"))
    groups = [("translational", m.translational, units.MM, units.N_PER_MM)]
    if rotational:
        groups.append(("rotational", m.rotational, units.DEG, units.NM_PER_DEG))
    for group, curves, xu, ku in groups:
        for i, (d, c) in enumerate(zip("uvw", curves)):
            raw = keep.sub(group, d)
            if old is not None and isinstance(raw, dict) and c == getattr(old, group)[i]:
                lines.append(f"{group}.{d} = {raw_toml(keep._rebased(raw))}")
                continue
            text = curve_toml(c, xu, ku)
            if isinstance(raw, dict) and any(k in raw for k in ("file", "zero", "branch")):
                was = ", ".join(f"{k} = {raw_toml(raw[k])}" for k in ("file", "interpolation", "zero", "branch")
                                if k in raw)
                lines.append(f"# {group}.{d}: the design changed this measured curve ({was}): written as the points "
                             "of its law (the file's zero offset and branch already applied), not as the file")
            if text is not None:
                lines.append(f"{group}.{d} = {text}")
    damp = []
    if m.damping_translational is not None:
        damp.append(f"translational = {_vec(np.asarray(m.damping_translational) / units.N_PER_MM)}")
    if m.damping_rotational is not None:
        damp.append(f"rotational = {_vec(np.asarray(m.damping_rotational) / units.NM_PER_DEG)}")
    if damp:
        lines.append("damping = " + (keep.value("damping", (m.damping_translational, m.damping_rotational),
                                                old and (old.damping_translational, old.damping_rotational))
                                     or "{ " + ", ".join(damp) + " }"))
    if any(f != 1.0 for f in m.dynamic_factor):
        lines.append("dynamic_factor = " + (keep.value("dynamic_factor", m.dynamic_factor, old and old.dynamic_factor)
                                            or f"{{ translational = {_vec(m.dynamic_factor[:3])}, "
                                               f"rotational = {_vec(m.dynamic_factor[3:])} }}"))
    loss = []
    if m.loss_factor_translational is not None:
        loss.append(f"translational = {_vec(m.loss_factor_translational)}")
    if m.loss_factor_rotational is not None:
        loss.append(f"rotational = {_vec(m.loss_factor_rotational)}")
    lines += _dynamic_lines(m, keep)
    if loss:
        lines.append("loss_factor = " + (keep.value("loss_factor", (m.loss_factor_translational, m.loss_factor_rotational),
                                                    old and (old.loss_factor_translational, old.loss_factor_rotational))
                                         or "{ " + ", ".join(loss) + " }"))
    if m.has_body_side:
        lines.append("body_side = " + (keep.value("body_side", m.body_side, old and old.body_side) or _body_side(m)))
    return lines


def _body_side(m: Mount) -> str:
    """The attachment's laws in series as an inline ``body_side`` table (the file's units)."""
    groups = []
    for g, (group, xu, ku) in enumerate((("translational", units.MM, units.N_PER_MM),
                                         ("rotational", units.DEG, units.NM_PER_DEG))):
        parts = [f"{d} = {curve_toml(law, xu, ku)}" for d, law in zip("uvw", m.body_side[3 * g:3 * g + 3])
                 if law is not None]
        if parts:
            groups.append(f"{group} = {{ " + ", ".join(parts) + " }")
    return "{ " + ", ".join(groups) + " }"


def _dynamic_lines(m: Mount, keep: _Keep) -> list[str]:
    """The mount's frequency-dependent laws as ``dynamic_stiffness``, ``hydraulic`` and
    ``maxwell`` inline tables in the file's units (a table unchanged by an edit as the file
    wrote it, its path rebased; otherwise as inline points)."""
    old = keep.old
    laws = m.frequency_dependent
    if all(law is None for law in laws):
        return []
    out = []
    for key in ("dynamic_stiffness", "hydraulic", "maxwell"):
        text = keep.value(key, laws, old and old.frequency_dependent)
        if text is not None:
            out.append(f"{key} = {text}")
    if out:
        return out
    tables, hydraulic, maxwell = [], [], []
    for i, law in enumerate(laws):
        if law is None:
            continue
        d = DIRECTIONS[i]
        ku = units.NM_PER_DEG if i >= 3 else units.N_PER_MM
        if isinstance(law, DynamicTable):
            xu = units.DEG if i >= 3 else units.MM
            rows = []
            for c in law.curves:
                amp = [] if c.amplitude is None else [c.amplitude / xu]
                rows += ["[" + ", ".join(_num(v) for v in [f, k / ku, a / units.DEG, *amp]) + "]"
                         for f, k, a in zip(c.frequency_Hz, c.storage, c.loss_angle)]
            amp_key = "" if law.amplitude is None else f", amplitude = {_num(law.amplitude / xu)}"
            tables.append(f"{d} = {{ points = [{', '.join(rows)}]{amp_key} }}")
        elif isinstance(law, Hydraulic):
            hydraulic.append(f"{{ direction = {_str(d)}, k1 = {_num(law.k1 / ku)}, k2 = {_num(law.k2 / ku)}, "
                             f"fluid_mass = {_num(law.fluid_mass)}, fluid_damping = {_num(law.fluid_damping / ku)}, "
                             f"rubber_damping = {_num(law.rubber_damping / ku)} }}")
        elif isinstance(law, Maxwell):
            k0 = "" if law.k0 is None else f", k0 = {_num(law.k0 / ku)}"
            branches = ", ".join(f"[{_num(k / ku)}, {_num(tau)}]" for k, tau in law.branches)
            maxwell.append(f"{{ direction = {_str(d)}, branches = [{branches}]{k0} }}")
    if tables:
        out.append("dynamic_stiffness = { " + ", ".join(tables) + " }")
    for key, items in (("hydraulic", hydraulic), ("maxwell", maxwell)):
        if items:
            out.append(f"{key} = " + (items[0] if len(items) == 1 else "[" + ", ".join(items) + "]"))
    return out


def _requirement_line(r: Requirement) -> tuple[str, str]:
    """(table, inline table) of one requirement in the [requirements] layout."""
    parts: list[str] = []
    mount, component = r.mount or "", r.component or ""  # a mount's tables always name both
    if r.quantity == "mount_deflection_mm":
        table = "travel"
        parts += [f"mount = {_str(mount)}", f"direction = {_str(component)}"]
    elif r.quantity == "mount_force_N":
        table = "force"
        parts += [f"mount = {_str(mount)}", f"component = {_str(component)}"]
    elif r.quantity in ("cg_translation_mm", "cg_rotation_deg"):
        table = "cg"
        comp = component if component != "magnitude" else (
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
        parts += [f"mount = {_str(mount)}", f"direction = {_str(component)}"]
    if r.cases is not None:
        parts.append("cases = [" + ", ".join(_str(c) for c in r.cases) + "]")
    sp = r.speed
    if sp is not None:  # an engine-speed window: its order and speeds, which read back to the same limits
        rpm = _num(sp.rpm_min) if sp.single else f"[{_num(sp.rpm_min)}, {_num(sp.rpm_max)}]"
        parts += [f"order = {_num(sp.order)}", f"rpm = {rpm}", f"keep = {_str(sp.keep)}"]
        if sp.factor != 1.0:
            parts.append(f"factor = {_num(sp.factor)}")
    else:  # the limits in the file's unit, as read (units.field_number: they read back bit for bit)
        if r.min_in_unit is not None:
            parts.append(f"min = {_num(r.min_in_unit)}")
        if r.max_in_unit is not None:
            parts.append(f"max = {_num(r.max_in_unit)}")
    return table, "{ " + ", ".join(parts) + " }"


def _named(raw: Any, key: str, name: str) -> dict:
    """The table of the array ``raw[key]`` whose ``name`` is ``name`` ({} when none)."""
    items = raw.get(key) if isinstance(raw, dict) else None
    return next((t for t in items if isinstance(t, dict) and t.get("name") == name), {}) if isinstance(items, list) else {}


def model_toml(model: Model, header: str = "", original: Original | None = None) -> str:
    """The model as a model file's text (see the module docstring); ``header`` becomes
    comment lines at the top; ``original``, the file the model was edited from, keeps what
    the edit left unchanged as that file wrote it."""
    raw = original.raw if original is not None else {}
    files = original.files if original is not None else {}
    was = original.model if original is not None else None
    out = [f"# {line}" for line in header.splitlines()]
    head = _Keep(raw.get("model"), was, files)
    out += ["[model]", f"name = {_str(model.name)}",
            "gravity = " + (head.value("gravity", model.gravity, was and was.gravity) or _num(model.gravity))]
    if head.old is not None and isinstance(head.raw.get("description"), str):
        out.append(f"description = {_str(head.raw['description'])}")
    out += ["", "[powertrain]"]
    pt = model.powertrain
    keep = _Keep(raw.get("powertrain"), was and was.powertrain, files)
    old = keep.old
    out += ["mass = " + (keep.value("mass", pt.mass, old and old.mass) or _num(pt.mass)),
            "cg = " + (keep.value("cg", pt.cg, old and old.cg) or _vec(np.asarray(pt.cg) / units.MM))]
    if pt.inertia is not None:
        out.append("inertia = " + (keep.value("inertia", pt.inertia, old and old.inertia) or _inertia(pt.inertia)))
        if pt.inertia_assumed:
            out.append("inertia_assumed = true")
    if pt.crank_axis is not None:
        out.append("crank_axis = " + (keep.value("crank_axis", pt.crank_axis, old and old.crank_axis)
                                      or _vec(pt.crank_axis)))
    old_bodies = {b.name: b for b in was.bodies} if was is not None else {}
    for b in model.bodies:
        k = _Keep(_named(raw, "body", b.name), old_bodies.get(b.name), files)
        out += ["", "[[body]]", f"name = {_str(b.name)}",
                "mass = " + (k.value("mass", b.mass, k.old and k.old.mass) or _num(b.mass)),
                "cg = " + (k.value("cg", b.cg, k.old and k.old.cg) or _vec(np.asarray(b.cg) / units.MM))]
        if b.inertia is not None:
            out.append("inertia = " + (k.value("inertia", b.inertia, k.old and k.old.inertia) or _inertia(b.inertia)))
            if b.inertia_assumed:
                out.append("inertia_assumed = true")
    old_mounts = {m.name: m for m in was.mounts} if was is not None else {}
    for m in model.mounts:
        k = _Keep(_named(raw, "mount", m.name), old_mounts.get(m.name), files)
        out += [""] + _mount_lines(m, "[[mount]]", True, keep=k)
    old_struts = {s.name: s for s in was.struts} if was is not None else {}
    for s in model.struts:
        rs, os_ = _named(raw, "strut", s.name), old_struts.get(s.name)
        out += ["", "[[strut]]", f"name = {_str(s.name)}"]
        if tuple(s.between) != DEFAULT_BETWEEN:
            out.append(f"between = [{_str(s.between[0])}, {_str(s.between[1])}]")
        if s.mass is not None:
            out.append(f"mass = {_num(s.mass)}")
        if s.inertia is not None:
            out.append(f"inertia = {_inertia(s.inertia)}")
        for part in ("mount1", "mount2", "simplified"):
            mount = getattr(s, part)
            if mount is None:
                continue
            k = _Keep(rs.get(part), getattr(os_, part) if os_ is not None else None, files)
            out += [""] + _mount_lines(mount, f"[strut.{part}]", False, rotational=part != "simplified", keep=k)
    old_cases = {c.name: c for c in was.load_cases} if was is not None else {}
    for c in model.load_cases:
        k = _Keep(_named(raw, "load_case", c.name), old_cases.get(c.name), files)
        if "acceleration_g" in k.raw or "torque" in k.raw:  # written folded: the plain force and moment
            k = _Keep({}, None, files)
        out += ["", "[[load_case]]", f"name = {_str(c.name)}"]
        if c.description:
            out.append(f"description = {_str(c.description)}")
        for key in ("force", "moment"):
            new, prev = getattr(c, key), getattr(k.old, key) if k.old is not None else None
            if not k.absent(key, new, prev):
                out.append(f"{key} = " + (k.value(key, new, prev) or _vec(new)))
    if was is not None and isinstance(raw.get("requirements"), dict) and model.requirements == was.requirements:
        out += ["", "[requirements]"] + [f"{_key(t)} = {raw_toml(v)}" for t, v in raw["requirements"].items()]
    elif model.requirements:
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
