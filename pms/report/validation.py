"""The validation report: the paper's tables, the analytic solver and MuJoCo side by side.

Every published result table of the paper (Tables 7-10 and 12-19, from ``pms.report.paper``) is
shown beside pms in paper and exact kinematics with the deviation of each entry, the largest
deviation per table, the marked misprint explained and the simplified rows' imbalance.  Rows
whose numbers are not determined (exact kinematics with no rotational stiffness at a strut)
carry the word ``ILL_POSED`` in the row, so that a reader, and the report's test, know.

``pms validate [--out validation/]`` solves every model in ``models/`` in every strut model
and rotational set, by the paper kinematics, the exact kinematics, MuJoCo settled and MuJoCo
Newton, and writes ``report.md`` with its figures.  The report holds no timings (those are
in ``benchmarks/``), so the same code and models give the same report.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from collections.abc import Callable, Sequence

import numpy as np

from pms.report import paper, modes as report_modes, vibration as report_vibration
from pms.report import dynamic_mounts as report_dynamic
from pms.report import subframe as report_subframe
from pms import plots
from pms.report.paper import CG_QUANTITIES, COMPONENTS, MOUNT_QUANTITIES, UNITS, Entry, PaperTables
from pms_analytic.model import tolerances as tol
from pms_analytic.statics.analysis import analyse
from pms.checks.statics import CrossCheck, crosscheck
from pms.files import atomic_write
from pms.report.markdown import f2, f3, sci, table
from pms_analytic.model.model import Model, connections
from pms_analytic.model.options import RotationalSet, StrutModel
from pms_analytic.model.reader import read_model
from pms_analytic.model.results import CaseResult
from pms_analytic.model.units import DEG, MM

PAPER_MODEL = paper.MODEL
CONFIGS_STRUT: tuple[tuple[StrutModel, RotationalSet], ...] = (("generic", "all"), ("generic", "strut-mount1"), ("generic", "none"), ("simplified", "none"))
CONFIGS_PLAIN: tuple[tuple[StrutModel, RotationalSet], ...] = (("generic", "all"), ("simplified", "none"))
SET_NAMES = {"all": "set I (all)", "strut-mount1": "set II (strut mount 1)", "none": "set III (none)"}


@dataclass
class ModelRun:
    """Every configuration of one model, cross-checked.

    Attributes:
        stem: file name without .toml.
        path: the model file.
        model: the model.
        header: the comment block at the top of the file (its documentation).
        checks: (strut, rotational) -> the cross-check (with the exact and paper results).
    """

    stem: str
    path: Path
    model: Model
    header: str
    checks: dict[tuple[str, str], CrossCheck]


def config_label(strut: str, rotational: str) -> str:
    """'generic, set I (all)' or 'simplified'."""
    return "simplified" if strut == "simplified" else f"generic, {SET_NAMES[rotational]}"


def _header(path: Path) -> str:
    lines = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        lines.append(line[1:].strip())
    return " ".join(lines)


def run_model(path: Path) -> ModelRun:
    """Solve and cross-check one model file in every configuration it has."""
    model = read_model(path)
    configs = CONFIGS_STRUT if model.struts else CONFIGS_PLAIN
    checks: dict[tuple[str, str], CrossCheck] = {cfg: crosscheck(model, strut=cfg[0], rotational=cfg[1])
                                                 for cfg in configs}
    return ModelRun(path.stem, path, model, _header(path), checks)


def run_models(models_dir: Path) -> list[ModelRun]:
    """Every model in ``models_dir``, the paper's first, then by name."""
    paths = sorted(Path(models_dir).glob("*.toml"), key=lambda p: (p.stem != PAPER_MODEL, p.stem))
    return [run_model(p) for p in paths]


# -- formatting ---------------------------------------------------------------------------

# -- the paper's published tables (Tables 7-10, 12-19) ------------------------------------

#: the label of a row whose numbers are not determined (exact kinematics, no rotational
#: stiffness at a strut: the equilibrium is not unique); tests skip the numbers of such rows
ILL_POSED = "ill-posed"
ILL_POSED_ROW = f" ({ILL_POSED}: not unique)"


@dataclass(frozen=True)
class Compared:
    """One printed vector of the paper beside pms.

    Attributes:
        entry: the printed vector (its table, case, variant, mount, quantity and unit).
        paper: pms in paper kinematics (mm, deg or N as the entry).
        exact: pms in exact kinematics (same unit).
        exact_ill_posed: the exact answer is one of many equilibria (not determined).
    """

    entry: Entry
    paper: np.ndarray
    exact: np.ndarray
    exact_ill_posed: bool

    @property
    def dev_paper(self) -> np.ndarray:
        """pms paper kinematics minus printed (unit of the entry)."""
        return self.paper - np.array(self.entry.printed)

    @property
    def dev_exact(self) -> np.ndarray:
        """pms exact kinematics minus printed (unit of the entry)."""
        return self.exact - np.array(self.entry.printed)


def _vector(case: CaseResult, quantity: str, mount: str | None) -> np.ndarray:
    """pms's vector of ``quantity`` (mm, deg or N) for the CG (mount None) or a mount."""
    return np.array(getattr(case if mount is None else case.mount(mount), quantity), dtype=float)


def compare_published(run: ModelRun, tables: PaperTables) -> list[Compared]:
    """Every printed vector of ``tables`` beside the paper and exact answers of ``run`` (the
    paper's model), reusing the run's solves: one per (strut, rotational)."""
    out = []
    for e in tables.entries():
        v = tables.variants[e.variant]
        cc = run.checks[(v.strut, v.rotational)]
        ill = {c.name: c.ill_posed for c in cc.cases}[e.case]
        out.append(Compared(e, _vector(cc.paper_result.case(e.case), e.quantity, e.mount),
                            _vector(cc.exact_result.case(e.case), e.quantity, e.mount), ill))
    return out


def _fmt(quantity: str, v: float) -> str:
    """mm and deg to 3 decimals, N to 2."""
    return f2(v) if quantity == "force_N" else f3(v)


def _cells(quantities: Sequence[str], values: dict[str, np.ndarray], fmt: Callable[[float], str] | None = None,
           mark: frozenset[str] | set[str] = frozenset()) -> list[str]:
    """The six cells of two quantities; a quantity in ``mark`` gets '(misprint)'."""
    cells = []
    for q in quantities:
        for v in values[q]:
            text = fmt(v) if fmt else _fmt(q, v)
            cells.append(f"{text} (misprint)" if q in mark else text)
    return cells


def _worst(items: Sequence[Compared], quantity: str, which: str) -> tuple[float, Compared | None, int]:
    """Largest |deviation| of ``quantity`` among ``items`` ('paper' or 'exact'), the entry
    and component index where it is (0.0, None, 0 when there is none).  Near ties (a strut's
    two mounts carry the same force) go to the first in table order, so that round-off
    cannot change which one is named."""
    devs = [(c, np.abs(c.dev_paper if which == "paper" else c.dev_exact)) for c in items if c.entry.quantity == quantity]
    if not devs:
        return 0.0, None, 0
    top = max(float(d.max()) for _, d in devs)
    c, d = next((c, d) for c, d in devs if d.max() >= top - tol.WORST_TIE)
    return top, c, int(np.flatnonzero(d >= top - tol.WORST_TIE)[0])


def _where(c: Compared | None, k: int, tables: PaperTables) -> str:
    if c is None:
        return "-"
    e = c.entry
    return " ".join([e.case, tables.variants[e.variant].label, e.mount or "CG", COMPONENTS[e.quantity][k]])


#: the acceptance tolerance of each printed quantity (mm, deg, mm, N)
REQUIRED = {"cg_translation_mm": tol.PAPER_CG_MM, "cg_rotation_deg": tol.PAPER_CG_DEG,
            "deflection_mm": tol.PAPER_DEFLECTION_MM, "force_N": tol.PAPER_FORCE_N}


def _required(quantity: str) -> float:
    return REQUIRED[quantity]


def _groups(items: Sequence[Compared]) -> dict[str, list[Compared]]:
    """The entries of one table: held to tolerance, marked misprints, simplified."""
    return {"accepted": [c for c in items if c.entry.accepted],
            "misprint": [c for c in items if c.entry.misprint is not None],
            "simplified": [c for c in items if c.entry.variant == "simplified"]}


def _table_quantities(items: Sequence[Compared]) -> tuple[str, str]:
    return CG_QUANTITIES if items[0].entry.mount is None else MOUNT_QUANTITIES


def _summary_line(number: int, items: Sequence[Compared], tables: PaperTables) -> list[str]:
    """The largest deviations of one table, in words (no ill-posed number in it)."""
    qs = _table_quantities(items)
    g = _groups(items)
    parts = []
    for q in qs:
        d, c, k = _worst(g["accepted"], q, "paper")
        ok = "within" if d <= _required(q) else "**NOT within**"
        parts.append(f"{_fmt(q, d)} {UNITS[q]} ({_where(c, k, tables)}; required {_required(q):g} {UNITS[q]}: {ok})")
    text = [f"Largest deviation in Table {number}, paper kinematics, entries held to the tolerance: " + " and ".join(parts) + "."]
    if g["misprint"]:
        text.append("The marked misprint, excluded from that: " + " and ".join(
            f"{_fmt(q, _worst(g['misprint'], q, 'paper')[0])} {UNITS[q]}" for q in qs if any(c.entry.quantity == q for c in g["misprint"])) + ".")
    if g["simplified"]:
        text.append("Simplified rows (not reproducible, see the simplified model below): " + " and ".join(
            f"{_fmt(q, _worst(g['simplified'], q, 'paper')[0])} {UNITS[q]}" for q in qs) + ".")
    exact = [c for c in g["accepted"] if not c.exact_ill_posed]
    skipped = len(exact) < len(g["accepted"])
    text.append("Exact kinematics, the same entries" + (" less the ill-posed set III rows (not determined)" if skipped else "")
                + ": " + " and ".join(f"{_fmt(q, _worst(exact, q, 'exact')[0])} {UNITS[q]}" for q in qs)
                + " (the kinematics, not an error).")
    return [" ".join(text), ""]


def _values(by_quantity: dict[str, Compared]) -> dict[str, dict[str, np.ndarray]]:
    """'printed', 'paper', 'dev_paper', 'exact', 'dev_exact' -> quantity -> the vector."""
    out = {"printed": {q: np.array(c.entry.printed) for q, c in by_quantity.items()}}
    for name in ("paper", "dev_paper", "exact", "dev_exact"):
        out[name] = {q: getattr(c, name) for q, c in by_quantity.items()}
    return out


def _cg_rows(items: Sequence[Compared], tables: PaperTables) -> list[list[str]]:
    rows = []
    for key in dict.fromkeys((c.entry.case, c.entry.variant) for c in items):
        cs = {c.entry.quantity: c for c in items if (c.entry.case, c.entry.variant) == key}
        ill = ILL_POSED_ROW if cs["cg_translation_mm"].exact_ill_posed else ""
        label = tables.variants[key[1]].label
        get = _values(cs)
        rows.append([key[0], label, "published", *_cells(CG_QUANTITIES, get["printed"], f2)])
        rows.append(["", "", "pms, paper kinematics", *_cells(CG_QUANTITIES, get["paper"])])
        rows.append(["", "", "deviation, paper kinematics", *_cells(CG_QUANTITIES, get["dev_paper"])])
        rows.append(["", "", "pms, exact kinematics" + ill, *_cells(CG_QUANTITIES, get["exact"])])
        rows.append(["", "", "deviation, exact kinematics" + ill, *_cells(CG_QUANTITIES, get["dev_exact"])])
    return rows


def _mount_rows(items: Sequence[Compared], tables: PaperTables) -> list[list[str]]:
    rows = []
    keys = dict.fromkeys((c.entry.case, c.entry.variant, c.entry.mount) for c in items)
    for case, variant, mount in keys:
        cs = {c.entry.quantity: c for c in items if (c.entry.case, c.entry.variant, c.entry.mount) == (case, variant, mount)}
        ill = ILL_POSED_ROW if cs["force_N"].exact_ill_posed else ""
        mark = {q for q, c in cs.items() if c.entry.misprint is not None}
        get = _values(cs)
        first = (case, variant, mount) == next(k for k in keys if k[:2] == (case, variant))
        rows.append([tables.variants[variant].label if first else "", mount or "", "published",
                     *_cells(MOUNT_QUANTITIES, get["printed"], f2, mark)])
        rows.append(["", "", "pms, paper kinematics", *_cells(MOUNT_QUANTITIES, get["paper"])])
        rows.append(["", "", "deviation, paper kinematics", *_cells(MOUNT_QUANTITIES, get["dev_paper"], mark=mark)])
        rows.append(["", "", "pms, exact kinematics" + ill, *_cells(MOUNT_QUANTITIES, get["exact"])])
        rows.append(["", "", "deviation, exact kinematics" + ill, *_cells(MOUNT_QUANTITIES, get["dev_exact"])])
    return rows


def _table_title(number: int, items: Sequence[Compared], tables: PaperTables) -> str:
    cases = ", ".join(dict.fromkeys(c.entry.case for c in items))
    variants = ", ".join(tables.variants[v].label for v in dict.fromkeys(c.entry.variant for c in items))
    what = ("CG displacement from the static equilibrium" if items[0].entry.mount is None
            else "mount deflections (LCS, total) and reactions (PCS)")
    return f"#### Table {number}: {what}, {cases} ({variants})"


def _headers(quantities: Sequence[str]) -> list[str]:
    return [f"{n} ({UNITS[q]})" for q in quantities for n in COMPONENTS[q]]


def _published_table(number: int, items: Sequence[Compared], tables: PaperTables) -> list[str]:
    lines = [_table_title(number, items, tables), ""]
    if items[0].entry.mount is None:
        lines += table(["case", "variant", "", *_headers(CG_QUANTITIES)], _cg_rows(items, tables))
    else:
        lines += table(["variant", "mount", "", *_headers(MOUNT_QUANTITIES)], _mount_rows(items, tables))
    lines += _summary_line(number, items, tables)
    notes = dict.fromkeys(r.note for r in tables.rows_of_table(number) if r.note)
    for n in notes:
        lines += [f"Note on the printed rows: {n}.", ""]
    for c in items:
        if c.entry.misprint is not None:
            lines += _misprint_text(c, items, tables)
    return lines


def _misprint_text(c: Compared, items: Sequence[Compared], tables: PaperTables) -> list[str]:
    """What is printed, what pms gets, and why the printed vector is a misprint."""
    e, m = c.entry, c.entry.misprint
    assert m is not None and e.mount is not None  # called for the misprinted entries, all of a mount
    unit = UNITS[e.quantity]
    row = tables.row(e.case, e.variant)
    neighbours = [x for x in items if (x.entry.case, x.entry.variant) == (e.case, e.variant) and x is not c]
    worst_nb = max(float(np.abs(x.dev_paper).max() / _required(x.entry.quantity)) for x in neighbours)
    vec = lambda v: "(" + ", ".join(f2(x) for x in v) + ")"  # noqa: E731
    text = [f"**Misprint in Table {e.table}** ({e.case}, {tables.variants[e.variant].label}, {e.mount}, {e.quantity}). "
            f"Printed: {vec(e.printed)} {unit}. pms (paper kinematics): {vec(c.paper)} {unit}, "
            f"{f2(np.abs(c.dev_paper).max())} {unit} off ({f2(np.abs(c.dev_paper).max() / _required(e.quantity))} times the "
            f"tolerance), while every other entry of the same row agrees (the worst neighbour at "
            f"{f2(worst_nb)} times its tolerance)."]
    if e.mount.endswith("/mount2"):
        partner = e.mount.replace("/mount2", "/mount1")
        printed_partner = row.value(e.quantity, partner)
        gap = np.subtract(e.printed, printed_partner)
        copies = [f"{r.case}, {tables.variants[r.variant].label} (Table {r.mounts_table})" for r in tables.rows
                  if r is not row and any(x.name == e.mount for x in r.mounts) and r.value(e.quantity, e.mount) == e.printed]
        text.append(f"From the printed numbers alone: the strut is massless, so its mounts carry the same force, "
                    f"and every other generic row of the paper prints them equal to the last digit; here mount 2 "
                    f"differs from the printed mount 1 {vec(printed_partner)} by {vec(gap)} {unit}"
                    + (f", and it is digit for digit the row of {'; '.join(copies)}" if copies else "") + ". "
                    f"pms's mount 2 force equals its mount 1 force and lies "
                    f"{f2(np.abs(c.paper - np.array(printed_partner)).max())} {unit} from the printed mount 1.")
    text.append(f"(Data note: {m.note}.) This entry is shown, marked, and not held to the tolerance.")
    return [" ".join(text), ""]


def _variants_table(tables: PaperTables) -> list[str]:
    rows = [[v.label, v.strut, v.rotational, "yes" if v.accepted else "no (report only)"] for v in tables.variants.values()]
    return table(["variant", "strut", "rotational stiffness", "held to the tolerance"], rows)


def published_within(items: Sequence[Compared]) -> bool:
    """Every entry of one published table held to the tolerance (paper kinematics, the
    misprint and the simplified rows excluded) is within it."""
    g = _groups(items)
    return all(_worst(g["accepted"], q, "paper")[0] <= _required(q) for q in _table_quantities(items))


def _published_summary(compared: Sequence[Compared], tables: PaperTables) -> list[str]:
    """One row per published table: the largest deviations (paper kinematics, held entries;
    simplified; exact kinematics without the ill-posed rows)."""
    rows = []
    for number in tables.table_numbers():
        items = [c for c in compared if c.entry.table == number]
        g = _groups(items)
        qs = _table_quantities(items)
        paper = [_worst(g["accepted"], q, "paper")[0] for q in qs]
        within = published_within(items)
        exact = [_worst([c for c in g["accepted"] if not c.exact_ill_posed], q, "exact")[0] for q in qs]
        simp = [_worst(g["simplified"], q, "paper")[0] for q in qs] if g["simplified"] else None
        rows.append([str(number), ", ".join(dict.fromkeys(c.entry.case for c in items)),
                     ", ".join(tables.variants[v].label for v in dict.fromkeys(c.entry.variant for c in items)),
                     " / ".join(f"{_fmt(q, d)} {UNITS[q]}" for q, d in zip(qs, paper)),
                     " / ".join(f"{_required(q):g} {UNITS[q]}" for q in qs), "yes" if within else "**NO**",
                     str(len(g["misprint"])),
                     " / ".join(f"{_fmt(q, d)} {UNITS[q]}" for q, d in zip(qs, simp)) if simp else "-",
                     " / ".join(f"{_fmt(q, d)} {UNITS[q]}" for q, d in zip(qs, exact))])
    return table(["Table", "cases", "variants", "largest deviation, paper kinematics", "required", "within",
                  "misprints (excluded)", "simplified rows, paper kinematics", "exact kinematics"], rows)


def _simplified_section(run: ModelRun, tables: PaperTables) -> list[str]:
    """Why the printed simplified rows cannot be reproduced: their moments do not balance."""
    cc = run.checks[(tables.variants["simplified"].strut, tables.variants["simplified"].rotational)]
    model = run.model
    cg = model.powertrain.cg
    pos = {m.name: m.position for m in model.mounts}
    pos.update({s.name: s.simplified.position for s in model.struts if s.simplified is not None})
    rows = []
    for case in tables.cases:
        row = tables.row(case, "simplified")
        load = np.array(model.case(case).moment, dtype=float)
        printed = sum(np.cross(pos[m.name] - cg, m.force_N) for m in row.mounts) + load
        ours = sum(np.cross(pos[m.name] - cg, m.force_N) for m in cc.paper_result.case(case).mounts) + load
        rows.append([case, *map(f2, printed), sci(np.abs(ours).max())])
    return ["#### The simplified (conventional) strut model", "",
            "The paper's simplified rows (in Tables 7-10 and 12-16 above, with their deviation) cannot be reproduced "
            "by any self-consistent model. Taking the printed reactions at their Table 2 positions (the simplified "
            "model keeps the arms fixed), their moments about the CG plus the load moment should sum to zero; about "
            "Yp they leave about -22.47 N m in every case, while the force sums balance. This solver's simplified "
            "answer balances; its incremental part follows the model, but the dead-weight deflections built into "
            "the printed rows are not a rigid-body displacement field. The rows are shown with their deviation; "
            "nothing is tuned to hide it.", ""] + \
        table(["case", "printed: sum Mx (N m)", "sum My (N m)", "sum Mz (N m)", "pms: largest |sum| (N m)"], rows)


def _published_section(run: ModelRun) -> list[str]:
    """Every published table (7-10, 12-19) beside pms, then the simplified model's story."""
    tables = paper.load()
    compared = compare_published(run, tables)
    lines = ["Every result table of the paper (the example system: `docs/example-shangguan2011.md`), as printed, "
             "beside this package in the paper kinematics (the small-angle reading that reproduces the paper) and "
             "the exact kinematics. Each printed vector is followed by pms's value and the deviation (pms minus "
             "printed). Each variant of the paper is solved with these options (each distinct set once):", ""]
    lines += _variants_table(tables)
    lines += [f"Held to the tolerance: every generic entry in paper kinematics, to {tol.PAPER_CG_MM:g} mm and "
              f"{tol.PAPER_CG_DEG:g} deg (CG), {tol.PAPER_DEFLECTION_MM:g} mm (deflections), {tol.PAPER_FORCE_N:g} N "
              "(forces), except the marked misprint, which is shown and explained below its table. The simplified rows "
              "are reported, not held (see the end of this section). The exact kinematics differ from the paper's "
              "small-angle answer by tenths of a millimetre at these loads: that is the kinematics, not an error (see "
              "the findings). In set III (no rotational stiffness) the exact equilibrium is not unique, so its exact "
              "rows are labelled ill-posed and left out of the largest deviations.", "",
              "Largest deviation per table:", ""]
    lines += _published_summary(compared, tables)
    for number in tables.table_numbers():
        lines += _published_table(number, [c for c in compared if c.entry.table == number], tables)
    lines += _simplified_section(run, tables)
    return lines


# -- findings on the paper's example --------------------------------------------------------

def _first_order_finding(run: ModelRun) -> list[str]:
    """Paper vs exact at vanishing load, with and without the dead weight."""
    def rel(model, scale):
        small = replace(model, load_cases=tuple(replace(c, force=c.force * scale, moment=c.moment * scale)
                                                for c in model.load_cases))
        p, e = analyse(small), analyse(small, kinematics="exact")
        return [np.abs(np.subtract(a.cg_translation_mm, b.cg_translation_mm)).max() / np.abs(a.cg_translation_mm).max()
                for a, b in zip(p.cases, e.cases)]

    model = run.model
    weightless = replace(model, gravity=1e-9)
    rows = []
    for scale in (1e-2, 1e-3, 1e-4):
        with_w, without = rel(model, scale), rel(weightless, scale)
        rows.append([f"{scale:g}", sci(max(with_w)), sci(min(with_w)), sci(max(without)), sci(min(without))])
    return ["#### Paper kinematics vs exact kinematics", "",
            "With every load scaled down by a factor s, the relative difference between the paper and the exact "
            "CG displacement (largest |difference| / largest displacement, over the six cases) does not vanish "
            "with s when the dead weight is on; it does, linearly, when gravity is switched off. The paper "
            "kinematics keep the static reaction at its Table 2 arm (R x F0), so they miss the geometric "
            "stiffness of the dead-weight preload: the two kinematics agree only to zeroth order in the presence "
            "of a preload, and differ at first order by a constant fraction of the displacement (0.03-4 % here). "
            "At the paper's full loads the difference is a few tenths of a millimetre (figure below).", ""] + \
        table(["load scale s", "with weight: max", "with weight: min", "no weight: max", "no weight: min"], rows)


def _set_iii_section(run: ModelRun) -> list[str]:
    cc = run.checks[("generic", "none")]
    rows = []
    for c in cc.cases:
        n = c.newton_vs_exact
        rows.append([c.name, ILL_POSED if c.ill_posed else "well-posed", "yes" if c.exact_converged else "NO",
                     "yes" if c.newton.converged else "NO", sci(n.cg_translation_mm), f3(n.mount_rotation_deg)])
    return ["#### Set III (no rotational stiffness)", "",
            "With no rotational stiffness at the strut's mounts, the strut can spin about P1P2: a mechanism that "
            "carries no load. In the paper kinematics the equations stay consistent; this solver takes a "
            "minimum-norm step for that mode and warns on every result. In exact kinematics mount 1's frame "
            "turns with the strut, the roll is held only by second-order effects and the equilibrium is not "
            "unique: the cross-check marks these cases ill-posed and does not require agreement, and their numbers are not determined (a rerun with another solver or BLAS lands elsewhere). The table shows "
            "how far MuJoCo's Newton answer lies from the analytic one (CG translation, and the largest mount "
            "rotation, which carries the strut roll):", ""] + \
        table(["case", "exact kinematics", "exact converged", "MuJoCo Newton converged", "CG difference (mm)",
               "mount rotation difference (deg)"], rows) + \
        ["The powertrain lands in nearly the same place; the strut's roll does not: each solver picks one of "
         "many equilibria.", ""]


# -- measured curves and the static step on them -------------------------------------------

def has_measured_curves(model: Model) -> bool:
    """True when some mount direction of ``model`` comes from measured points."""
    mounts = [*model.mounts, *(m for s in model.struts for m in (s.mount1, s.mount2))]
    return any(cv.measured for m in mounts for cv in (*m.translational, *m.rotational))


def _law_name(curve) -> str:
    return "monotone cubic (pchip)" if curve.kind == "pchip" else "straight lines"


def _measured_section(run: ModelRun) -> list[str]:
    """The measured curves, the static step on them (beside what k3 alone would give) and
    MuJoCo's own static step on the same curves (generic strut model, set I)."""
    from pms_analytic.statics.assembly import assemble, stiffness_matrix
    from pms_mujoco.system import build_system

    cc = run.checks[("generic", "all")]
    st = cc.paper_result.static
    conns = connections(run.model, "generic", "all")
    asm = assemble(run.model, "generic", "all")
    w = np.zeros(asm.n)
    w[:3] = asm.weight
    q_k3 = np.linalg.lstsq(stiffness_matrix(asm, asm.springs.origin_slopes), w, rcond=1e-9)[0]
    e_k3 = (asm.B @ q_k3).reshape(2, len(conns), 3)
    rows = []
    for i, conn in enumerate(conns):
        m = st.mount(conn.name)
        for k, curve in enumerate((*conn.mount.translational, *conn.mount.rotational)):
            if not curve.measured:
                continue
            rot = k >= 3
            unit, to = ("deg", DEG) if rot else ("mm", MM)
            x = (m.rotation_deg if rot else m.deflection_mm)[k % 3]
            lo, hi = curve.data_range
            rows.append([conn.name, f"{'rotational' if rot else 'translational'} {'uvw'[k % 3]}", _law_name(curve),
                         str(len(curve.measured)), f"{f2(lo / to)} to {f2(hi / to)} {unit}",
                         f2(curve.origin_slope * to), f3(x), f2(curve.force(x * to)), f2(curve.tangent(x * to) * to),
                         f"s{(m.range_rotational if rot else m.range_translational)[k % 3]}",
                         f3(e_k3[1 if rot else 0, i, k % 3] / to)])
    system = build_system(run.model, strut="generic", rotational="all")
    mj = np.array([c.preload for c in system.connections])
    ours = np.array([[*(np.array(m.deflection_mm) * MM), *(np.array(m.rotation_deg) * DEG)] for m in st.mounts])
    d_mm = float(np.abs(mj[:, :3] - ours[:, :3]).max() / MM)
    d_deg = float(np.abs(mj[:, 3:] - ours[:, 3:]).max() / DEG)
    lines = ["The curves marked below come from measured points (the model file names the files and how each is "
             "read; the curves figure shows the points as read, grey, under the law used, black). The static step "
             "carries the weight on the curves themselves (docs/method.md section 7.1): from the solution with "
             f"every spring at its slope at zero (k3), Newton took {st.iterations} iterations to a residual of "
             f"{sci(st.max_residual)} N or N m ({'converged' if st.converged else '**NOT CONVERGED**'}). "
             "k3 alone would put the static deflections where the last column says: on a measured curve there "
             "is no linear range to speak of.", ""]
    lines += table(["mount", "direction", "law", "points read", "data", "slope at 0", "static deflection",
                    "static force", "tangent at static", "segment", "k3 alone"], rows)
    lines += ["Units: deflections mm (rotational: deg), forces N (N m), slopes N/mm (N m/deg). "
              "Static deflections of every mount (LCS) and static reactions (PCS), the same for both kinematics:", ""]
    lines += table(["mount", "u (mm)", "v (mm)", "w (mm)", "Fx (N)", "Fy (N)", "Fz (N)", "ranges u v w"],
                   [[m.name, *map(f3, m.deflection_mm), *map(f2, m.force_N),
                     " ".join(("s" if kind == "segment" else "") + str(v)
                              for v, kind in zip(m.range_translational, m.index_kind[:3]))] for m in st.mounts])
    lines += [f"MuJoCo computes the same static step on its side, from its own site Jacobians, with its own Newton "
              f"on the same curves: its static deflections differ from these by at most {sci(d_mm)} mm and "
              f"{sci(d_deg)} deg (required of the cross-check: {tol.CROSSCHECK_MM:g} mm, {tol.CROSSCHECK_DEG:g} deg). "
              "The cross-check of every load case follows below.", ""]
    return lines


# -- every case, configuration and method -------------------------------------------------

def _cg_tables(run: ModelRun) -> list[str]:
    lines = []
    for (strut, rot), cc in run.checks.items():
        lines += [f"#### {config_label(strut, rot)}", ""]
        rows = []
        for c in cc.cases:
            p, e = cc.paper_result.case(c.name), cc.exact_result.case(c.name)
            note = f" ({ILL_POSED})" if c.ill_posed else ""
            for label, t, r, ok in (("paper", p.cg_translation_mm, p.cg_rotation_deg, p.converged),
                                    ("exact" + note, e.cg_translation_mm, e.cg_rotation_deg, e.converged),
                                    ("MuJoCo settled" + note, *c.settle_cg, c.settle.converged),
                                    ("MuJoCo Newton" + note, *c.newton_cg, c.newton.converged)):
                rows.append([c.name if label == "paper" else "", label, *map(f3, (*t, *r)), "yes" if ok else "NO"])
        lines += table(["case", "method", "xp (mm)", "yp (mm)", "zp (mm)", "alpha (deg)", "beta (deg)",
                        "gamma (deg)", "converged"], rows)
    return lines


def _mount_tables(run: ModelRun) -> list[str]:
    cc = run.checks[("generic", "all")]
    lines = ["Mount deflections (LCS, total) and reactions (PCS), generic strut model "
             "(simplified for a model without a strut is the same layout without rotational stiffness), "
             "rotational set I, paper and exact kinematics:", ""]
    for c in cc.cases:
        p, e = cc.paper_result.case(c.name), cc.exact_result.case(c.name)
        rows = []
        for mp, me in zip(p.mounts, e.mounts):
            rows.append([mp.name, "paper", *map(f3, mp.deflection_mm), *map(f2, mp.force_N),
                         " ".join(map(str, mp.range_translational))])
            rows.append(["", "exact", *map(f3, me.deflection_mm), *map(f2, me.force_N),
                         " ".join(map(str, me.range_translational))])
        desc = run.model.case(c.name).description
        lines += [f"#### {c.name}" + (f" ({desc})" if desc else ""), ""]
        lines += table(["mount", "kinematics", "u (mm)", "v (mm)", "w (mm)", "Fx (N)", "Fy (N)", "Fz (N)",
                        "ranges u v w"], rows)
    return lines


def _crosscheck_table(run: ModelRun) -> list[str]:
    rows = []
    for cfg, cc in run.checks.items():
        for c in cc.cases:
            s, n = c.settle_vs_exact, c.newton_vs_exact
            verdict = f"{ILL_POSED} (not required)" if c.agree is None else ("agree" if c.agree else "**DISAGREE**")
            rows.append([config_label(*cfg), c.name,
                         sci(max(s.cg_translation_mm, s.mount_deflection_mm)), sci(max(s.cg_rotation_deg, s.mount_rotation_deg)),
                         sci(s.force_N), sci(max(n.cg_translation_mm, n.mount_deflection_mm)),
                         sci(max(n.cg_rotation_deg, n.mount_rotation_deg)), sci(n.force_N),
                         sci(c.inverse_residual_at_exact), "yes" if c.extrapolated else "no", verdict])
    return [f"Largest |difference| from the analytic exact answer (required: {tol.CROSSCHECK_MM:g} mm, "
            f"{tol.CROSSCHECK_DEG:g} deg, {tol.CROSSCHECK_N:g} N; MuJoCo's inverse-dynamics residual at the "
            f"analytic answer: {tol.INVERSE_RESIDUAL:g} N or N m). \"MuJoCo beyond data\": some deflection of "
            "MuJoCo's own answer lies past its curve's data (past the outer tuning points of a five-range curve, past "
            "the first or last measured point), where the curve is an extrapolation:", ""] + \
        table(["configuration", "case", "settled: mm", "deg", "N", "Newton: mm", "deg", "N", "inverse residual",
               "MuJoCo beyond data", "verdict"], rows)


# -- figures ------------------------------------------------------------------------------

def figures(run: ModelRun) -> dict[str, bytes]:
    """The PNG figures of one model, by file name."""
    cc = run.checks[("generic", "all")]
    names = [c.name for c in cc.cases]
    label = run.model.name
    values = {
        "paper kinematics": [[*cc.paper_result.case(n).cg_translation_mm, *cc.paper_result.case(n).cg_rotation_deg] for n in names],
        "exact kinematics": [[*cc.exact_result.case(n).cg_translation_mm, *cc.exact_result.case(n).cg_rotation_deg] for n in names],
        "MuJoCo (settled)": [[*c.settle_cg[0], *c.settle_cg[1]] for c in cc.cases],
    }
    arrays = {k: np.array(v, dtype=float).reshape(len(names), 6) for k, v in values.items()}  # also for no case
    out = {f"{run.stem}_cg.png": plots.cg_bars(names, arrays, f"CG displacement from the static equilibrium by method: {label}")}
    conns = connections(run.model, "generic", "all")

    def si(m):
        return [*(np.array(m.deflection_mm) * MM), *(np.array(m.rotation_deg) * DEG)]

    static = np.array([si(m) for m in cc.paper_result.static.mounts])
    points = {n: np.array([si(m) for m in cc.paper_result.case(n).mounts]) for n in names}
    out[f"{run.stem}_curves.png"] = plots.mount_curves(
        conns, static, points, f"Mount curves with the static point and each case's operating point "
                               f"(paper kinematics, generic, set I): {label}")
    diffs = {}
    for cfg, check in run.checks.items():
        if cfg[1] == "none" and cfg[0] == "generic":
            continue  # ill-posed in exact kinematics
        diffs[config_label(*cfg)] = np.array([[c.paper_vs_exact.mount_deflection_mm, c.paper_vs_exact.cg_rotation_deg]
                                              for c in check.cases], dtype=float).reshape(len(check.cases), 2)
    out[f"{run.stem}_paper_vs_exact.png"] = plots.paper_vs_exact(names, diffs, f"Paper kinematics minus exact kinematics: {label}")
    devs = {}
    for cfg, check in run.checks.items():
        if cfg == ("generic", "none"):
            continue
        for which in ("settle", "newton"):
            d = [getattr(c, f"{which}_vs_exact") for c in check.cases]
            devs[f"{config_label(*cfg)}: MuJoCo {'settled' if which == 'settle' else 'Newton'}"] = np.array(
                [[max(x.cg_translation_mm, x.mount_deflection_mm), max(x.cg_rotation_deg, x.mount_rotation_deg), x.force_N]
                 for x in d], dtype=float).reshape(len(d), 3)
    out[f"{run.stem}_crosscheck.png"] = plots.crosscheck_deviations(names, devs, f"MuJoCo vs the analytic exact answer: {label}")
    out.update(report_modes.figures(run))
    out.update(report_vibration.figures(run))
    out.update(report_dynamic.figures(run))
    out.update(report_subframe.figures(run))
    return out


FIGURE_TEXT = {
    "cg": "CG displacement of each load case by method (generic strut, set I)",
    "curves": "every mount's force-deflection curve in every direction with the static point (white square) and "
              "each case's operating point (paper kinematics, generic, set I); dotted lines: tuning points; grey "
              "dots: measured points as read",
    "paper_vs_exact": "the paper kinematics' difference from the exact kinematics per case",
    "crosscheck": "MuJoCo's deviation from the analytic exact answer, log scale, against the tolerance (dashed red)",
    **report_modes.FIGURE_TEXT,
    **report_vibration.FIGURE_TEXT,
}


# -- the whole report ---------------------------------------------------------------------

def render(runs: Sequence[ModelRun], mujoco_version: str, models_dir: str = "models") -> str:
    """The report's Markdown; ``models_dir`` is the folder of the models as the user named it."""
    folder = str(models_dir).rstrip("/") or "/"
    lines = ["# Validation report", "",
             f"Generated by `pms validate` from the models in `{folder}/`; do not edit by hand. Every number below is "
             "recomputed by that command (a test checks that this file matches a fresh solve).", "",
             f"MuJoCo {mujoco_version}. Methods: **paper** kinematics (the small-angle reading that "
             "reproduces the paper's tables, `docs/example-shangguan2011.md`), **exact** kinematics (finite rotations), **MuJoCo settled** "
             "(damped time-stepping to rest) and **MuJoCo Newton** (Newton on MuJoCo's inverse-dynamics "
             "residual). MuJoCo uses its own kinematics and Jacobians (the static preload too) and shares only "
             "the model data and the curve evaluation with the analytic solver.", "",
             "Displacements are from the static equilibrium under the weight; deflections are totals in each "
             "mount's frame; reactions are on the supported body in the powertrain frame.", ""]
    n = 1
    for run in runs:
        lines += [f"## {n}. {run.model.name}", "", f"`{folder}/{run.path.name}`. {run.header}", ""]
        sec = 1
        if run.stem == PAPER_MODEL:
            lines += [f"### {n}.{sec} The published tables (Tables 7-10 and 12-19) beside this package", ""]
            lines += _published_section(run)
            sec += 1
            lines += [f"### {n}.{sec} Findings", ""]
            lines += _first_order_finding(run) + _set_iii_section(run)
            lines += ["#### The paper's text and its tables", "",
                      "The text says the strut mounts' u axis lies along P1P2; the tables (Table 3) give every frame "
                      "parallel to the PCS, and only that reproduces the published numbers, so the model file "
                      "follows the tables. g = 9.8 m/s^2 as in the paper.", ""]
            sec += 1
        if has_measured_curves(run.model):
            lines += [f"### {n}.{sec} Measured curves and the static step on them", ""] + _measured_section(run)
            sec += 1
        lines += [f"### {n}.{sec} CG displacement: every case, configuration and method", ""] + _cg_tables(run)
        sec += 1
        lines += [f"### {n}.{sec} Mounts, every case", ""] + _mount_tables(run)
        sec += 1
        lines += [f"### {n}.{sec} Cross-check against MuJoCo", ""] + _crosscheck_table(run)
        sec += 1
        lines += [f"### {n}.{sec} Modes", ""] + report_modes.modes_section(run)
        sec += 1
        lines += [f"### {n}.{sec} Vibration: transmissibility and the MuJoCo check", ""] + report_vibration.vibration_section(run)
        lines += report_dynamic.dynamic_mounts_section(run)
        sec += 1
        lines += report_subframe.subframe_section(run, f"{n}.{sec}")  # a model with a [[body]] only
        sec += bool(run.model.bodies)
        lines += [f"### {n}.{sec} Figures", ""]
        for key, text in FIGURE_TEXT.items():
            fname = f"{run.stem}_{key}.png"
            lines += [f"![{text}]({fname})", "", f"*{fname}: {text}.*", ""]
        n += 1
    return "\n".join(lines).rstrip() + "\n"


def failures(runs: Sequence[ModelRun]) -> list[str]:
    """Every comparison the report of ``runs`` gives a failing verdict (a DISAGREE, a published
    table not within its tolerance), one line each, from the same results the report prints
    (each section computes once per run); empty when everything agrees."""
    out = []
    for run in runs:
        for cfg, cc in run.checks.items():
            out += [f"{run.stem}: {config_label(*cfg)}, load case '{c.name}': the analytic exact answer and MuJoCo "
                    "disagree" for c in cc.cases if c.agree is False]
        if run.stem == PAPER_MODEL:
            tables = paper.load()
            compared = compare_published(run, tables)
            out += [f"{run.stem}: Table {n}: the paper kinematics are not within the tolerance of the published numbers"
                    for n in tables.table_numbers() if not published_within([c for c in compared if c.entry.table == n])]
        out += report_modes.failures(run) + report_vibration.failures(run) + report_subframe.failures(run)
        out += report_dynamic.failures(run)
    return out


def write_report(runs: Sequence[ModelRun], out_dir: Path, label: str) -> list[Path]:
    """Write ``report.md`` of ``runs`` and its figures into ``out_dir`` (``label``: the models'
    folder as the report names it); returns the files written (each whole or not at all)."""
    import mujoco

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for run in runs:
        for name, png in figures(run).items():
            atomic_write(out_dir / name, png)
            written.append(out_dir / name)
    atomic_write(out_dir / "report.md", render(runs, mujoco.__version__, label))
    written.append(out_dir / "report.md")
    return written


def generate(models_dir: Path, out_dir: Path, label: str | None = None) -> list[Path]:
    """Solve every model, write ``report.md`` and the figures into ``out_dir``; returns the
    files written (each written whole or not at all).  ``label`` names the models' folder in
    the report (``pms validate`` passes ``--models`` as typed); by default ``models_dir``
    relative to the current folder when it lies inside it, else as given."""
    import os

    runs = run_models(models_dir)
    if label is None:
        rel = os.path.relpath(models_dir)
        label = str(models_dir) if rel == ".." or rel.startswith(".." + os.sep) else rel
    return write_report(runs, out_dir, label)
