"""Every published result of the paper (Tables 7-10 and 12-19: six load cases, the generic
strut model and the rotational-stiffness sets I-III) reproduced in paper kinematics, entry by
entry, to the acceptance tolerances of ``pms_analytic.model.tolerances``; and the one marked
misprint (Table 18, set III, strut mount 2 force) shown to be a misprint, not a miss.

The printed numbers come from the package's own copy, ``pms/data/paper_tables.json``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pms
from pms.report.paper import COMPONENTS, Entry, Misprint, PublishedRow, data_path, load
from pms_analytic.model import tolerances as tol
from pms_analytic.statics.analysis import analyse
from pms_analytic.model.results import CaseResult, ModelResult

TABLES = load()
#: the project's acceptance tolerances per printed quantity (mm, deg, mm, N)
TOLERANCE = {"cg_translation_mm": tol.PAPER_CG_MM, "cg_rotation_deg": tol.PAPER_CG_DEG,
             "deflection_mm": tol.PAPER_DEFLECTION_MM, "force_N": tol.PAPER_FORCE_N}
ACCEPTED = [e for e in TABLES.entries() if e.accepted]
MISPRINTS = list(TABLES.misprints)
#: a misprint is real when pms misses it by this many tolerances while matching its neighbours
MISPRINT_FACTOR = 10.0


def _options(variant: str) -> tuple[str, str]:
    v = TABLES.variants[variant]
    return v.strut, v.rotational


@pytest.fixture(scope="module")
def solved(paper_model) -> dict[tuple[str, str], ModelResult]:
    """Paper kinematics, each distinct (strut, rotational) solved once (generic = set I)."""
    options = sorted({_options(v) for v in TABLES.variants})
    return {o: analyse(paper_model, kinematics="paper", strut=o[0], rotational=o[1]) for o in options}


def _case(solved: dict[tuple[str, str], ModelResult], case: str, variant: str) -> CaseResult:
    c = solved[_options(variant)].case(case)
    assert c.converged, f"{case}, {variant}: not converged ({c.message})"
    return c


def _pms(c: CaseResult, quantity: str, mount: str | None) -> np.ndarray:
    """pms's vector of ``quantity`` (mm, deg or N) for the CG (mount None) or a mount."""
    if mount is None:
        return np.array(getattr(c, quantity))
    return np.array(getattr(c.mount(mount), quantity))


def _describe(e: Entry, got: np.ndarray) -> str:
    dev = got - np.array(e.printed)
    comps = ", ".join(f"{n} {p:g} vs {g:.3f} ({d:+.3f})" for n, p, g, d in zip(COMPONENTS[e.quantity], e.printed, got, dev))
    return (f"Table {e.table}, case {e.case}, variant {e.variant}, {e.mount or 'CG'}, {e.quantity}: "
            f"printed vs pms (deviation): {comps}; tolerance {TOLERANCE[e.quantity]}")


# -- the data -----------------------------------------------------------------------------

def test_every_published_table_is_there():
    assert TABLES.table_numbers() == (7, 8, 9, 10, 12, 13, 14, 15, 16, 17, 18, 19)
    assert TABLES.cases == ("typical1", "typical2", "lateral", "vertical", "longitudinal_impact", "large_torque")
    for case in TABLES.cases:
        TABLES.row(case, "generic"), TABLES.row(case, "simplified")
    for case in ("longitudinal_impact", "large_torque"):  # Tables 17-19
        for s in ("set_I", "set_II", "set_III"):
            assert TABLES.row(case, s).cg_table == 17
    # 12 accepted rows x (2 CG + 4 mounts x 2) vectors, less the one misprint
    assert len(ACCEPTED) == 12 * 10 - 1


def test_data_is_the_packages_own_copy():
    path = data_path()
    assert path.is_file() and path.parent == Path(pms.__file__).parent / "data"
    assert "shared" not in path.parts


def test_acceptance_is_the_projects_tolerances():
    a = TABLES.acceptance
    assert a.kinematics == "paper"
    assert {q: a.tolerance(q) for q in TOLERANCE} == TOLERANCE


def test_variants_are_the_analysis_options():
    assert {n: (v.strut, v.rotational, v.accepted) for n, v in TABLES.variants.items()} == {
        "generic": ("generic", "all", True), "set_I": ("generic", "all", True),
        "set_II": ("generic", "strut-mount1", True), "set_III": ("generic", "none", True),
        "simplified": ("simplified", "none", False)}


@pytest.mark.parametrize("case", ["longitudinal_impact", "large_torque"])
def test_set_I_is_printed_as_the_generic_rows(case):
    """The data's note: Tables 17-19 set I repeat the generic rows of Tables 12, 15 and 16."""
    a, b = TABLES.row(case, "set_I"), TABLES.row(case, "generic")
    assert (a.cg_translation_mm, a.cg_rotation_deg, a.mounts) == (b.cg_translation_mm, b.cg_rotation_deg, b.mounts)


# -- every accepted entry -----------------------------------------------------------------

@pytest.mark.parametrize("entry", ACCEPTED, ids=[e.id for e in ACCEPTED])
def test_published_entry_is_reproduced_in_paper_kinematics(solved, entry):
    got = _pms(_case(solved, entry.case, entry.variant), entry.quantity, entry.mount)
    dev = np.abs(got - np.array(entry.printed)).max()
    assert dev <= TOLERANCE[entry.quantity], _describe(entry, got)


# -- the misprint -------------------------------------------------------------------------

def _row_of(m: Misprint) -> PublishedRow:
    return TABLES.row(m.case, m.variant)


def _table_of(m: Misprint) -> int:
    return _row_of(m).mounts_table


@pytest.mark.parametrize("misprint", MISPRINTS, ids=[f"Table{_table_of(m)}-{m.case}-{m.variant}-{m.mount}-{m.quantity}"
                                                     for m in MISPRINTS])
def test_misprint_is_missed_by_far_while_every_neighbour_agrees(solved, misprint):
    """pms misses the marked vector by many tolerances, and reproduces every other printed
    vector of the same load case and variant (CG, every mount, the same mount's deflection)."""
    c = _case(solved, misprint.case, misprint.variant)
    printed = np.array(_row_of(misprint).value(misprint.quantity, misprint.mount))
    miss = np.abs(_pms(c, misprint.quantity, misprint.mount) - printed).max()
    assert miss > MISPRINT_FACTOR * TOLERANCE[misprint.quantity], f"pms is only {miss:.2f} off: not a clear misprint"
    neighbours = [e for e in TABLES.entries() if (e.case, e.variant) == (misprint.case, misprint.variant)
                  and e.misprint is None]
    assert len(neighbours) == 9
    for e in neighbours:
        got = _pms(c, e.quantity, e.mount)
        assert np.abs(got - np.array(e.printed)).max() <= TOLERANCE[e.quantity], _describe(e, got)


@pytest.mark.parametrize("misprint", MISPRINTS, ids=[f"Table{_table_of(m)}-{m.case}-{m.variant}-{m.mount}-{m.quantity}"
                                                     for m in MISPRINTS])
def test_misprint_is_inconsistent_in_the_printed_numbers_alone(misprint):
    """From the printed numbers alone: the strut is massless, so its two mounts carry the
    same force - they do in every other generic row of every table, to the last printed digit
    - but not in the marked row, where mount 2 repeats another row of the paper verbatim."""
    assert misprint.quantity == "force_N" and misprint.mount.endswith("/mount2")
    partner = misprint.mount.replace("/mount2", "/mount1")
    for r in TABLES.rows:
        if r.variant == "simplified" or r is _row_of(misprint):
            continue
        assert r.mount(partner).force_N == r.mount(misprint.mount).force_N, (r.case, r.variant)
    row = _row_of(misprint)
    gap = np.abs(np.subtract(row.mount(misprint.mount).force_N, row.mount(partner).force_N)).max()
    assert gap > MISPRINT_FACTOR * TOLERANCE["force_N"]  # 53.4 N: the strut is not in equilibrium
    copies = [(r.case, r.variant) for r in TABLES.rows
              if r is not row and any(m.name == misprint.mount for m in r.mounts)
              and r.mount(misprint.mount).force_N == row.mount(misprint.mount).force_N]
    assert copies == [(misprint.case, "set_II")]


@pytest.mark.parametrize("misprint", MISPRINTS, ids=[f"Table{_table_of(m)}-{m.case}-{m.variant}-{m.mount}-{m.quantity}"
                                                     for m in MISPRINTS])
def test_misprint_what_pms_gets_is_the_printed_partner(solved, misprint):
    """What the entry should read: pms's strut mount 2 force equals its mount 1 force (a
    massless strut), which reproduces the printed mount 1 of the same row to tolerance."""
    c = _case(solved, misprint.case, misprint.variant)
    partner = misprint.mount.replace("/mount2", "/mount1")
    got = _pms(c, misprint.quantity, misprint.mount)
    assert np.abs(got - _pms(c, misprint.quantity, partner)).max() < 1e-6
    expected = np.array(_row_of(misprint).value(misprint.quantity, partner))
    assert np.abs(got - expected).max() <= TOLERANCE[misprint.quantity]
