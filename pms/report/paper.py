"""The paper's published result tables, as printed: Shangguan & Chen (2012), Tables 7-10 and
12-19, all six load cases, the generic strut model, the rotational-stiffness sets I-III and
the simplified (conventional) model, with the known misprints marked.

The numbers are a hand transcription shipped with the package (``pms/data/paper_tables.json``);
the example system itself is described in ``docs/example-shangguan2011.md``.

    tables = load()
    row = tables.row("large_torque", "set_III")      # Tables 17 and 18
    row.mount("engine").force_N                       # (-1803.84, -1.16, 51.91) N

Units, everywhere in this module: CG translation mm and rotation deg (displacement from the
static equilibrium, PCS); mount deflections mm (total: static + load, in each mount's LCS);
forces N (PCS, reaction on the powertrain; strut mount 2: on the strut).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

Vec3 = tuple[float, float, float]

#: the printed quantities: CG translation (mm), CG rotation (deg), mount deflection (mm), force (N)
CG_QUANTITIES = ("cg_translation_mm", "cg_rotation_deg")
MOUNT_QUANTITIES = ("deflection_mm", "force_N")
#: the printed components of each quantity, in the paper's column order
COMPONENTS = {"cg_translation_mm": ("xp", "yp", "zp"), "cg_rotation_deg": ("alpha", "beta", "gamma"),
              "deflection_mm": ("u", "v", "w"), "force_N": ("Fx", "Fy", "Fz")}
#: the unit of each quantity
UNITS = {"cg_translation_mm": "mm", "cg_rotation_deg": "deg", "deflection_mm": "mm", "force_N": "N"}
#: the model file the tables are for (its load case names are the tables' case names)
MODEL = "shangguan2011"


class PaperDataError(ValueError):
    """The tables file is not what this module expects (names the offending entry)."""


@dataclass(frozen=True)
class Variant:
    """One strut model / rotational-stiffness variant of the paper and the analysis options
    that reproduce it.

    Attributes:
        name: 'generic', 'set_I', 'set_II', 'set_III' or 'simplified'.
        strut: ``analyse``'s strut option ('generic' or 'simplified').
        rotational: ``analyse``'s rotational option ('all', 'strut-mount1' or 'none').
        accepted: its rows are held to the acceptance tolerances.
        note: why it is special ('' for none).
    """

    name: str
    strut: str
    rotational: str
    accepted: bool
    note: str = ""

    @property
    def label(self) -> str:
        """The name as the paper writes it: 'set II', 'generic', 'simplified'."""
        return self.name.replace("_", " ")


@dataclass(frozen=True)
class Acceptance:
    """How closely pms must reproduce the accepted rows (the paper prints two decimals).

    Attributes:
        kinematics: the kinematics the tolerances are for ('paper').
        cg_translation_mm: CG translation, mm.
        cg_rotation_deg: CG rotation, deg.
        deflection_mm: mount deflection, mm.
        force_N: mount reaction, N.
        applies_to: which rows, as the data states it.
    """

    kinematics: str
    cg_translation_mm: float
    cg_rotation_deg: float
    deflection_mm: float
    force_N: float
    applies_to: str

    def tolerance(self, quantity: str) -> float:
        """The tolerance of ``quantity`` (a key of COMPONENTS) in its unit (mm, deg or N)."""
        return float(getattr(self, _quantity(quantity)))


@dataclass(frozen=True)
class Misprint:
    """A printed vector known to be wrong.

    Attributes:
        case: load case.
        variant: variant name.
        mount: the mount whose entry is wrong.
        quantity: 'deflection_mm' or 'force_N'.
        note: what is wrong and why it is known to be wrong.
    """

    case: str
    variant: str
    mount: str
    quantity: str
    note: str


@dataclass(frozen=True)
class PublishedMount:
    """One mount's printed row.

    Attributes:
        name: 'engine', 'transmission', 'torque_strut' (simplified), 'torque_strut/mount1', ...
        deflection_mm: (u, v, w) total deflection in the mount's LCS, mm.
        force_N: (Fx, Fy, Fz) reaction in PCS, N.
    """

    name: str
    deflection_mm: Vec3
    force_N: Vec3


@dataclass(frozen=True)
class PublishedRow:
    """What the paper prints for one load case and one variant.

    Attributes:
        case: load case name (as in models/shangguan2011.toml).
        variant: variant name.
        cg_table: the paper's table number of the CG row.
        mounts_table: the paper's table number of the mount rows.
        cg_translation_mm: (xp, yp, zp), mm.
        cg_rotation_deg: (alpha, beta, gamma), deg.
        mounts: the mount rows in the paper's order.
        misprints: the known misprints in this row.
        note: a remark on the row ('' for none).
    """

    case: str
    variant: str
    cg_table: int
    mounts_table: int
    cg_translation_mm: Vec3
    cg_rotation_deg: Vec3
    mounts: tuple[PublishedMount, ...]
    misprints: tuple[Misprint, ...] = ()
    note: str = ""

    def mount(self, name: str) -> PublishedMount:
        """The printed row of mount ``name`` (KeyError if the table has none)."""
        for m in self.mounts:
            if m.name == name:
                return m
        raise KeyError(name)

    def value(self, quantity: str, mount: str | None = None) -> Vec3:
        """The printed vector of ``quantity``: a CG quantity (mount None; mm or deg) or a mount
        quantity of ``mount`` (mm or N)."""
        if _quantity(quantity) in CG_QUANTITIES:
            return getattr(self, quantity)
        if mount is None:
            raise ValueError(f"{quantity} needs a mount")
        return getattr(self.mount(mount), quantity)

    def misprint(self, quantity: str, mount: str | None = None) -> Misprint | None:
        """The marked misprint of that printed vector, or None."""
        for m in self.misprints:
            if m.quantity == quantity and m.mount == mount:
                return m
        return None


@dataclass(frozen=True)
class Entry:
    """One printed vector (three numbers) of one table, the unit of comparison.

    Attributes:
        table: the paper's table number.
        case: load case.
        variant: variant name.
        mount: mount name, None for the CG.
        quantity: a key of COMPONENTS.
        printed: the three printed numbers (unit: UNITS[quantity]).
        accepted: held to the acceptance tolerance (its variant is accepted, and it is not a
            misprint).
        misprint: the marked misprint, or None.
    """

    table: int
    case: str
    variant: str
    mount: str | None
    quantity: str
    printed: Vec3
    accepted: bool
    misprint: Misprint | None = None

    @property
    def id(self) -> str:
        """'Table18-large_torque-set_III-torque_strut/mount2-force_N' (names every coordinate)."""
        return "-".join([f"Table{self.table}", self.case, self.variant, self.mount or "CG", self.quantity])


@dataclass(frozen=True)
class PaperTables:
    """Every published result table.

    Attributes:
        source: the bibliographic source.
        variants: by name, in the file's order.
        acceptance: the tolerances for the accepted rows.
        rows: one per (load case, variant), in the file's order.
    """

    source: str
    variants: dict[str, Variant]
    acceptance: Acceptance
    rows: tuple[PublishedRow, ...]

    @property
    def cases(self) -> tuple[str, ...]:
        """The load case names, in the paper's order."""
        return tuple(dict.fromkeys(r.case for r in self.rows))

    @property
    def misprints(self) -> tuple[Misprint, ...]:
        """Every marked misprint."""
        return tuple(m for r in self.rows for m in r.misprints)

    def row(self, case: str, variant: str) -> PublishedRow:
        """The printed row of ``case`` and ``variant`` (KeyError if the paper has none)."""
        for r in self.rows:
            if r.case == case and r.variant == variant:
                return r
        raise KeyError((case, variant))

    def table_numbers(self) -> tuple[int, ...]:
        """The paper's result table numbers, ascending (7-10, 12-19)."""
        return tuple(sorted({r.cg_table for r in self.rows} | {r.mounts_table for r in self.rows}))

    def rows_of_table(self, table: int) -> tuple[PublishedRow, ...]:
        """The rows printed in Table ``table`` (as CG or as mount rows)."""
        return tuple(r for r in self.rows if table in (r.cg_table, r.mounts_table))

    def is_cg_table(self, table: int) -> bool:
        """True when Table ``table`` prints CG displacements, False for mount rows."""
        kinds = {r.cg_table == table for r in self.rows_of_table(table)}
        if len(kinds) != 1:
            raise PaperDataError(f"Table {table} holds both CG and mount rows")
        return kinds.pop()

    def entries(self, table: int | None = None) -> tuple[Entry, ...]:
        """Every printed vector (of Table ``table``, or of all tables), table by table."""
        out = []
        for number in self.table_numbers() if table is None else (table,):
            for r in self.rows_of_table(number):
                if r.cg_table == number:
                    keys: list[tuple[str | None, str]] = [(None, q) for q in CG_QUANTITIES]
                else:
                    keys = [(m.name, q) for m in r.mounts for q in MOUNT_QUANTITIES]
                for mount, q in keys:
                    mp = r.misprint(q, mount)
                    out.append(Entry(number, r.case, r.variant, mount, q, r.value(q, mount),
                                     self.variants[r.variant].accepted and mp is None, mp))
        return tuple(out)


def _quantity(name: str) -> str:
    if name not in COMPONENTS:
        raise KeyError(f"unknown quantity '{name}' (one of {', '.join(COMPONENTS)})")
    return name


def _vec3(value: object, where: str) -> Vec3:
    if not (isinstance(value, list) and len(value) == 3 and all(isinstance(v, (int, float)) for v in value)):
        raise PaperDataError(f"{where}: expected three numbers, got {value!r}")
    return (float(value[0]), float(value[1]), float(value[2]))


def _variants(data: dict) -> dict[str, Variant]:
    accepted = {v.strip() for v in data["acceptance"]["applies_to"].split("(")[0].split(",")}
    return {name: Variant(name, v["strut"], v["rotational"], name in accepted, v.get("note", ""))
            for name, v in data["variants"].items()}


def _row(case: str, variant: str, raw: dict) -> PublishedRow:
    where = f"results.{case}.{variant}"
    mounts = tuple(PublishedMount(name, _vec3(m["deflection_mm"], f"{where}.{name}.deflection_mm"),
                                  _vec3(m["force_N"], f"{where}.{name}.force_N"))
                   for name, m in raw["mounts"].items())
    misprints = []
    for mp in raw.get("known_misprints", []):
        if mp["mount"] not in raw["mounts"] or mp["field"] not in MOUNT_QUANTITIES:
            raise PaperDataError(f"{where}.known_misprints: no entry {mp['mount']}.{mp['field']}")
        misprints.append(Misprint(case, variant, mp["mount"], mp["field"], mp["note"]))
    return PublishedRow(case, variant, int(raw["tables"]["cg"]), int(raw["tables"]["mounts"]),
                        _vec3(raw["cg"]["translation_mm"], f"{where}.cg.translation_mm"),
                        _vec3(raw["cg"]["rotation_deg"], f"{where}.cg.rotation_deg"),
                        mounts, tuple(misprints), raw.get("note", ""))


def parse(data: dict) -> PaperTables:
    """The tables from the decoded JSON ``data`` (layout: see the file's ``layout`` key)."""
    variants = _variants(data)
    a = data["acceptance"]
    acceptance = Acceptance(a["kinematics"], float(a["cg_translation_mm"]), float(a["cg_rotation_deg"]),
                            float(a["deflection_mm"]), float(a["force_N"]), a["applies_to"])
    rows = []
    for case, by_variant in data["results"].items():
        for variant, raw in by_variant.items():
            if variant not in variants:
                raise PaperDataError(f"results.{case}.{variant}: unknown variant")
            rows.append(_row(case, variant, raw))
    return PaperTables(data["source"], variants, acceptance, tuple(rows))


def data_path() -> Path:
    """The installed tables file, ``pms/data/paper_tables.json``."""
    return Path(str(resources.files("pms").joinpath("data", "paper_tables.json")))


@lru_cache(maxsize=1)
def _load_default() -> PaperTables:
    return parse(json.loads(data_path().read_text(encoding="utf-8")))


def load(path: Path | None = None) -> PaperTables:
    """The published tables, from ``path`` (None: the copy shipped in the package, read once).

    Units: mm, deg, N as described in the module docstring."""
    if path is None:
        return _load_default()
    return parse(json.loads(Path(path).read_text(encoding="utf-8")))
