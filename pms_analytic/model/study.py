"""Reading a study file (docs/study-format.md) and sampling its designs.

A study names the parameters of a model to vary, their bounds and how to sample them; the
optimiser reads the same parameters as bounds and the study's objective and constraints.
Every problem raises ``ModelError`` with one line naming the study file, the key and the
value (the reader's style).  Sampling is pure and seeded: the same study gives the same
designs on any machine (numpy's PCG64 and ``scipy.stats.qmc``).

Targets (``Parameter.target``):

- ``<mount>.<translational|rotational>.<u|v|w>`` with ``scale``: that curve's forces times
  the factor (tuning points stay);
- ``<mount>.position.<x|y|z>`` with ``offset`` (mm, VCS);
- ``<mount>.orientation.<u|v|w>`` with ``angle`` (deg): the mount's frame turned about its
  own local axis, right-handed;
- ``powertrain.mass`` and ``powertrain.inertia`` with ``scale``; ``powertrain.cg.<x|y|z>``
  with ``offset`` (mm);
- ``loads`` (every load case) or ``load_case.<name>`` with ``scale``;
- ``<mount>.hydraulic.<k1|k2|fluid_mass|fluid_damping|rubber_damping>`` with ``scale``:
  that value of the mount's hydraulic law (every direction that has one; dynamics only);
- ``<mount>.dynamic_stiffness.<u|v|w|ru|rv|rw>`` with ``scale``: that direction's table's
  storage stiffness (the loss angle stays; dynamics only);
- ``<mount>.maxwell.<u|v|w|ru|rv|rw>`` with ``scale``: k0 (where given) and every k_i of
  that direction's Maxwell series (dynamics only);
- ``<mount>.body_side.<translational|rotational>.<u|v|w>`` with ``scale``: the forces of
  that direction's attachment curve (statics and dynamics).

A target on a mount without that key (no hydraulic law, no table or series on that
direction, a rigid attachment there) is refused.

A strut's mounts are ``<strut>/mount1`` and ``<strut>/mount2`` (the generic model) and
``<strut>/simplified`` (its one mount in the simplified model).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pms_analytic.model import units
from pms_analytic.model.dynamic import DynamicTable, Hydraulic, Maxwell
from pms_analytic.model.model import Model
from pms_analytic.model.reader import _join, _Reader, _show, load_toml, mode_requirements, parse_requirements, read_text_file
from pms_analytic.model.requirements import QUANTITIES, Requirement

METHODS: tuple[str, ...] = ("grid", "lhs", "random", "corners")
CURVE_GROUPS = ("translational", "rotational")
AXES = {"position": ("x", "y", "z"), "orientation": ("u", "v", "w"), "translational": ("u", "v", "w"),
        "rotational": ("u", "v", "w"), "cg": ("x", "y", "z")}
KIND_OF_FIELD = {"curve": "scale", "position": "offset", "orientation": "angle", "mass": "scale",
                 "inertia": "scale", "cg": "offset", "loads": "scale", "load_case": "scale",
                 "hydraulic": "scale", "dynamic_stiffness": "scale", "maxwell": "scale", "body_side": "scale"}
#: the values of a hydraulic law a study may scale (the model keys of ``[mount.hydraulic]``)
HYDRAULIC_KEYS = ("k1", "k2", "fluid_mass", "fluid_damping", "rubber_damping")
#: the directions of a table or a Maxwell series (the keys of ``[mount.dynamic_stiffness]``)
DYNAMIC_DIRECTIONS = ("u", "v", "w", "ru", "rv", "rw")
#: targets that change a mount's frequency-dependent law only (the statics do not see them)
DYNAMIC_FIELDS = ("hydraulic", "dynamic_stiffness", "maxwell")
UNITS = {"scale": "", "offset": "mm", "angle": "deg"}
OBJECTIVES: dict[str, str] = {
    "min_decoupling_percent": "the smallest dominant-KED share over the six modes at the dead-weight point, %",
    "mean_decoupling_percent": "the mean dominant-KED share over the six modes at the dead-weight point, %",
    "max_cg_translation_mm": "the largest CG translation (magnitude) over the load cases, mm",
    "max_cg_rotation_deg": "the largest CG rotation (magnitude) over the load cases, deg",
    "max_mount_travel_mm": "the largest |deflection| of any mount direction (u, v, w) over the load cases, mm",
    "max_mount_force_N": "the largest mount reaction (magnitude) over the load cases, N",
    "min_damping_ratio": "the smallest modal damping ratio of the six modes at their own frequency (a model with "
                         "dynamic_stiffness, hydraulic or maxwell laws)",
}
MODE_OBJECTIVES = ("min_decoupling_percent", "mean_decoupling_percent", "min_damping_ratio")
DEFAULT_LEVELS = 3


@dataclass(frozen=True)
class Parameter:
    """One varied parameter.

    Attributes:
        name: its column in the result table.
        target: what it changes, as written (see the module docstring).
        field: 'curve', 'position', 'orientation', 'mass', 'inertia', 'cg', 'loads',
            'load_case', 'hydraulic', 'dynamic_stiffness', 'maxwell' or 'body_side'.
        kind: 'scale' (a factor), 'offset' (mm added) or 'angle' (deg turned).
        low, high: the bounds, in the kind's unit.
        mount: the mount's name as the study gives it ('engine', 'torque_strut/mount1',
            'torque_strut/simplified'), or None.
        group: 'translational' or 'rotational' for a curve or a body side; the key
            (``HYDRAULIC_KEYS``) of a hydraulic law; else None.
        axis: 0..2 (u v w or x y z); 0..5 (u v w ru rv rw) for a table or a Maxwell series;
            or None.
        case: the load case of 'load_case', else None.
        levels: grid levels of this parameter (None: the study's ``levels``).
    """

    name: str
    target: str
    field: str
    kind: str
    low: float
    high: float
    mount: str | None = None
    group: str | None = None
    axis: int | None = None
    case: str | None = None
    levels: int | None = None

    @property
    def index(self) -> int:
        """``axis`` of a parameter that has one (a curve, position, orientation or CG);
        ValueError otherwise."""
        if self.axis is None:
            raise ValueError(f"parameter '{self.name}' ({self.target}) has no axis")
        return self.axis

    @property
    def curve_group(self) -> str:
        """``group`` of a curve or body-side parameter ('translational' or 'rotational'), or
        the key of a hydraulic one; ValueError otherwise."""
        if self.group is None:
            raise ValueError(f"parameter '{self.name}' ({self.target}) is not a curve's")
        return self.group

    @property
    def direction(self) -> int:
        """The direction of a curve or body-side parameter among a mount's six (u v w
        translational, u v w rotational), or of a table or Maxwell one; ValueError
        otherwise."""
        if self.field in ("curve", "body_side"):
            return self.index + (3 if self.curve_group == "rotational" else 0)
        if self.field in ("dynamic_stiffness", "maxwell"):
            return self.index
        raise ValueError(f"parameter '{self.name}' ({self.target}) has no mount direction")

    @property
    def load_case(self) -> str:
        """``case`` of a load-case parameter; ValueError otherwise."""
        if self.case is None:
            raise ValueError(f"parameter '{self.name}' ({self.target}) is not a load case's")
        return self.case


@dataclass(frozen=True)
class Objective:
    """What ``pms optimize`` seeks.

    Attributes:
        name: a key of ``OBJECTIVES``.
        sense: 'maximize' or 'minimize'.
    """

    name: str
    sense: str


@dataclass(frozen=True)
class Study:
    """A study file, checked against its model.

    Attributes:
        source: the file it was read from.
        method: 'grid', 'lhs', 'random' or 'corners'.
        samples: designs of lhs and random (None for grid and corners).
        seed: the random seed (lhs, random; the optimiser's).
        levels: grid levels of a parameter that gives none.
        parameters: the varied parameters, in the file's order.
        modes: the modes of every design are wanted ([outputs] modes).
        requirements: the study's own [requirements] (added to the model's).
        objective: the optimiser's objective, or None.
        constraints: the optimiser's constraints.
        chunk: designs per chunk (None: chosen from the size of the sweep).
    """

    source: str
    method: str
    samples: int | None
    seed: int
    levels: int
    parameters: tuple[Parameter, ...]
    modes: bool = False
    requirements: tuple[Requirement, ...] = ()
    objective: Objective | None = None
    constraints: tuple[Requirement, ...] = ()
    chunk: int | None = None

    @property
    def names(self) -> list[str]:
        """The parameter names (table columns), in order."""
        return [p.name for p in self.parameters]

    @property
    def goal(self) -> Objective:
        """``objective`` of a study that has one (what ``pms optimize`` needs); ValueError
        otherwise."""
        if self.objective is None:
            raise ValueError("the study has no [objective]")
        return self.objective

    @property
    def needs_modes(self) -> bool:
        """Modes are computed: asked for, or a requirement, constraint or objective needs them."""
        return (self.modes or any(r.per_mode for r in self.requirements + self.constraints)
                or (self.objective is not None and self.objective.name in MODE_OBJECTIVES))


def read_study(path: str | Path, model: Model, sampled: bool = True) -> Study:
    """Read and check a study file against ``model`` (its mounts, cases and inertia);
    ``sampled`` False for the optimiser, which ignores ``[study] method`` (its parameters
    are bounds).  Raises ModelError (one line naming the file, the key and the value)."""
    path = Path(path)
    return parse_study(read_text_file(path), model, str(path), sampled)


def _positive_int(r: _Reader, value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        r.fail(where, f"must be a positive whole number, got {_show(value)}")
    return int(value)


def parse_study(text: str, model: Model, source: str = "<study>", sampled: bool = True) -> Study:
    """Parse and check study TOML ``text`` against ``model``; ``source`` names it in errors
    (``sampled``: see ``read_study``)."""
    r = _Reader(source)
    data = load_toml(text, source)
    r.table(data, "", {"study", "parameter", "outputs", "requirements", "objective", "constraint"},
            ("parameter",))
    head = r.table(data.get("study", {}), "study", {"method", "samples", "seed", "levels", "chunk", "description"})
    method = r.choice(head, "method", "study", METHODS, "lhs")
    samples = None
    if not sampled:
        method = "random"  # ignored by the optimiser; `samples` then means nothing either
        samples = _positive_int(r, head["samples"], "study.samples") if "samples" in head else 1
    elif method in ("lhs", "random"):
        if "samples" not in head:
            r.fail("study.samples", f"required key is missing (method '{method}' draws that many designs)")
        samples = _positive_int(r, head["samples"], "study.samples")
    elif "samples" in head:
        r.fail("study.samples", f"does not go with method '{method}' (grid takes `levels`, corners 2^n designs)")
    seed = head.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        r.fail("study.seed", f"must be a whole number >= 0, got {_show(seed)}")
    levels = _positive_int(r, head.get("levels", DEFAULT_LEVELS), "study.levels")
    chunk = _positive_int(r, head["chunk"], "study.chunk") if "chunk" in head else None
    if "description" in head:
        r.string(head["description"], "study.description")
    raw = data["parameter"]
    if not isinstance(raw, list) or not raw:
        r.fail("parameter", f"must be a non-empty array of tables ([[parameter]]), got {_show(raw)}")
    params: list[Parameter] = []
    for i, spec in enumerate(raw):
        params.append(_parameter(r, spec, i, model, method))
    _no_duplicates(r, params)
    outputs = r.table(data.get("outputs", {}), "outputs", {"modes"})
    modes = r.boolean(outputs.get("modes", False), "outputs.modes")
    from pms_analytic.model.reader import mount_names

    names = mount_names(model.mounts, model.struts)
    cases = [c.name for c in model.load_cases]
    has_inertia = model.powertrain.inertia is not None
    reqs = parse_requirements(r, data.get("requirements"), "requirements", names, cases, has_inertia)
    objective = None
    if "objective" in data:
        obj = r.table(data["objective"], "objective", {"maximize", "minimize"})
        if len(obj) != 1:
            r.fail("objective", "give exactly one of `maximize` or `minimize`")
        (sense, name), = obj.items()
        if not isinstance(name, str) or name not in OBJECTIVES:
            r.fail(_join("objective", sense), f"must be one of {', '.join(OBJECTIVES)}, got {_show(name)}")
        if name in MODE_OBJECTIVES and not has_inertia:
            r.fail(_join("objective", sense), f"{name!r} needs the modes, and the model gives no powertrain.inertia")
        if name == "min_damping_ratio" and not any(law is not None for _, m in study_mounts(model)
                                                   for law in m.frequency_dependent):
            r.fail(_join("objective", sense), f"{name!r} needs the modes at their own frequency, and no mount of the "
                                              "model has a dynamic_stiffness, hydraulic or maxwell law")
        objective = Objective(name, sense)
    constraints = []
    raw_c = data.get("constraint", [])
    if not isinstance(raw_c, list):
        r.fail("constraint", f"must be an array of tables ([[constraint]]), got {_show(raw_c)}")
    for i, spec in enumerate(raw_c):
        at = f"constraint[{i}]"
        spec = r.table(spec, at, set(spec) if isinstance(spec, dict) else set(), ("quantity",))
        q = spec["quantity"]
        if not isinstance(q, str) or q not in QUANTITIES:
            r.fail(_join(at, "quantity"), f"must be one of {', '.join(QUANTITIES)}, got {_show(q)}")
        if q in ("frequency_Hz", "decoupling_percent") and not has_inertia:
            r.fail(_join(at, "quantity"), f"{q!r} needs the modes, and the model gives no powertrain.inertia")
        constraints += mode_requirements(r, spec, at, q, names, cases, "constraint")
    return Study(source, method, samples, int(seed), levels, tuple(params), modes, reqs, objective,
                 tuple(constraints), chunk)


def _no_duplicates(r: _Reader, params: list[Parameter]) -> None:
    seen: dict[str, str] = {}
    targets: dict[str, str] = {}
    for p in params:
        where = f"parameter '{p.name}'"
        if p.name in seen:
            r.fail(_join(where, "name"), f"duplicate parameter name {p.name!r}")
        seen[p.name] = p.name
        if p.target in targets:
            r.fail(_join(where, "target"), f"{p.target!r} is already varied by parameter {targets[p.target]!r}")
        targets[p.target] = p.name


PARAMETER_KEYS = {"name", "target", "scale", "offset", "angle", "levels"}
#: the sweep table's columns besides ``pms solve --format csv``'s: the design number, the
#: static step, the requirements' and the modes' (docs/study-format.md, "The result table")
DESIGN_COLUMN = "design"
STATIC_COLUMNS = ("static_converged",)
REQUIREMENT_COLUMNS = ("requirement", "margin", "margin_relative", "case_pass", "design_pass")
MODE_COLUMNS = tuple(f"mode{j}_{what}" for j in range(1, 7) for what in ("Hz", "dominant", "decoupling_percent"))
#: with modes and a model with frequency-dependent laws: the modes at their own frequency
DYNAMIC_MODE_COLUMNS = tuple(f"mode{j}_{what}" for j in range(1, 7) for what in ("dynamic_Hz", "damping_ratio"))
RESERVED = {DESIGN_COLUMN, *STATIC_COLUMNS, *REQUIREMENT_COLUMNS, *MODE_COLUMNS,
            *DYNAMIC_MODE_COLUMNS}  #: names a parameter may not take
#: characters a parameter name (a CSV header) may not hold: the separator, the quote, line breaks
HEADER_UNSAFE = {",", '"', "\n", "\r"}


def _parameter(r: _Reader, spec: Any, i: int, model: Model, method: str) -> Parameter:
    where = f"parameter[{i}]"
    spec = r.table(spec, where, PARAMETER_KEYS, ("name", "target"))
    name = r.string(spec["name"], _join(where, "name"))
    from pms_analytic.model.output import CSV_COLUMNS

    if name in RESERVED or name in CSV_COLUMNS:
        r.fail(_join(where, "name"), f"{name!r} is a column of the result table already; choose another name")
    bad = sorted(c for c in set(name) if c in HEADER_UNSAFE or not c.isprintable())
    if not name.strip() or name != name.strip() or bad:
        why = (f"holds {', '.join(repr(c) for c in bad)}" if bad else "is empty or starts or ends with a space")
        r.fail(_join(where, "name"), f"{_show(name)} {why}: a column name of the result table (a CSV header) must "
                                     "be printable, without commas, quotes or spaces at its ends")
    where = f"parameter '{name}'"
    target = r.string(spec["target"], _join(where, "target"))
    fld, mount, group, axis, case = _target(r, target, _join(where, "target"), model)
    kind = KIND_OF_FIELD[fld]
    given = [k for k in ("scale", "offset", "angle") if k in spec]
    if given != [kind]:
        unit = f" ({UNITS[kind]})" if UNITS[kind] else ""
        r.fail(where, f"target {target!r} takes `{kind} = [low, high]`{unit}" +
               (f", not `{given[0]}`" if given and given[0] != kind else ""))
    at = _join(where, kind)
    bounds = r.vector(spec[kind], at, 2)
    low, high = bounds
    if not low < high:
        r.fail(at, f"the low bound must be below the high one: {_show(spec[kind])}")
    if kind == "scale" and not low > 0:
        r.fail(at, f"a scale must be positive: {_show(spec[kind])}")
    if kind == "angle" and max(abs(low), abs(high)) > 180.0:
        r.fail(at, f"an angle must lie within [-180, 180] deg: {_show(spec[kind])}")
    problem = _edited_range_problem(model, fld, mount, group, low, high) if kind == "scale" else None
    if problem:
        r.fail(at, f"{_show(spec[kind])}: {problem}: outside the physical range (docs/model-format.md)")
    levels = None
    if "levels" in spec:
        if method != "grid":
            r.fail(_join(where, "levels"), f"goes only with method 'grid' (this study is '{method}')")
        levels = _positive_int(r, spec["levels"], _join(where, "levels"))
    return Parameter(name, target, fld, kind, low, high, mount, group, axis, case, levels)


def _edited_range_problem(model: Model, fld: str, mount: str | None, group: str | None, low: float,
                          high: float) -> str | None:
    """Why scaling a quantity of ``model`` by ``low`` .. ``high`` takes it outside the
    physical range of a model file (``model.LIMITS``), in words; None when both ends stay
    inside (the values a design would solve with, checked before any is solved)."""
    from pms_analytic.model.model import LIMITS

    values: list[tuple[str, float]] = []  # (quantity, value in the file's units)
    if fld == "mass":
        values = [("mass", model.powertrain.mass)]
    elif fld == "inertia" and model.powertrain.inertia is not None:
        values = [("inertia", float(v)) for v in np.diag(model.powertrain.inertia)]
    elif fld in ("loads", "load_case"):
        for c in model.load_cases:
            values += [("force", float(v)) for v in c.force] + [("moment", float(v)) for v in c.moment]
    elif fld in ("curve", "body_side") and mount is not None:
        m = dict(study_mounts(model))[mount]
        own = m.translational if group == "translational" else m.rotational
        body = m.body_side[:3] if group == "translational" else m.body_side[3:]
        q, unit = ("stiffness", units.N_PER_MM) if group == "translational" else ("rotational stiffness",
                                                                                  units.NM_PER_DEG)
        values = [(q, c.max_slope / unit) for c in (own if fld == "curve" else body) if c is not None and not c.is_zero]
    elif fld == "hydraulic" and mount is not None and group is not None:
        q, unit = {"k1": ("stiffness", units.N_PER_MM), "k2": ("stiffness", units.N_PER_MM),
                   "fluid_mass": ("mass", 1.0)}.get(group, ("damping", units.N_PER_MM))  # N s/mm: 1e3 N s/m
        values = [(q, float(getattr(law, group)) / unit) for law in dict(study_mounts(model))[mount].frequency_dependent
                  if isinstance(law, Hydraulic)]
    for scale in (low, high):
        for q, v in values:
            problem = LIMITS[q].problem(v * scale, zero_allowed=q not in ("mass", "inertia"))
            if problem and v != 0.0:
                return f"at {scale:g} the {q} {problem}"
    return None


def study_mounts(model: Model) -> list[tuple[str, Any]]:
    """(study name, mount) of every mount a study can target (strut mounts as STRUT/mount1,
    STRUT/mount2, STRUT/simplified)."""
    out: list[tuple[str, Any]] = [(m.name, m) for m in model.mounts]
    for s in model.struts:
        out += [(f"{s.name}/{part}", getattr(s, part)) for part in ("mount1", "mount2", "simplified")
                if getattr(s, part) is not None]
    return out


def _target(r: _Reader, target: str, where: str,
            model: Model) -> tuple[str, str | None, str | None, int | None, str | None]:
    """(field, mount, group, axis, case) of a target string, checked against the model."""
    if target in ("powertrain.mass", "powertrain.inertia"):
        fld = target.split(".")[1]
        if fld == "inertia" and model.powertrain.inertia is None:
            r.fail(where, f"{target!r}: the model gives no powertrain.inertia to scale")
        return fld, None, None, None, None
    if target.startswith("powertrain.cg."):
        ax = target[len("powertrain.cg."):]
        if ax not in AXES["cg"]:
            r.fail(where, f"{target!r}: the CG offset is along x, y or z")
        return "cg", None, None, AXES["cg"].index(ax), None
    if target == "loads":
        return "loads", None, None, None, None
    if target.startswith("load_case."):
        case = target[len("load_case."):]
        known = [c.name for c in model.load_cases]
        if case not in known:
            r.fail(where, f"{target!r}: no load case {case!r} (known: {', '.join(known) or 'none'})")
        return "load_case", None, None, None, case
    law_target = _mount_law_target(r, target, where, model)
    if law_target is not None:
        return law_target
    parts = target.rsplit(".", 2)
    if len(parts) != 3:
        r.fail(where, f"{target!r}: not a target (e.g. 'engine.translational.w', 'engine.position.z', "
                      "'engine.orientation.u', 'powertrain.mass', 'loads', 'load_case.NAME')")
    mount, group, ax = parts
    _known_mount(r, target, where, mount, model)
    if group not in AXES or group == "cg":
        r.fail(where, f"{target!r}: after the mount comes translational, rotational, position, orientation, "
                      f"hydraulic, dynamic_stiffness, maxwell or body_side, not {group!r}")
    if ax not in AXES[group]:
        r.fail(where, f"{target!r}: {group} is along {', '.join(AXES[group])}, not {ax!r}")
    fld = "curve" if group in CURVE_GROUPS else group
    if mount.endswith("/simplified") and fld == "curve" and group == "rotational":
        r.fail(where, f"{target!r}: the simplified strut model has no rotational stiffness")
    return fld, mount, group if fld == "curve" else None, AXES[group].index(ax), None


def _known_mount(r: _Reader, target: str, where: str, mount: str, model: Model) -> None:
    """Fail unless ``mount`` is a name a study may target (``mount_targets``)."""
    known = mount_targets(model)
    if mount not in known:
        import difflib

        hint = difflib.get_close_matches(mount, known, n=1)
        r.fail(where, f"{target!r}: no mount {mount!r}" + (f" (did you mean {hint[0]!r}?)" if hint else
                                                            f" (known: {', '.join(known)})"))


def _mount_law_target(r: _Reader, target: str, where: str,
                      model: Model) -> tuple[str, str | None, str | None, int | None, str | None] | None:
    """(field, mount, group, axis, None) of a hydraulic, table, Maxwell or body-side target
    (see the module docstring), checked against that mount's keys; None for any other
    target."""
    for key in ("body_side", "hydraulic", "dynamic_stiffness", "maxwell"):
        marker = f".{key}."
        if marker not in target:
            continue
        mount, rest = target.rsplit(marker, 1)
        _known_mount(r, target, where, mount, model)
        m = dict(study_mounts(model))[mount]
        if key == "body_side":
            group, _, ax = rest.partition(".")
            if group not in CURVE_GROUPS or ax not in AXES[group]:
                r.fail(where, f"{target!r}: a body side is <mount>.body_side.<translational|rotational>.<u|v|w>")
            axis = AXES[group].index(ax)
            if m.body_side[axis + (3 if group == "rotational" else 0)] is None:
                r.fail(where, f"{target!r}: mount {mount!r} has no body_side.{group}.{ax} in the model (its "
                              "attachment is rigid there): nothing to scale")
            return "body_side", mount, group, axis, None
        if key == "hydraulic":
            if rest not in HYDRAULIC_KEYS:
                r.fail(where, f"{target!r}: a hydraulic law's value is one of {', '.join(HYDRAULIC_KEYS)}, not {rest!r}")
            if not any(isinstance(law, Hydraulic) for law in m.frequency_dependent):
                r.fail(where, f"{target!r}: mount {mount!r} has no hydraulic law ([mount.hydraulic]) in the model")
            return "hydraulic", mount, rest, None, None
        if rest not in DYNAMIC_DIRECTIONS:
            r.fail(where, f"{target!r}: {key} is along {', '.join(DYNAMIC_DIRECTIONS)}, not {rest!r}")
        axis = DYNAMIC_DIRECTIONS.index(rest)
        kind = DynamicTable if key == "dynamic_stiffness" else Maxwell
        if not isinstance(m.frequency_dependent[axis], kind):
            r.fail(where, f"{target!r}: mount {mount!r} has no {key}.{rest} in the model ([mount.{key}])")
        return key, mount, None, axis, None
    return None


def mount_targets(model: Model) -> list[str]:
    """The mount names a study may target: the ordinary mounts, '<strut>/mount1',
    '<strut>/mount2' and, where the file gives one, '<strut>/simplified'."""
    out = [m.name for m in model.mounts]
    for s in model.struts:
        out += [f"{s.name}/mount1", f"{s.name}/mount2"] + ([f"{s.name}/simplified"] if s.simplified else [])
    return out


def unit_samples(study: Study) -> np.ndarray:
    """The designs in the unit cube, (D, P), each column 0 at its low bound and 1 at its
    high one: grid (every combination of each parameter's levels; the last parameter
    varies fastest), lhs (``scipy.stats.qmc.LatinHypercube``, seeded), random (uniform,
    numpy's PCG64, seeded) or corners (every combination of the bounds: 2^P designs).
    Every design at once: ``Designs`` gives them block by block."""
    return Designs(study).unit_block(0, design_count(study))


def designs(study: Study) -> np.ndarray:
    """The designs (D, P): each parameter's value (the factor, mm or deg), row d = design d."""
    return Designs(study).block(0, design_count(study))


def design_count(study: Study) -> int:
    """How many designs the study has (without drawing them; a Python int, never overflowing)."""
    if study.method == "corners":
        return 2 ** len(study.parameters)
    if study.method == "grid":
        return math.prod(p.levels or study.levels for p in study.parameters)
    if study.samples is None:
        raise ValueError(f"a {study.method} study draws no samples")
    return int(study.samples)


class Designs:
    """The designs of a study drawn block by block (``block(start, stop)`` is rows
    start..stop-1 of ``designs(study)``, bit for bit), so that a sweep holds one chunk's
    designs at a time: a grid's and the corners' from the design number (mixed-radix
    digits), random ones from the seeded PCG64 stream advanced to the block.  A Latin
    hypercube stratifies every sample against all the others, so its unit samples are drawn
    once, by scipy, and kept (``LHS_BYTES`` per sample and parameter)."""

    #: bytes an LHS holds per design and parameter (its unit samples and scipy's work arrays)
    LHS_BYTES = 24

    def __init__(self, study: Study):
        self.study = study
        self.count = design_count(study)
        self._lhs: np.ndarray | None = None
        self._lo = np.array([p.low for p in study.parameters], dtype=float)
        self._hi = np.array([p.high for p in study.parameters], dtype=float)

    def block(self, start: int, stop: int) -> np.ndarray:
        """(stop - start, P) the designs start..stop-1: each parameter's value."""
        return self._lo + self.unit_block(start, stop) * (self._hi - self._lo)

    def unit_block(self, start: int, stop: int) -> np.ndarray:
        """(stop - start, P) the designs start..stop-1 in the unit cube (see ``unit_samples``)."""
        st, P = self.study, len(self.study.parameters)
        stop = min(stop, self.count)
        n = max(0, stop - start)
        if st.method in ("corners", "grid"):
            if st.method == "corners":
                axes = [np.array([0.0, 1.0])] * P
            else:
                axes = [np.linspace(0.0, 1.0, lv) if lv > 1 else np.array([0.5])
                        for lv in (p.levels or st.levels for p in st.parameters)]
            index = np.arange(start, stop, dtype=np.int64)
            out = np.empty((n, P))
            for j in range(P - 1, -1, -1):  # the last parameter varies fastest
                out[:, j] = axes[j][index % len(axes[j])]
                index //= len(axes[j])
            return out
        if st.method == "random":
            rng = np.random.default_rng(st.seed)
            rng.bit_generator.advance(start * P)  # type: ignore[attr-defined]  # PCG64's: one 64-bit draw per double, row after row
            return rng.random((n, P))
        if self._lhs is None:
            self._lhs = _latin_hypercube(st)
        return self._lhs[start:stop]


def _latin_hypercube(study: Study) -> np.ndarray:
    """Every unit sample of the study's Latin hypercube (scipy's, seeded)."""
    from scipy.stats import qmc  # here: scipy is slow to import

    rng = np.random.default_rng(study.seed)
    try:
        engine = qmc.LatinHypercube(d=len(study.parameters), rng=rng)
    except TypeError:  # scipy before 1.15 calls it seed
        engine = qmc.LatinHypercube(d=len(study.parameters), seed=rng)
    return engine.random(study.samples)
