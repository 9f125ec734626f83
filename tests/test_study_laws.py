"""Studies that vary a mount's frequency-dependent law (hydraulic values, a table's storage
stiffness, a Maxwell series) or its attachment stiffness (``body_side``): each design is the
model edited by hand, the sweep's table is what ``pms solve`` (and ``pms modes``) gives on
that model, and a target on a mount without that key is one line at reading."""

from __future__ import annotations

import csv
import json
import math
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pms_analytic.linear.modal_energy import dynamic_modes
from pms_analytic.linear.modes import operating_modes
from pms_analytic.model.design import apply_design, per_design
from pms_analytic.model.dynamic import DynamicTable, Hydraulic, Maxwell
from pms_analytic.model.model import ModelError
from pms_analytic.model.options import Options
from pms_analytic.model.output import CSV_COLUMNS
from pms_analytic.model.reader import parse_model, read_model
from pms_analytic.model.study import designs, parse_study
from pms_analytic.model.writer import model_toml
from pms_analytic.statics.analysis import analyse
from pms_analytic.statics.batch import solve_designs
from pms.studies.sweep import solve_study_designs
from tests.conftest import PAPER_MODEL, ROOT, run_pms
from tests.test_body_side import linear

HYDRAULIC_MODEL = ROOT / "models" / "transverse_3mount_hydraulic.toml"


def study_text(*params: tuple[str, str, float, float], method: str = "random", samples: int = 3,
               modes: bool = False) -> str:
    """A study of ``params`` (name, target, low, high scales)."""
    head = f'[study]\nmethod = "{method}"\n' + (f"samples = {samples}\nseed = 4\n" if method == "random" else "levels = 2\n")
    body = "".join(f'[[parameter]]\nname = "{n}"\ntarget = "{t}"\nscale = [{lo}, {hi}]\n' for n, t, lo, hi in params)
    return head + body + ("[outputs]\nmodes = true\n" if modes else "")


def read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def hydraulic():
    return read_model(HYDRAULIC_MODEL)


@pytest.fixture(scope="module")
def hydraulic_copy(tmp_path_factory):
    """The hydraulic example model and its curves in a folder of its own (to edit by hand)."""
    folder = tmp_path_factory.mktemp("hydraulic")
    shutil.copytree(ROOT / "models" / "curves", folder / "curves")
    shutil.copy(HYDRAULIC_MODEL, folder / "model.toml")
    return folder


@pytest.mark.parametrize("key, line, scale, edited", [
    ("k1", "k1 = 150.0", 1.5, "k1 = 225.0"),
    ("k2", "k2 = 40.0", 0.5, "k2 = 20.0"),
    ("fluid_mass", "fluid_mass = 25.0", 1.2, "fluid_mass = 30.0"),
    ("fluid_damping", "fluid_damping = 0.3", 2.0, "fluid_damping = 0.6"),
    ("rubber_damping", "rubber_damping = 0.05", 0.5, "rubber_damping = 0.025"),
])
def test_a_hydraulic_scale_is_the_model_edited_by_hand(hydraulic, hydraulic_copy, key, line, scale, edited):
    text = HYDRAULIC_MODEL.read_text()
    assert text.count(line) == 1
    path = hydraulic_copy / f"by_hand_{key}.toml"
    path.write_text(text.replace(line, edited))
    by_hand = read_model(path)
    st = parse_study(study_text(("h", f"engine.hydraulic.{key}", 0.1, 3.0)), hydraulic)
    mine = apply_design(hydraulic, st.parameters, [scale])
    law, ref = mine.mounts[0].frequency_dependent[2], by_hand.mounts[0].frequency_dependent[2]
    assert isinstance(law, Hydraulic) and isinstance(ref, Hydraulic)
    for k in ("k1", "k2", "fluid_mass", "fluid_damping", "rubber_damping"):
        assert getattr(law, k) == pytest.approx(getattr(ref, k), rel=1e-15), k
    assert getattr(law, key) != getattr(hydraulic.mounts[0].frequency_dependent[2], key)
    a, b = dynamic_modes(analyse(mine, [])), dynamic_modes(analyse(by_hand, []))
    assert a.frequencies_Hz == pytest.approx(b.frequencies_Hz, rel=1e-12)
    assert a.damping_ratio == pytest.approx(b.damping_ratio, rel=1e-10)


def test_a_table_scale_is_the_storage_stiffness_edited_by_hand(hydraulic, hydraulic_copy):
    csv_path = hydraulic_copy / "curves" / "transmission_w_dynamic.csv"
    lines = csv_path.read_text().splitlines()
    out = []
    for row in lines:
        parts = row.split(",")
        if row.startswith("#") or not row.strip() or parts[0] == "frequency_Hz":
            out.append(row)
        else:
            out.append(",".join([parts[0], repr(float(parts[1]) * 1.25), *parts[2:]]))
    (hydraulic_copy / "curves" / "scaled_w.csv").write_text("\n".join(out) + "\n")
    path = hydraulic_copy / "by_hand_table.toml"
    path.write_text(HYDRAULIC_MODEL.read_text().replace("transmission_w_dynamic.csv", "scaled_w.csv"))
    by_hand = read_model(path)
    st = parse_study(study_text(("t", "transmission.dynamic_stiffness.w", 0.5, 2.0)), hydraulic)
    mine = apply_design(hydraulic, st.parameters, [1.25])
    law, ref, old = (m.mounts[1].frequency_dependent[2] for m in (mine, by_hand, hydraulic))
    assert isinstance(law, DynamicTable) and isinstance(ref, DynamicTable) and isinstance(old, DynamicTable)
    w = 2 * math.pi * np.array([3.0, 7.5, 20.0, 80.0, 400.0])
    k, k_ref, k_old = (x.value(w).stiffness for x in (law, ref, old))
    assert k == pytest.approx(k_ref, rel=1e-12)
    assert k.real == pytest.approx(1.25 * k_old.real, rel=1e-12)
    assert np.angle(k) == pytest.approx(np.angle(k_old), abs=1e-14)  # the loss angle stays
    # the written model (what pms optimize --write-model gives) reads back to the same law
    again = parse_model(model_toml(mine), str(hydraulic_copy / "written.toml"))
    assert again.mounts[1].frequency_dependent[2].value(w).stiffness == pytest.approx(k_ref, rel=1e-12)


def test_a_maxwell_scale_multiplies_k0_and_every_branch(hydraulic):
    text = HYDRAULIC_MODEL.read_text().replace(
        "[[mount]]\nname = \"transmission\"",
        "[mount.maxwell]\ndirection = \"u\"\nk0 = 100.0\nbranches = [[40.0, 0.002], [20.0, 0.02]]\n\n"
        "[[mount]]\nname = \"transmission\"")
    model = parse_model(text, str(HYDRAULIC_MODEL))
    by_hand = parse_model(text.replace("k0 = 100.0\nbranches = [[40.0, 0.002], [20.0, 0.02]]",
                                       "k0 = 80.0\nbranches = [[32.0, 0.002], [16.0, 0.02]]"), str(HYDRAULIC_MODEL))
    st = parse_study(study_text(("m", "engine.maxwell.u", 0.5, 2.0)), model)
    law = apply_design(model, st.parameters, [0.8]).mounts[0].frequency_dependent[0]
    ref = by_hand.mounts[0].frequency_dependent[0]
    assert isinstance(law, Maxwell) and isinstance(ref, Maxwell)
    assert law.k0 == pytest.approx(ref.k0, rel=1e-15)
    assert [b[0] for b in law.branches] == pytest.approx([b[0] for b in ref.branches], rel=1e-15)
    assert [b[1] for b in law.branches] == [b[1] for b in ref.branches]


def test_a_sweep_of_hydraulic_and_table_scales_sees_them_in_the_modes_at_their_own_frequency(hydraulic, tmp_path):
    st = parse_study(study_text(("k1", "engine.hydraulic.k1", 0.5, 2.0), ("tk", "transmission.dynamic_stiffness.w",
                                                                            0.5, 2.0), method="grid", modes=True),
                     hydraulic)
    values = designs(st)
    assert len(values) == 4
    res = solve_study_designs(hydraulic, Options(), st.parameters, values, with_modes=True)
    assert res.dynamic_Hz is not None and res.damping_ratio is not None and res.frequencies_Hz is not None
    for d in range(4):
        edited = tmp_path / f"d{d}.toml"
        edited.write_text(model_toml(apply_design(hydraulic, st.parameters, values[d])))
        ref = dynamic_modes(analyse(read_model(edited), []))  # the edited table is written as inline points
        assert res.dynamic_Hz[d] == pytest.approx(ref.frequencies_Hz, rel=1e-9)
        assert res.damping_ratio[d] == pytest.approx(ref.damping_ratio, rel=1e-9)
    # the statics and the constant-factor modes do not see a dynamic law: every design the same
    assert np.array_equal(res.deflection_m, np.broadcast_to(res.deflection_m[:1], res.deflection_m.shape))
    assert np.array_equal(res.frequencies_Hz, np.broadcast_to(res.frequencies_Hz[:1], res.frequencies_Hz.shape))
    # the modes at their own frequency do: the highest mode moves by more than a hertz over the grid
    assert np.ptp(res.dynamic_Hz[:, 5]) > 1.0


@pytest.mark.slow
def test_the_sweep_table_has_the_modes_at_their_own_frequency(tmp_path, hydraulic):
    study = tmp_path / "s.toml"
    study.write_text(study_text(("k2", "engine.hydraulic.k2", 0.5, 2.0), method="grid", modes=True))
    table = tmp_path / "t.csv"
    run = run_pms("sweep", HYDRAULIC_MODEL, study, "-o", table, "--workers", "1", cwd=ROOT)
    assert run[0] == 0, run[2]
    rows = read_csv(table)
    st = parse_study(study.read_text(), hydraulic)
    for d, v in enumerate(designs(st)):
        ref = dynamic_modes(analyse(apply_design(hydraulic, st.parameters, v), []))
        row = next(r for r in rows if int(r["design"]) == d)
        for j in range(6):
            assert float(row[f"mode{j + 1}_dynamic_Hz"]) == pytest.approx(ref.frequencies_Hz[j], rel=1e-9)
            assert float(row[f"mode{j + 1}_damping_ratio"]) == pytest.approx(ref.damping_ratio[j], rel=1e-9)


def body_side_model(tmp_path: Path) -> Path:
    """The paper's model with attachments in series on the engine mount (w, u and about w)
    and on the strut's body-side mount (along u), and a dynamic factor on the engine mount
    (so the modes test the factor on the mount alone), written as a model file."""
    paper = read_model(PAPER_MODEL)
    e, t = paper.mounts
    engine = replace(e, body_side=(linear(900e3), None, linear(600e3), None, None, linear(4.0 * 180 / math.pi)),
                     dynamic_factor=(1.2, 1.2, 1.4, 1.0, 1.0, 1.3))
    s = paper.struts[0]
    strut = replace(s, mount2=replace(s.mount2, body_side=(linear(2000e3),) + (None,) * 5))
    path = tmp_path / "bs.toml"
    path.write_text(model_toml(replace(paper, mounts=(engine, t), struts=(strut,))))
    return path


NUMERIC = [c for c in CSV_COLUMNS if c not in ("case", "mount", "converged", "iterations") and not
           c.startswith("range") and c not in ("ill_posed", "unstable", "extrapolated", "small_angle_exceeded")]
EXACT = ("case", "mount", "converged", "range_u", "range_v", "range_w", "range_ru", "range_rv", "range_rw",
         "ill_posed", "unstable", "extrapolated", "small_angle_exceeded")


@pytest.mark.parametrize("kinematics", ["paper", "exact"])
def test_a_body_side_sweep_is_pms_solve_on_each_design_edited_by_hand(tmp_path, kinematics):
    path = body_side_model(tmp_path)
    model = read_model(path)
    study = tmp_path / "s.toml"
    study.write_text(study_text(("bw", "engine.body_side.translational.w", 0.3, 3.0),
                                ("brw", "engine.body_side.rotational.w", 0.5, 2.0),
                                ("su", "torque_strut/mount2.body_side.translational.u", 0.5, 2.0),
                                ("ew", "engine.translational.w", 0.8, 1.2),  # a curve in series: per design too
                                ("tv", "transmission.translational.v", 0.8, 1.2), samples=3, modes=True))
    st = parse_study(study.read_text(), model, str(study))
    assert per_design(st.parameters, model)
    table = tmp_path / "sweep.csv"
    run = run_pms("sweep", path, study, "-o", table, "--kinematics", kinematics, "--workers", "1", cwd=ROOT)
    assert run[0] == 0, run[2]
    rows = read_csv(table)
    values = designs(st)
    assert len(rows) == 3 * 6 * 4
    for d in range(3):
        edited = tmp_path / f"design{d}.toml"
        edited.write_text(model_toml(apply_design(model, st.parameters, values[d])))
        out = tmp_path / f"design{d}.csv"
        rc = run_pms("solve", edited, "--format", "csv", "--kinematics", kinematics, "-o", out, cwd=ROOT)
        assert rc[0] == 0, rc[2]
        ref = read_csv(out)
        mine = [r for r in rows if int(r["design"]) == d]
        assert len(mine) == len(ref) == 24
        for a, b in zip(mine, ref):
            for col in EXACT:
                assert a[col] == b[col], (d, col, a[col], b[col])
            for col in NUMERIC:
                if col == "max_residual":
                    assert float(a[col]) < 1e-6 and float(b[col]) < 1e-6
                else:
                    tol = 1e-5 if col.endswith("_N") or col.endswith("_Nm") else 1e-6
                    assert float(a[col]) == pytest.approx(float(b[col]), abs=tol), (d, col)
        # the modes columns are pms modes' on that model (the dynamic factor on the mount alone)
        m = operating_modes(analyse(read_model(edited), [], kinematics=kinematics), [None])[0]
        for j in range(6):
            assert float(mine[0][f"mode{j + 1}_Hz"]) == pytest.approx(m.frequencies_Hz[j], rel=1e-9)
    # the attachment's scale is seen: the engine's own deflection along w differs between designs
    w = {int(r["design"]): float(r["w_mm"]) for r in rows if r["mount"] == "engine" and r["case"] == rows[0]["case"]}
    assert max(w.values()) - min(w.values()) > 1e-3


def test_a_curve_scale_on_another_mount_of_a_body_side_model_stays_batched(tmp_path):
    """Batched (one shared law set), the mounts in series report their own deflection and
    the modes put the dynamic factor on the mount alone, as pms solve and pms modes."""
    model = read_model(body_side_model(tmp_path))
    st = parse_study(study_text(("tv", "transmission.translational.v", 0.8, 1.2), modes=True), model)
    assert not per_design(st.parameters, model)
    values = designs(st)
    res = solve_designs(model, Options(), st.parameters, values, with_modes=True)
    assert res.frequencies_Hz is not None
    for d in range(3):
        edited = apply_design(model, st.parameters, values[d])
        ref = analyse(edited)
        for k, c in enumerate(ref.cases):
            for i, m in enumerate(c.mounts):
                assert res.deflection_mm[d, k, i] == pytest.approx(m.deflection_mm, abs=1e-9)
                assert res.rotation_deg[d, k, i] == pytest.approx(m.rotation_deg, abs=1e-9)
        modes = operating_modes(analyse(edited, []), [None])[0]
        assert res.frequencies_Hz[d] == pytest.approx(modes.frequencies_Hz, rel=1e-9)


BAD = [
    ("engine.hydraulic.k1", PAPER_MODEL, "'engine.hydraulic.k1': mount 'engine' has no hydraulic law"),
    ("transmission.hydraulic.k1", HYDRAULIC_MODEL, "mount 'transmission' has no hydraulic law"),
    ("engine.hydraulic.k3", HYDRAULIC_MODEL, "a hydraulic law's value is one of k1, k2, fluid_mass"),
    ("engine.dynamic_stiffness.w", HYDRAULIC_MODEL, "mount 'engine' has no dynamic_stiffness.w"),
    ("transmission.dynamic_stiffness.u", HYDRAULIC_MODEL, "mount 'transmission' has no dynamic_stiffness.u"),
    ("transmission.dynamic_stiffness.q", HYDRAULIC_MODEL, "dynamic_stiffness is along u, v, w, ru, rv, rw, not 'q'"),
    ("engine.maxwell.w", HYDRAULIC_MODEL, "mount 'engine' has no maxwell.w"),
    ("engine.body_side.translational.w", PAPER_MODEL, "mount 'engine' has no body_side.translational.w in the model"),
    ("engine.body_side.lateral.w", PAPER_MODEL, "a body side is <mount>.body_side.<translational|rotational>"),
    ("engin.hydraulic.k1", HYDRAULIC_MODEL, "no mount 'engin' (did you mean 'engine'?)"),
]


@pytest.mark.parametrize("target, model_path, message", BAD, ids=[b[0] for b in BAD])
def test_a_target_on_a_mount_without_that_key_is_one_line_and_exit_2(tmp_path, target, model_path, message):
    study = tmp_path / "bad.toml"
    study.write_text(study_text(("p", target, 0.5, 2.0)))
    with pytest.raises(ModelError) as exc:
        parse_study(study.read_text(), read_model(model_path), str(study))
    text = str(exc.value)
    assert text.startswith(f"{study}: parameter 'p' target: '{target}'") and message in text and "\n" not in text, text
    rc, out, err = run_pms("sweep", model_path, study, cwd=ROOT)
    assert rc == 2 and err.count("\n") == 1 and message in err and str(study) in err and "Traceback" not in err


def test_a_body_side_scale_outside_the_physical_range_is_refused(tmp_path):
    model = read_model(body_side_model(tmp_path))
    with pytest.raises(ModelError, match=r"parameter 'p' scale: \[1e-13, 2.0\]: at 1e-13 the stiffness must be"):
        parse_study(study_text(("p", "engine.body_side.translational.w", 1e-13, 2.0)), model, "s.toml")


@pytest.mark.slow
def test_pms_optimize_seeks_the_damping_of_the_modes_at_their_own_frequency(tmp_path):
    study = tmp_path / "s.toml"
    study.write_text('[study]\nseed = 3\n[[parameter]]\nname = "cf"\ntarget = "engine.hydraulic.fluid_damping"\n'
                     'scale = [0.5, 3.0]\n[[parameter]]\nname = "k1"\ntarget = "engine.hydraulic.k1"\n'
                     'scale = [0.7, 1.5]\n[objective]\nmaximize = "min_damping_ratio"\n')
    written = tmp_path / "best.toml"
    rc, out, err = run_pms("optimize", HYDRAULIC_MODEL, study, "--generations", "2", "--popsize", "3", "--workers", "1",
                           "--format", "json", "--write-model", written, cwd=ROOT)
    assert rc == 0, err
    got = json.loads(out)
    best = dynamic_modes(analyse(read_model(written), []))
    nominal = dynamic_modes(analyse(read_model(HYDRAULIC_MODEL), []))
    assert got["objective"]["value"] == pytest.approx(min(best.damping_ratio), rel=1e-9)
    assert got["objective"]["before"] == pytest.approx(min(nominal.damping_ratio), rel=1e-9)


def test_min_damping_ratio_needs_a_frequency_dependent_law():
    with pytest.raises(ModelError, match=r"objective.maximize: 'min_damping_ratio' needs the modes at their own "
                                         r"frequency, and no mount of the model has"):
        parse_study(study_text(("l", "loads", 0.9, 1.1)) + '[objective]\nmaximize = "min_damping_ratio"\n',
                    read_model(PAPER_MODEL), "s.toml")
