"""Reading a model from its TOML file (docs/model-format.md), with every check, into SI.

Every problem raises ``ModelError`` with one line that names the file, the table and the key,
e.g. ``models/x.toml: mount 'engine' translational.w: tuning points must increase: [-14, -9,
5, 2]``.  Unknown keys are errors (with a "did you mean"), so a misspelt key is never ignored.
The units of the file are the field's (mm, deg, N, N m, N/mm, N m/deg, kg, kg m^2, m/s^2);
``units`` converts them here, once.
"""

from __future__ import annotations

import difflib
import math
import os
import stat
import tomllib
from pathlib import Path
from typing import Any, NoReturn, overload
from collections.abc import Sequence

import numpy as np

from pms_analytic.model import units
from pms_analytic.model.curves import ZERO, Curve, SpringLaw, five_range, linear, pchip, tabulated
from pms_analytic.model import dynamic as dyn
from pms_analytic.model.measured import BRANCHES, CurveDataError, Row, curve_points, parse_csv, rows_from_points
from pms_analytic.model.tolerances import COINCIDENT_TOL_MM, ORIGIN_TOL, ORTHONORMAL_TOL
from pms_analytic.model.model import (DEFAULT_BETWEEN, LIMITS, RESERVED_BODIES, Body, LoadCase, Model, ModelError, Mount,
                                      Powertrain, Strut)
from pms_analytic.model.requirements import (CG_COMPONENTS, DIRECTIONS as REQ_DIRECTIONS, FORCE_COMPONENTS, KEEP,
                                            QUANTITIES, TABLES, EngineSpeed, Requirement, si_per_unit)

DIRECTIONS = ("u", "v", "w")

CURVE_KEYS = {"stiffness", "tuning", "linear", "points", "file", "interpolation", "zero", "branch"}
MEASURED_KEYS = ("interpolation", "zero", "branch")  #: go only with `points` or `file`
INTERPOLATIONS = {"linear": tabulated, "pchip": pchip}  #: `interpolation` -> the law through the points
ZERO_MODES = ("strict", "subtract")  #: `zero`: the curve must pass through 0, or F(x) - F(0) is used
MAX_TEXT_BYTES = 32 * 2**20  #: a model, study or curve file larger than this is refused before it is read
MAX_NAME_CHARS = 100  #: the longest name of a mount, strut or load case
MOUNT_KEYS = {"name", "position", "orientation", "translational", "rotational", "damping", "dynamic_factor",
              "loss_factor", "dynamic_stiffness", "hydraulic", "maxwell", "body_side", "between"}
BODY_KEYS = {"name", "mass", "cg", "inertia", "inertia_assumed"}  #: keys of a [[body]]
STRUT_KEYS = {"name", "mount1", "mount2", "simplified", "mass", "inertia", "between"}  #: keys of a [[strut]]
TABLE_KEYS = {"file", "points", "amplitude"}  #: keys of one direction of [mount.dynamic_stiffness]
HYDRAULIC_KEYS = {"direction", "k1", "k2", "fluid_mass", "fluid_damping", "rubber_damping"}
MAXWELL_KEYS = {"direction", "branches", "k0"}


class _Reader:
    """Checks values at a location ('file: where') and raises one clear line on a problem."""

    def __init__(self, source: str, base: Path | None = None):
        self.source = source
        self.base = base if base is not None else Path(source).parent  #: where `file` paths start

    def fail(self, where: str, message: str) -> NoReturn:
        prefix = f"{self.source}: {where}: " if where else f"{self.source}: "
        raise ModelError(prefix + message)

    def table(self, value: Any, where: str, allowed: set[str], required: tuple[str, ...] = ()) -> dict:
        if not isinstance(value, dict):
            self.fail(where, f"must be a table, got {_show(value)}")
        for key in value:
            if key not in allowed:
                hint = difflib.get_close_matches(key, sorted(allowed), n=1)
                more = f" (did you mean '{hint[0]}'?)" if hint else f" (allowed: {', '.join(sorted(allowed))})"
                self.fail(_join(where, key), f"unknown key{more}")
        for key in required:
            if key not in value:
                self.fail(_join(where, key), "required key is missing")
        return value

    def number(self, value: Any, where: str, *, positive: bool = False, nonneg: bool = False,
               quantity: str | None = None) -> float:
        """``value`` as a finite float (> 0 or >= 0 when asked, inside ``LIMITS[quantity]``
        when a quantity is named)."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(where, f"must be a number, got {_show(value)}")
        try:
            x = float(value)
        except OverflowError:  # an integer beyond double precision
            self.fail(where, f"must be finite, got {_show(value)}")
        if not math.isfinite(x):
            self.fail(where, f"must be finite, got {value}")
        if positive and not x > 0:
            self.fail(where, f"must be positive, got {value}")
        if nonneg and x < 0:
            self.fail(where, f"must not be negative, got {value}")
        if quantity is not None:
            self.in_range(x, where, quantity, zero_allowed=not positive)
        return x

    def in_range(self, x: float, where: str, quantity: str, zero_allowed: bool = True) -> None:
        """Fail unless ``x`` lies in the physical range of ``quantity`` (``LIMITS``)."""
        problem = LIMITS[quantity].problem(x, zero_allowed=zero_allowed)
        if problem:
            self.fail(where, f"{problem}: outside the physical range of a {quantity} (docs/model-format.md)")

    def name(self, value: Any, where: str, *, mount: bool = False) -> str:
        """A name of a mount, strut (``mount``: no '/') or load case: a non-empty string of
        at most MAX_NAME_CHARS characters, no control characters."""
        name = self.string(value, where)
        if len(name) > MAX_NAME_CHARS:
            self.fail(where, f"must be at most {MAX_NAME_CHARS} characters, got {len(name)}")
        if not name.isprintable():  # also U+0085 and U+2028, which end a line as well
            self.fail(where, f"must not hold a control character (a line break, a tab), got {_show(name)}")
        if mount and "/" in name:
            self.fail(where, f"'/' is kept for a strut's mounts ('<strut>/mount1', '<strut>/mount2'): "
                             f"name a mount or strut without it, got {_show(name)}")
        return name

    def vector(self, value: Any, where: str, n: int, **kw: Any) -> list[float]:
        if not isinstance(value, list) or len(value) != n:
            self.fail(where, f"must be a list of {n} numbers, got {_show(value)}")
        return [self.number(v, f"{where}[{i}]", **kw) for i, v in enumerate(value)]

    def direction(self, value: Any, where: str) -> np.ndarray:
        """Three numbers, not all zero, as a unit vector."""
        v = np.array(self.vector(value, where, 3))
        if not np.abs(v).max() > 0:
            self.fail(where, f"must not be the zero vector: {_fmt(value)}")
        v = v / np.abs(v).max()  # first to the largest component: no overflow or underflow
        return v / np.linalg.norm(v)

    def string(self, value: Any, where: str) -> str:
        if not isinstance(value, str) or not value.strip():
            self.fail(where, f"must be a non-empty string, got {_show(value)}")
        return value

    def boolean(self, value: Any, where: str) -> bool:
        if not isinstance(value, bool):
            self.fail(where, f"must be true or false, got {_show(value)}")
        return value

    # -- model parts ---------------------------------------------------------------------

    def curve(self, value: Any, where: str, x_unit: float, k_unit: float) -> SpringLaw:
        """A five-range, linear or measured curve (inline points or a CSV file), converted to
        SI by the unit factors."""
        spec = self.table(value, where, CURVE_KEYS)
        forms = [k for k in ("stiffness", "linear", "points", "file") if k in spec]
        if len(forms) != 1:
            self.fail(where, "give exactly one of `stiffness` + `tuning`, `linear`, `points` or `file`")
        if "tuning" in spec and forms != ["stiffness"]:
            self.fail(_join(where, "tuning"), "goes only with `stiffness`")
        for key in MEASURED_KEYS:
            if key in spec and forms[0] not in ("points", "file"):
                self.fail(_join(where, key), "goes only with `points` or `file` (measured data)")
        f_unit = x_unit * k_unit
        translational = x_unit == units.MM
        k_q = "stiffness" if translational else "rotational stiffness"
        x_q = "length" if translational else "angle"
        if forms == ["linear"]:
            return linear(self.number(spec["linear"], _join(where, "linear"), nonneg=True, quantity=k_q) * k_unit)
        if forms[0] in ("points", "file"):
            units_shown = ("mm", "N") if translational else ("deg", "N m")
            return self._measured(spec, forms[0], where, units_shown).scaled(x_unit, f_unit)
        if "tuning" not in spec:
            self.fail(_join(where, "tuning"), "required key is missing (it goes with `stiffness`)")
        k = self.vector(spec["stiffness"], _join(where, "stiffness"), 5)
        t = self.vector(spec["tuning"], _join(where, "tuning"), 4, quantity=x_q)
        if any(ki < 0 for ki in k):
            self.fail(_join(where, "stiffness"), f"stiffness must not be negative: {_fmt(spec['stiffness'])}")
        for i, ki in enumerate(k):
            self.in_range(ki, f"{_join(where, 'stiffness')}[{i}]", k_q)
        if not (t[0] < t[1] < t[2] < t[3]):
            self.fail(where, f"tuning points must increase: {_fmt(spec['tuning'])}")
        if not (t[1] <= 0 <= t[2]):
            self.fail(where, f"tuning points must hold the origin in the linear range (b <= 0 <= c): {_fmt(spec['tuning'])}")
        return five_range([ki * k_unit for ki in k], [ti * x_unit for ti in t])

    @overload
    def choice(self, spec: dict, key: str, where: str, allowed: Sequence[str], default: str) -> str: ...

    @overload
    def choice(self, spec: dict, key: str, where: str, allowed: Sequence[str], default: None) -> str | None: ...

    def choice(self, spec: dict, key: str, where: str, allowed: Sequence[str], default: str | None) -> str | None:
        """``spec[key]``, one of ``allowed`` (``default`` when the key is absent)."""
        if key not in spec:
            return default
        value = spec[key]
        if not isinstance(value, str) or value not in allowed:
            self.fail(_join(where, key), f"must be one of {', '.join(repr(a) for a in allowed)}, got {_show(value)}")
        return value

    def _measured(self, spec: dict, form: str, where: str, shown: tuple[str, str]) -> SpringLaw:
        """A curve through measured points (inline ``points`` or a CSV ``file``), in the
        file's units: the branch of a loop, the zero offset and the interpolation applied."""
        law = INTERPOLATIONS[self.choice(spec, "interpolation", where, tuple(INTERPOLATIONS), "linear")]
        zero = self.choice(spec, "zero", where, ZERO_MODES, "strict")
        branch = self.choice(spec, "branch", where, BRANCHES, None)
        at = _join(where, form)
        if form == "points":
            rows, label = self._point_rows(spec["points"], at), ""
        else:
            rows, label = self._file_rows(spec["file"], at)
        self._measured_range([(r.deflection, r.force) for r in rows], at, label, shown)  # the values as read, first
        try:
            pts = curve_points(rows, branch)
        except CurveDataError as exc:
            self.fail(_join(where, exc.key) if exc.key else at, f"{label}{exc}")
        self._measured_range(pts, at, label, shown)
        xs = [p[0] for p in pts]
        if not xs[0] <= 0 <= xs[-1]:
            span = _fmt(xs) if form == "points" else f"from {xs[0]:g} to {xs[-1]:g} {shown[0]}"
            self.fail(at, f"{label}the points must span the origin (deflection 0): {span}")
        measured = [(r.deflection, r.force) for r in rows]
        curve = law(pts, measured)
        offset = curve.force(0.0)
        if zero == "subtract":
            curve = law([(x, f - offset) for x, f in pts], measured)  # F(x) - F(0): the rig's zero offset
        elif abs(offset) > ORIGIN_TOL * (max(abs(p[1]) for p in pts) or 1.0):
            hint = "; a rig's zero offset is removed with `zero = \"subtract\"`" if form == "file" else ""
            self.fail(at, f"{label}the curve must pass through the origin; it gives {offset:g} at 0{hint}")
        return curve

    def _measured_range(self, pts: Sequence[tuple[float, float]], at: str, label: str, shown: tuple[str, str]) -> None:
        """Fail where a measured point or the slope between two lies outside the physical
        range (``measured_range_problem``)."""
        problem = measured_range_problem(pts, rotational=shown[0] == "deg")
        if problem:
            self.fail(at, f"{label}{problem}")

    def _point_rows(self, value: Any, where: str) -> list[Row]:
        """Inline [[deflection, force], ...] as measured rows (at least two, numbers)."""
        if not isinstance(value, list) or len(value) < 2:
            self.fail(where, f"must be a list of at least two [deflection, force] pairs, got {_show(value)}")
        return rows_from_points([self.vector(p, f"{where}[{i}]", 2) for i, p in enumerate(value)])

    def _file_rows(self, value: Any, where: str) -> tuple[list[Row], str]:
        """The rows of the CSV file ``value`` (relative to the model file's directory) and its
        name as written, for messages ('curves/engine_w.csv: ')."""
        name = self.string(value, where)
        path = Path(name).expanduser()
        path = path if path.is_absolute() else self.base / path
        try:
            text = _regular_text(path)
        except _Unreadable as exc:
            self.fail(where, f"{name}: cannot read the file ({path}): {exc}" if exc.os_error else f"{name}: {exc}")
        try:
            return parse_csv(text), f"{name}: "
        except CurveDataError as exc:
            self.fail(where, f"{name}: {exc}")

    def orientation(self, value: Any, where: str) -> np.ndarray:
        spec = self.table(value, where, {"direction_angles", "matrix"})
        if len(spec) != 1:
            self.fail(where, "give exactly one of `direction_angles` or `matrix`")
        (form, rows), = spec.items()
        at = _join(where, form)
        if not isinstance(rows, list) or len(rows) != 3:
            self.fail(at, f"must be three rows (u, v, w) of three numbers, got {_show(rows)}")
        m = np.array([self.vector(r, f"{at}[{i}]", 3, **({"quantity": "angle"} if form == "direction_angles" else {}))
                      for i, r in enumerate(rows)])
        if form == "direction_angles":
            m = np.cos(m * units.DEG)
        err = np.abs(m @ m.T - np.eye(3)).max()
        if err > ORTHONORMAL_TOL:
            self.fail(at, f"rows must be orthonormal (error {err:.3g} > {ORTHONORMAL_TOL:g}): {_fmt(rows)}")
        if np.linalg.det(m) <= 0:
            self.fail(at, f"axes u, v, w must be right-handed: {_fmt(rows)}")
        return m

    def mount(self, value: Any, where: str, name: str | None, *, defaults: Mount | None = None,
              named: bool = True) -> Mount:
        allowed = MOUNT_KEYS if named else MOUNT_KEYS - {"name", "between"}
        required = ("name", "position") if named else (() if defaults else ("position",))
        if named and isinstance(value, dict) and "name" in value:
            name = self.name(value["name"], _join(where, "name"), mount=True)
            where = f"mount '{name}'"  # from here on the mount is named by its name
        spec = self.table(value, where, allowed, required)
        if "position" in spec:
            position = np.array(self.vector(spec["position"], _join(where, "position"), 3, quantity="length")) * units.MM
        else:
            assert defaults is not None  # "position" is required without defaults
            position = defaults.position
        if "orientation" in spec:
            orientation = self.orientation(spec["orientation"], _join(where, "orientation"))
        else:
            orientation = defaults.orientation if defaults else np.eye(3)
        trans = self._directions(spec.get("translational", {}), _join(where, "translational"), units.MM, units.N_PER_MM)
        rot = self._directions(spec.get("rotational", {}), _join(where, "rotational"), units.DEG, units.NM_PER_DEG)
        dt, dr = self._damping(spec.get("damping"), _join(where, "damping"))
        dyn = self._dynamic_factor(spec.get("dynamic_factor"), _join(where, "dynamic_factor"))
        lt, lr = self._damping(spec.get("loss_factor"), _join(where, "loss_factor"), (1.0, 1.0),
                               ("loss factor", "loss factor"))
        freq = self._frequency_dependent(spec, where)
        body = self._body_side(spec.get("body_side"), _join(where, "body_side"), (*trans, *rot))
        between = self.between(spec["between"], _join(where, "between")) if "between" in spec else DEFAULT_BETWEEN
        return Mount(name or "", position, orientation, trans, rot, dt, dr, dyn,
                     loss_factor_translational=lt, loss_factor_rotational=lr, frequency_dependent=freq,
                     body_side=body, between=between)

    def _body_side(self, value: Any, where: str, own: Sequence[SpringLaw]) -> tuple[SpringLaw | None, ...]:
        """The attachment's stiffness in series, per direction: ``{ translational = { w =
        curve }, rotational = { ... } }`` with the curve forms of the mount's own directions
        (None where not given: rigid).  Piecewise linear (five-range, linear or tabulated),
        positive slope everywhere, and the mount's own law of that direction too."""
        if value is None:
            return (None,) * 6
        spec = self.table(value, where, {"translational", "rotational"})
        out: list[SpringLaw | None] = [None] * 6
        for g, (group, x_unit, k_unit) in enumerate((("translational", units.MM, units.N_PER_MM),
                                                      ("rotational", units.DEG, units.NM_PER_DEG))):
            table = self.table(spec.get(group, {}), _join(where, group), set(DIRECTIONS))
            for k, d in enumerate(DIRECTIONS):
                if d not in table:
                    continue
                at = _join(where, f"{group}.{d}")
                law = self.curve(table[d], at, x_unit, k_unit)
                if not isinstance(law, Curve):
                    self.fail(at, "an attachment in series needs a piecewise-linear curve (five-range, linear or "
                                  "points with interpolation = 'linear'), not pchip")
                if min(law.slopes) <= 0.0:
                    self.fail(at, "the attachment's stiffness must be positive everywhere (leave the direction out "
                                  "for a rigid body side)")
                if not isinstance(own[3 * g + k], Curve):
                    self.fail(at, f"the mount's own {group}.{d} curve is pchip: a body side in series needs a "
                                  "piecewise-linear mount curve in that direction")
                out[3 * g + k] = law
        return tuple(out)

    def between(self, value: Any, where: str) -> tuple[str, str]:
        """A ``between``: two different body names (checked against the [[body]] names once
        every body is read: ``check_between``)."""
        if not isinstance(value, list) or len(value) != 2 or not all(isinstance(v, str) for v in value):
            self.fail(where, f"must be a list of two body names (e.g. [\"powertrain\", \"subframe\"]), got {_show(value)}")
        a, b = (self.name(v, f"{where}[{i}]") for i, v in enumerate(value))
        if a == b:
            self.fail(where, f"must name two different bodies, got {_show(value)}")
        return a, b

    def inertia(self, value: Any, where: str) -> np.ndarray:
        """Six numbers [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] (kg m^2) as a tensor, checked: positive
        definite, inside the physical range, the triangle inequality."""
        ixx, iyy, izz, ixy, ixz, iyz = self.vector(value, where, 6, quantity="inertia")
        inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        ev = np.linalg.eigvalsh(inertia)
        if ev.min() <= 0:
            self.fail(where, f"must be positive definite (principal moments {_fmt(ev)}): {_fmt(value)}")
        p = np.sort(ev)
        if p[0] < LIMITS["inertia"].smallest:
            self.fail(where, f"the smallest principal moment {p[0]:g} kg m^2 is below "
                      f"{LIMITS['inertia'].smallest:g}: outside the physical range of an inertia (docs/model-format.md)")
        if p[0] + p[1] < p[2] * (1 - 1e-9):
            self.fail(where, f"principal moments {_fmt(p)} violate the triangle inequality (no real body has them)")
        return inertia

    def body(self, value: Any, i: int) -> Body:
        """A ``[[body]]``: an intermediate rigid body (a subframe)."""
        where = f"body[{i}]"
        spec = self.table(value, where, BODY_KEYS, ("name", "mass", "cg"))
        name = self.name(spec["name"], _join(where, "name"), mount=True)
        if name in RESERVED_BODIES:
            self.fail(_join(where, "name"), f"'{name}' is reserved (a mount's `between` names the powertrain and "
                      "the ground by it): give the body another name")
        where = f"body '{name}'"
        mass = self.number(spec["mass"], _join(where, "mass"), positive=True, quantity="mass")
        cg = np.array(self.vector(spec["cg"], _join(where, "cg"), 3, quantity="length")) * units.MM
        inertia = self.inertia(spec["inertia"], _join(where, "inertia")) if "inertia" in spec else None
        assumed = self.boolean(spec.get("inertia_assumed", False), _join(where, "inertia_assumed"))
        if assumed and inertia is None:
            self.fail(_join(where, "inertia_assumed"), "is set but no inertia is given")
        return Body(name, mass, cg, inertia, assumed)

    # -- frequency-dependent stiffness (pms_analytic.model.dynamic) -------------------------

    def _frequency_dependent(self, spec: dict, where: str) -> tuple:
        """Per direction (u v w ru rv rw) the law of ``dynamic_stiffness``, ``hydraulic`` or
        ``maxwell``, or None; one law per direction (a strut's ``simplified`` does not inherit
        mount1's)."""
        out: list = [None] * 6
        given: list[str] = [""] * 6

        def put(i: int, law: dyn.DynamicLaw, at: str) -> None:
            if out[i] is not None:
                self.fail(at, f"direction {dyn.DIRECTIONS[i]} has a frequency-dependent stiffness already "
                              f"({given[i]}): give one of dynamic_stiffness, hydraulic or maxwell per direction")
            out[i], given[i] = law, at

        if "dynamic_stiffness" in spec:
            at = _join(where, "dynamic_stiffness")
            table = self.table(spec["dynamic_stiffness"], at, set(dyn.DIRECTIONS))
            for i, d in enumerate(dyn.DIRECTIONS):
                if d in table:
                    put(i, self._dynamic_table(table[d], _join(at, d), rotational=i >= 3), _join(at, d))
        for key, parse in (("hydraulic", self._hydraulic), ("maxwell", self._maxwell)):
            if key not in spec:
                continue
            items = spec[key] if isinstance(spec[key], list) else [spec[key]]
            for j, item in enumerate(items):
                at = _join(where, key) + (f"[{j}]" if isinstance(spec[key], list) else "")
                i, law = parse(item, at)
                put(i, law, at)
        return tuple(out)

    def _dynamic_table(self, value: Any, where: str, rotational: bool) -> dyn.DynamicTable:
        spec = self.table(value, where, TABLE_KEYS)
        forms = [k for k in ("file", "points") if k in spec]
        if len(forms) != 1:
            self.fail(where, "give exactly one of `file` (a CSV: frequency_Hz, stiffness, loss_angle_deg) or `points`")
        at = _join(where, forms[0])
        label, source = "", ""
        try:
            if forms[0] == "file":
                source = self.string(spec["file"], at)
                path = Path(source).expanduser()
                path = path if path.is_absolute() else self.base / path
                try:
                    text = _regular_text(path)
                except _Unreadable as exc:
                    self.fail(at, f"{source}: cannot read the file ({path}): {exc}" if exc.os_error else f"{source}: {exc}")
                label = f"{source}: "
                rows = dyn.parse_table(text)
            else:
                pts = spec["points"]
                if not isinstance(pts, list) or len(pts) < 2:
                    self.fail(at, f"must be a list of at least two [frequency_Hz, stiffness, loss_angle_deg] rows, "
                                  f"got {_show(pts)}")
                n = len(pts[0]) if isinstance(pts[0], list) else 3
                rows = dyn.rows_from_points([self.vector(p, f"{at}[{i}]", n if n in (3, 4) else 3)
                                             for i, p in enumerate(pts)])
            groups = dyn.table_curves(rows)
        except dyn.TableDataError as exc:
            self.fail(at, f"{label}{exc}")
        k_q, x_q = ("rotational stiffness", "angle") if rotational else ("stiffness", "length")
        k_unit, x_unit = (units.NM_PER_DEG, units.DEG) if rotational else (units.N_PER_MM, units.MM)
        for r in rows:
            for v, q in ((r.frequency, "frequency"), (r.stiffness, k_q)) + (((r.amplitude, x_q),) if r.amplitude else ()):
                problem = LIMITS[q].problem(v, zero_allowed=False)
                if problem:
                    self.fail(at, f"{label}{r.where}: {problem}: outside the physical range of a {q} (docs/model-format.md)")
        curves = tuple(dyn.TableCurve(np.array([r.frequency for r in g]), np.array([r.stiffness for r in g]) * k_unit,
                                      np.array([r.loss_angle for r in g]) * units.DEG,
                                      None if g[0].amplitude is None else g[0].amplitude * x_unit) for g in groups)
        amplitude = None
        if curves[0].amplitude is not None:
            amps = [float(c.amplitude or 0.0) / x_unit for c in curves]  # every curve has one when the first has
            shown = "deg" if rotational else "mm"
            if "amplitude" in spec:
                a = self.number(spec["amplitude"], _join(where, "amplitude"), positive=True, quantity=x_q)
                if not amps[0] * (1 - 1e-12) <= a <= amps[-1] * (1 + 1e-12):
                    self.fail(_join(where, "amplitude"), f"{a:g} {shown} lies outside the table's amplitudes "
                              f"({amps[0]:g} to {amps[-1]:g} {shown}): the table does not say how the mount behaves there")
            else:
                a = amps[0]  # the smallest amplitude: the small-vibration limit of a linear analysis
            amplitude = min(max(a, amps[0]), amps[-1]) * x_unit
        elif "amplitude" in spec:
            self.fail(_join(where, "amplitude"), "the table has no amplitude column (one curve): remove this key")
        return dyn.DynamicTable(curves, amplitude, source, rotational)

    def _direction(self, spec: dict, where: str, allowed: tuple[str, ...]) -> int:
        if "direction" not in spec:
            self.fail(_join(where, "direction"), "required key is missing")
        d = spec["direction"]
        if not isinstance(d, str) or d not in allowed:
            self.fail(_join(where, "direction"), f"must be one of {', '.join(allowed)}, got {_show(d)}")
        return dyn.DIRECTIONS.index(d)

    def _hydraulic(self, value: Any, where: str) -> tuple[int, dyn.Hydraulic]:
        spec = self.table(value, where, HYDRAULIC_KEYS, ("direction", "k1", "k2", "fluid_mass"))
        i = self._direction(spec, where, dyn.DIRECTIONS[:3])
        k1, k2 = (self.number(spec[k], _join(where, k), positive=True, quantity="stiffness") * units.N_PER_MM
                  for k in ("k1", "k2"))
        m_f = self.number(spec["fluid_mass"], _join(where, "fluid_mass"), positive=True, quantity="mass")
        c_f, c_r = (self.number(spec.get(k, 0.0), _join(where, k), nonneg=True, quantity="damping") * units.N_PER_MM
                    for k in ("fluid_damping", "rubber_damping"))
        return i, dyn.Hydraulic(k1, k2, m_f, c_f, c_r)

    def _maxwell(self, value: Any, where: str) -> tuple[int, dyn.Maxwell]:
        spec = self.table(value, where, MAXWELL_KEYS, ("direction", "branches"))
        i = self._direction(spec, where, dyn.DIRECTIONS)
        rot = i >= 3
        k_unit, k_q = (units.NM_PER_DEG, "rotational stiffness") if rot else (units.N_PER_MM, "stiffness")
        at = _join(where, "branches")
        b = spec["branches"]
        if not isinstance(b, list) or not b:
            self.fail(at, f"must be a non-empty list of [k_i, tau_i] pairs ({'N m/deg' if rot else 'N/mm'}, s), "
                          f"got {_show(b)}")
        branches = []
        for j, pair in enumerate(b):
            k, tau = self.vector(pair, f"{at}[{j}]", 2)
            if k < 0:
                self.fail(f"{at}[{j}]", f"the branch stiffness must not be negative, got {k:g}")
            self.in_range(k, f"{at}[{j}][0]", k_q)
            if not tau > 0:
                self.fail(f"{at}[{j}]", f"the time constant must be positive, got {tau:g} s")
            self.in_range(tau, f"{at}[{j}][1]", "time constant", zero_allowed=False)
            branches.append((k * k_unit, tau))
        k0 = None
        if "k0" in spec:
            k0 = self.number(spec["k0"], _join(where, "k0"), nonneg=True, quantity=k_q) * k_unit
        return i, dyn.Maxwell(tuple(branches), k0)

    def _dynamic_factor(self, value: Any, where: str) -> tuple[float, ...]:
        """Dynamic-to-static stiffness factors: { translational = f or [fu, fv, fw],
        rotational = ... } (default 1), for modes only."""
        if value is None:
            return (1.0,) * 6
        spec = self.table(value, where, {"translational", "rotational"})
        out: list[float] = []
        for key in ("translational", "rotational"):
            v = spec.get(key, 1.0)
            at = _join(where, key)
            out += [self.number(v, at, positive=True, quantity="dynamic factor")] * 3 if not isinstance(v, list) else \
                self.vector(v, at, 3, positive=True, quantity="dynamic factor")
        return tuple(out)

    def _directions(self, value: Any, where: str, x_unit: float, k_unit: float) -> tuple[SpringLaw, ...]:
        spec = self.table(value, where, set(DIRECTIONS))
        return tuple(
            self.curve(spec[d], _join(where, d), x_unit, k_unit) if d in spec else ZERO for d in DIRECTIONS
        )

    def _damping(self, value: Any, where: str, scale: tuple[float, float] = (units.N_PER_MM, units.NM_PER_DEG),
                 quantities: tuple[str, str] = ("damping", "rotational damping"),
                 ) -> tuple[tuple[float, ...] | None, tuple[float, ...] | None]:
        """Viscous mount damping, N s/mm along u v w and N m s/deg about them (scalar or 3);
        with ``scale`` (1, 1) the loss factors (dimensionless) of the same layout."""
        if value is None:
            return None, None
        spec = self.table(value, where, {"translational", "rotational"})
        out: list[tuple[float, ...] | None] = []
        for key, unit, q in zip(("translational", "rotational"), scale, quantities):
            if key not in spec:
                out.append(None)
                continue
            v = spec[key]
            vals = [self.number(v, _join(where, key), nonneg=True, quantity=q)] * 3 if not isinstance(v, list) else \
                self.vector(v, _join(where, key), 3, nonneg=True, quantity=q)
            out.append(tuple(x * unit for x in vals))
        return out[0], out[1]

    def powertrain(self, value: Any) -> Powertrain:
        spec = self.table(value, "powertrain", {"mass", "cg", "inertia", "inertia_assumed", "crank_axis"},
                          ("mass", "cg"))
        mass = self.number(spec["mass"], "powertrain.mass", positive=True, quantity="mass")
        cg = np.array(self.vector(spec["cg"], "powertrain.cg", 3, quantity="length")) * units.MM
        inertia = self.inertia(spec["inertia"], "powertrain.inertia") if "inertia" in spec else None
        assumed = self.boolean(spec.get("inertia_assumed", False), "powertrain.inertia_assumed")
        if assumed and inertia is None:
            self.fail("powertrain.inertia_assumed", "is set but no inertia is given")
        crank = None
        if "crank_axis" in spec:
            crank = self.direction(spec["crank_axis"], "powertrain.crank_axis")
        return Powertrain(mass, cg, inertia, assumed, crank)

    def strut(self, value: Any, i: int) -> Strut:
        where = f"strut[{i}]"
        spec = self.table(value, where, STRUT_KEYS, ("name", "mount1", "mount2"))
        name = self.name(spec["name"], _join(where, "name"), mount=True)
        where = f"strut '{name}'"
        m1 = self.mount(spec["mount1"], _join(where, "mount1"), f"{name}/mount1", named=False)
        m2 = self.mount(spec["mount2"], _join(where, "mount2"), f"{name}/mount2", named=False)
        if np.linalg.norm(m1.position - m2.position) < COINCIDENT_TOL_MM * units.MM:
            self.fail(_join(where, "mount2.position"), "coincides with mount1's: a strut needs two distinct mount points")
        simplified = None
        if "simplified" in spec:
            if isinstance(spec["simplified"], dict) and "rotational" in spec["simplified"]:
                self.fail(_join(where, "simplified.rotational"), "the simplified (conventional) strut model has "
                          "no rotational stiffness: remove this key (it would be ignored)")
            simplified = self.mount(spec["simplified"], _join(where, "simplified"), name, defaults=m1, named=False)
        mass = self.number(spec["mass"], _join(where, "mass"), positive=True, quantity="strut mass") \
            if "mass" in spec else None
        inertia = self.inertia(spec["inertia"], _join(where, "inertia")) if "inertia" in spec else None
        if inertia is not None and mass is None:
            self.fail(_join(where, "inertia"), "is given without the strut's `mass` (a massless strut has no inertia)")
        between = self.between(spec["between"], _join(where, "between")) if "between" in spec else DEFAULT_BETWEEN
        return Strut(name, m1, m2, simplified, mass, inertia, between)

    def load_case(self, value: Any, i: int, powertrain: Powertrain, gravity: float) -> LoadCase:
        """A ``[[load_case]]``: the raw ``force``/``moment`` plus the force m a of an
        ``acceleration_g`` and the moment of a ``torque`` (docs/model-format.md), folded
        into one force and one moment (N, N m)."""
        where = f"load_case[{i}]"
        spec = self.table(value, where, {"name", "force", "moment", "acceleration_g", "torque", "description"},
                          ("name",))
        name = self.name(spec["name"], _join(where, "name"))
        where = f"load_case '{name}'"
        force = np.array(self.vector(spec.get("force", [0, 0, 0]), _join(where, "force"), 3, quantity="force"))
        moment = np.array(self.vector(spec.get("moment", [0, 0, 0]), _join(where, "moment"), 3, quantity="moment"))
        if "acceleration_g" in spec:
            key = _join(where, "acceleration_g")
            a = units.acceleration(np.array(self.vector(spec["acceleration_g"], key, 3)), gravity)
            force = force + powertrain.mass * a  # the inertia load m a at the CG
            for c in force:
                self.in_range(float(c), key, "force")
        if "torque" in spec:
            key = _join(where, "torque")
            moment = moment + self.torque(spec["torque"], key, powertrain)
            for c in moment:
                self.in_range(float(c), key, "moment")
        desc = self.string(spec["description"], _join(where, "description")) if "description" in spec else ""
        return LoadCase(name, force, moment, desc)

    def torque(self, value: Any, where: str, powertrain: Powertrain) -> np.ndarray:
        """A load case's ``torque`` table as a moment vector, N m: engine_Nm x gear_ratio x
        factor about the unit vector of ``axis`` (default: the powertrain's crank axis)."""
        has_crank = powertrain.crank_axis is not None
        spec = self.table(value, where, {"engine_Nm", "gear_ratio", "factor", "axis"}, ("engine_Nm",))
        if "axis" not in spec and not has_crank:
            self.fail(_join(where, "axis"), "required key is missing (the model has no powertrain.crank_axis to default to)")
        engine = self.number(spec["engine_Nm"], _join(where, "engine_Nm"), quantity="moment")
        ratio = self.number(spec.get("gear_ratio", 1.0), _join(where, "gear_ratio"), positive=True)
        factor = self.number(spec.get("factor", 1.0), _join(where, "factor"), positive=True)
        axis = self.direction(spec["axis"], _join(where, "axis")) if "axis" in spec \
            else np.asarray(powertrain.crank_axis, dtype=float)
        return engine * ratio * factor * axis


def measured_range_problem(points: Sequence[tuple[float, float]], rotational: bool = False) -> str | None:
    """Why measured (deflection, force) ``points`` (mm and N, or deg and N m when
    ``rotational``) lie outside the physical range (``LIMITS``: a length or angle, a force or
    moment, and the slope between neighbours a stiffness), in words; None when they do not."""
    x_q, f_q, k_q = ("angle", "moment", "rotational stiffness") if rotational else ("length", "force", "stiffness")
    xu, fu = ("deg", "N m") if rotational else ("mm", "N")
    for x, f in points:
        for value, q, what in ((x, x_q, "deflection"), (f, f_q, "force")):
            problem = LIMITS[q].problem(value)
            if problem:
                return f"the {what} at the point ({x:g}, {f:g}) {problem}: outside the physical range of a {q} " \
                       "(docs/model-format.md)"
    largest = LIMITS[k_q].largest
    for (x0, f0), (x1, f1) in zip(points, points[1:]):
        if x1 > x0 and abs(f1 - f0) > largest * (x1 - x0):
            return (f"the slope between deflections {x0:g} and {x1:g} {xu} exceeds {largest:g} {fu}/{xu}: outside the "
                    f"physical range of a {k_q} (docs/model-format.md)")
    return None


def read_model(path: str | Path) -> Model:
    """Read and check a model file; SI values inside.  A curve's ``file`` is read relative to
    the model file's directory.  Raises ModelError (one line)."""
    path = Path(path)
    return parse_model(read_text_file(path), str(path))


def read_text_file(path: str | Path) -> str:
    """The text of a model, study or curve file; ModelError (one line naming it) when it
    cannot be read, is not a regular file (a FIFO, a device: never waited on), is larger than
    MAX_TEXT_BYTES or is not UTF-8 text."""
    path = Path(path)
    try:
        return _regular_text(path)
    except _Unreadable as exc:
        raise ModelError(f"{path}: cannot read the file: {exc}" if exc.os_error else f"{path}: {exc}") from None


class _Unreadable(Exception):
    """Why a file cannot be read as text (``os_error``: the system's reason, e.g. 'No such
    file or directory')."""

    def __init__(self, message: str, os_error: bool = False):
        super().__init__(message)
        self.os_error = os_error


_KINDS = ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))


def _regular_text(path: Path) -> str:
    """The UTF-8 text of the regular file ``path``, read whole; _Unreadable otherwise.  Opened
    without blocking (a FIFO with no writer does not wait) and checked before it is read."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise _Unreadable(exc.strerror or str(exc), os_error=True) from None
    info = os.fstat(fd)
    mode, size = info.st_mode, info.st_size
    too_big = f"is larger than {MAX_TEXT_BYTES // 2**20} MiB, the limit of a model, study or curve file"
    problem = None
    if stat.S_ISDIR(mode):
        problem = _Unreadable("Is a directory", os_error=True)
    elif not stat.S_ISREG(mode):
        kind = next((name for test, name in _KINDS if test(mode)), "not a file")
        problem = _Unreadable(f"not a regular file ({kind}); give the path of a file")
    elif size > MAX_TEXT_BYTES:
        problem = _Unreadable(f"{size / 2**20:.1f} MiB {too_big}")
    if problem is not None:
        os.close(fd)
        raise problem
    with os.fdopen(fd, "rb") as fh:
        try:
            data = fh.read(MAX_TEXT_BYTES + 1)
        except OSError as exc:
            raise _Unreadable(exc.strerror or str(exc), os_error=True) from None
    if len(data) > MAX_TEXT_BYTES:  # grew while it was read, or a special file that reports size 0
        raise _Unreadable(f"it {too_big}")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise _Unreadable("not a text file (UTF-8)") from None


def load_toml(text: str, source: str) -> dict:
    """The TOML ``text`` as a dict; ModelError naming ``source`` when it is malformed or
    nested too deeply for the parser."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{source}: malformed TOML: {exc}") from None
    except RecursionError:
        raise ModelError(f"{source}: malformed TOML: arrays or tables nested too deeply (hundreds of levels)") from None


def parse_model(text: str, source: str = "<model>", base: str | Path | None = None) -> Model:
    """Parse and check model TOML ``text``; ``source`` names it in error messages.  A curve's
    ``file`` is read relative to ``base`` (default: the directory of ``source``, the current
    directory for a source that is not a path)."""
    r = _Reader(source, Path(base) if base is not None else None)
    data = load_toml(text, source)
    r.table(data, "", {"model", "powertrain", "mount", "strut", "load_case", "requirements", "body"}, ("powertrain",))
    head = r.table(data.get("model", {}), "model", {"name", "gravity", "description"})
    name = r.string(head["name"], "model.name") if "name" in head else Path(source).stem
    gravity = r.number(head.get("gravity", 9.80665), "model.gravity", positive=True, quantity="gravity")
    if "description" in head:
        r.string(head["description"], "model.description")
    powertrain = r.powertrain(data["powertrain"])
    mounts = tuple(r.mount(m, f"mount[{i}]", None) for i, m in enumerate(_array(r, data, "mount")))
    struts = tuple(r.strut(s, i) for i, s in enumerate(_array(r, data, "strut")))
    bodies = tuple(r.body(b, i) for i, b in enumerate(_array(r, data, "body")))
    _unique(r, "body", [b.name for b in bodies], "body")
    check_between(r, mounts, struts, bodies)
    cases = tuple(r.load_case(c, i, powertrain, gravity) for i, c in enumerate(_array(r, data, "load_case")))
    if not mounts and not struts:
        r.fail("mount", "the model has no mount")
    _unique(r, "mount", [m.name for m in mounts] + [s.name for s in struts], "mount or strut")
    _unique(r, "load_case", [c.name for c in cases], "load case")
    reqs = parse_requirements(r, data.get("requirements"), "requirements", mount_names(mounts, struts),
                              [c.name for c in cases], powertrain.inertia is not None)
    return Model(name, source, gravity, powertrain, mounts, struts, cases, reqs, bodies)


def check_between(r: _Reader, mounts: Sequence[Mount], struts: Sequence[Strut], bodies: Sequence[Body]) -> None:
    """Every ``between`` names 'powertrain', 'ground' or a [[body]] (with a "did you mean"),
    every [[body]] is joined by some mount or strut, and each holds on to the ground through
    some chain of mounts (else it could fall freely: a mechanism)."""
    known = [*RESERVED_BODIES, *(b.name for b in bodies)]
    pairs: list[tuple[str, str]] = []
    for where, between in [*((f"mount '{m.name}'", m.between) for m in mounts),
                           *((f"strut '{s.name}'", s.between) for s in struts)]:
        for i, body in enumerate(between):
            if body not in known:
                hint = difflib.get_close_matches(body, known, n=1)
                r.fail(_join(where, f"between[{i}]"), f"no body '{body}'" + (
                    f" (did you mean '{hint[0]}'?)" if hint else f" (known: {', '.join(known)})"))
        pairs.append(between)
    grounded = {"ground"}
    grew = True
    while grew:  # the bodies that a chain of mounts ties to the ground
        grew = False
        for side_a, side_b in pairs:
            if (side_a in grounded) != (side_b in grounded):
                grounded |= {side_a, side_b}
                grew = True
    for b in bodies:
        if not any(b.name in p for p in pairs):
            r.fail(f"body '{b.name}'", "no mount or strut joins it (name it in a mount's `between`)")
        if b.name not in grounded:
            r.fail(f"body '{b.name}'", "no chain of mounts ties it to the ground (give it a bushing with "
                   f"between = [\"{b.name}\", \"ground\"]): it would fall freely")
    if "powertrain" not in grounded:
        r.fail("mount", "no chain of mounts ties the powertrain to the ground (every `between` leaves it out)")


def mount_names(mounts: Sequence[Mount], struts: Sequence[Strut]) -> list[str]:
    """Every name a requirement or a study may give a mount by: the ordinary mounts, each
    strut's '<strut>/mount1' and '<strut>/mount2' (generic model) and '<strut>' (its one
    mount in the simplified model)."""
    return [m.name for m in mounts] + [f"{s.name}/{k}" for s in struts for k in ("mount1", "mount2")] + \
        [s.name for s in struts]


REQUIREMENT_KEYS = {"mount", "direction", "component", "mode", "cases", "min", "max"}
CG_TABLE_COMPONENTS = ("x", "y", "z", "alpha", "beta", "gamma", "translation", "rotation")


def parse_requirements(r: _Reader, value: Any, where: str, mounts: Sequence[str], cases: Sequence[str],
                       has_inertia: bool) -> tuple[Requirement, ...]:
    """The ``[requirements]`` table (docs/model-format.md): arrays ``travel``, ``force``,
    ``cg``, ``frequency`` and ``decoupling`` of limits, each checked against the model's
    mounts and load cases; () when ``value`` is None.  Frequency and decoupling need the
    powertrain's inertia."""
    if value is None:
        return ()
    spec = r.table(value, where, set(TABLES))
    out: list[Requirement] = []
    for kind in TABLES:
        items = spec.get(kind, [])
        if not isinstance(items, list):
            r.fail(_join(where, kind), f"must be an array of tables ([[{where}.{kind}]]), got {_show(items)}")
        for i, item in enumerate(items):
            at = f"{where}.{kind}[{i}]"
            if kind in ("frequency", "decoupling") and not has_inertia:
                r.fail(at, "the modes need powertrain.inertia, which the model does not give")
            quantity = TABLES[kind]
            if kind in ("frequency", "decoupling"):
                out += mode_requirements(r, item, at, quantity, mounts, cases, kind)
                continue
            if kind == "cg" and isinstance(item, dict):
                comp = item.get("component", "translation")
                if comp not in CG_TABLE_COMPONENTS:
                    r.fail(_join(at, "component"), f"must be one of {', '.join(CG_TABLE_COMPONENTS)}, got {_show(comp)}")
                rot = comp in ("alpha", "beta", "gamma", "rotation")
                quantity = "cg_rotation_deg" if rot else "cg_translation_mm"
                item = {**item, "component": {"translation": "magnitude", "rotation": "magnitude"}.get(comp, comp)}
            out.append(requirement(r, item, at, quantity, mounts, cases, kind))
    return tuple(out)


#: the keys of a frequency window given in engine speed (docs/model-format.md)
SPEED_KEYS = {"order", "rpm", "keep", "factor"}


def mode_requirements(r: _Reader, value: Any, where: str, quantity: str, mounts: Sequence[str],
                      cases: Sequence[str], kind: str) -> list[Requirement]:
    """A mode requirement: one, or one per mode (1..6) for a decoupling limit or an
    engine-speed window that names no ``mode``."""
    every = isinstance(value, dict) and "mode" not in value and (
        (quantity == "decoupling_percent" and kind != "constraint") or
        (quantity == "frequency_Hz" and bool(SPEED_KEYS & set(value))))
    if not every:
        return [requirement(r, value, where, quantity, mounts, cases, kind)]
    return [requirement(r, {**value, "mode": m}, where, quantity, mounts, cases,
                        kind if kind == "constraint" else f"{kind} mode {m}") for m in range(1, 7)]


def engine_speed(r: _Reader, spec: dict, where: str) -> EngineSpeed:
    """A frequency window in engine speed: ``order`` (> 0), ``rpm`` (a speed > 0 or
    [min, max], min < max), ``keep`` (outside, inside, below, above; default outside) and
    ``factor`` (> 0, default 1); never with ``min`` or ``max`` (those are Hz)."""
    for k in ("min", "max"):
        if k in spec:
            r.fail(_join(where, k), "give either min/max (Hz) or an engine-speed window (order and rpm), not both")
    for k in ("order", "rpm"):
        if k not in spec:
            r.fail(_join(where, k), "required key is missing (an engine-speed window needs `order` and `rpm`)")
    order = r.number(spec["order"], _join(where, "order"), positive=True)
    rpm = spec["rpm"]
    single = not isinstance(rpm, list)
    if single:
        lo = hi = r.number(rpm, _join(where, "rpm"), positive=True)
    else:
        if len(rpm) != 2:
            r.fail(_join(where, "rpm"), f"must be an engine speed or [min, max] in rpm, got {_show(rpm)}")
        lo, hi = (r.number(v, f"{_join(where, 'rpm')}[{i}]", positive=True) for i, v in enumerate(rpm))
        if not lo < hi:
            r.fail(_join(where, "rpm"), f"min must be below max: {lo:g}, {hi:g}")
    keep = r.choice(spec, "keep", where, KEEP, "outside")
    if single and keep in ("outside", "inside"):
        r.fail(_join(where, "keep"), f"one engine speed ({lo:g} rpm) has no band to keep {keep} of: give "
                                     "rpm = [min, max], or keep = \"below\" or \"above\"")
    factor = r.number(spec.get("factor", 1.0), _join(where, "factor"), positive=True)
    return EngineSpeed(order, lo, hi, keep, factor, single)


def requirement(r: _Reader, value: Any, where: str, quantity: str, mounts: Sequence[str], cases: Sequence[str],
                kind: str) -> Requirement:
    """One limit on ``quantity`` from a table with its selectors (mount and direction, a
    component, a mode, cases) and ``min`` and/or ``max`` in the quantity's field unit, held
    in SI; or, for a frequency, an engine-speed window (``engine_speed``)."""
    need = QUANTITIES[quantity][1]
    allowed = {"min", "max", "cases"} | {"mount": {"mount", "direction"}, "mount-component": {"mount", "component"},
                                         "component": {"component"}, "mode": {"mode"}}[need]
    if quantity == "frequency_Hz":
        allowed |= SPEED_KEYS
    spec = r.table(value, where, allowed | ({"quantity"} if kind == "constraint" else set()),
                   {"mount": ("mount", "direction"), "mount-component": ("mount",), "component": (),
                    "mode": ("mode",)}[need])
    mount = component = mode = None
    if "mount" in spec:
        mount = r.string(spec["mount"], _join(where, "mount"))
        if mount not in mounts:
            hint = difflib.get_close_matches(mount, list(mounts), n=1)
            r.fail(_join(where, "mount"), f"no mount '{mount}'" + (f" (did you mean '{hint[0]}'?)" if hint else
                                                                   f" (known: {', '.join(mounts)})"))
    if need == "mount":
        component = r.choice(spec, "direction", where, REQ_DIRECTIONS, None)
    elif need == "mount-component":
        component = r.choice(spec, "component", where, FORCE_COMPONENTS, "magnitude")
    elif need == "component":
        component = r.choice(spec, "component", where, CG_COMPONENTS[quantity], "magnitude")
    else:
        m = spec["mode"]
        if isinstance(m, bool) or not isinstance(m, int) or not 1 <= m <= 6:
            r.fail(_join(where, "mode"), f"must be a mode number 1..6 (ascending frequency), got {_show(m)}")
        mode = m
    sel = None
    if "cases" in spec:
        v = spec["cases"]
        if not isinstance(v, list) or not v:
            r.fail(_join(where, "cases"), f"must be a non-empty list of load case names, got {_show(v)}")
        for c in v:
            if not isinstance(c, str) or c not in cases:
                r.fail(_join(where, "cases"), f"no load case {_show(c)} (known: {', '.join(cases) or 'none'})")
        sel = tuple(v)
    speed = engine_speed(r, spec, where) if quantity == "frequency_Hz" and SPEED_KEYS & set(spec) else None
    if speed is not None:
        lo, hi = speed.limits_Hz
    else:
        lo = r.number(spec["min"], _join(where, "min")) if "min" in spec else None
        hi = r.number(spec["max"], _join(where, "max")) if "max" in spec else None
        if lo is None and hi is None:
            r.fail(where, "give `min`, `max` or both (in " + QUANTITIES[quantity][0] + ")" +
                   (", or `order` and `rpm`" if quantity == "frequency_Hz" else ""))
        if lo is not None and hi is not None and not lo < hi:
            r.fail(_join(where, "min"), f"must be below max: min {lo:g}, max {hi:g}")
    shown = component if component != "magnitude" else (
        {"cg_translation_mm": "translation", "cg_rotation_deg": "rotation"}.get(quantity, "magnitude"))
    what = " ".join(str(p) for p in (quantity if kind == "constraint" else kind, mount, shown,
                                       f"mode {mode}" if mode and "mode" not in kind else None,
                                       speed.text() if speed is not None else None) if p)
    unit = si_per_unit(quantity)  # the limits held in SI from here on
    return Requirement(quantity, what, mount, component, mode, sel, None if lo is None else lo * unit,
                       None if hi is None else hi * unit, speed is not None and speed.keep == "outside", speed)


def _array(r: _Reader, data: dict, key: str) -> list:
    value = data.get(key, [])
    if not isinstance(value, list):
        r.fail(key, f"must be an array of tables ([[{key}]]), got {_show(value)}")
    return value


def _unique(r: _Reader, where: str, names: list[str], what: str) -> None:
    seen = set()
    for n in names:
        if n in seen:
            r.fail(f"{where} '{n}'", f"duplicate {what} name '{n}'")
        seen.add(n)


def _join(where: str, key: str) -> str:
    if not where:
        return key
    return f"{where}.{key}" if not where.endswith("'") else f"{where} {key}"


def _fmt(values: Sequence[Any] | np.ndarray) -> str:
    return "[" + ", ".join(f"{float(v):g}" if not isinstance(v, list) else _fmt(v) for v in values) + "]"


SHOWN_CHARS = 60  #: a value quoted in a message is cut to about this many characters


def _show(value: Any) -> str:
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list) and len(value) > 12:
        return f"a list of {len(value)} values"
    try:
        text = repr(value) if isinstance(value, str) else str(value)
    except (RecursionError, ValueError):  # nested lists hundreds deep; an integer of thousands of digits
        return "a nested list" if isinstance(value, list) else f"a {type(value).__name__}"
    return text if len(text) <= SHOWN_CHARS else text[:SHOWN_CHARS - 3] + "..."
