"""Design studies: the study file, the sweep table against ``pms solve`` on models edited by
hand, determinism, chunking, resume, a Dask cluster, requirements and their exit status."""

from __future__ import annotations

import contextlib
import csv
import io
from pathlib import Path

import numpy as np
import pytest

from pms.cli.main import main
from pms_analytic.statics.batch import solve_designs
from pms_analytic.model.design import apply_design
from pms_analytic.model.model import ModelError
from pms_analytic.linear.modes import operating_modes
from pms_analytic.statics.analysis import analyse
from pms_analytic.model.options import Options
from pms_analytic.model.output import CSV_COLUMNS
from pms_analytic.model.reader import parse_model, read_model
from pms_analytic.model.study import designs, parse_study
from pms_analytic.model.writer import model_toml
from tests.conftest import PAPER_MODEL, ROOT, run_pms

SPEC_STUDY = '''[study]
method = "lhs"          # "grid" | "lhs" (Latin hypercube) | "random" | "corners"
samples = 2000          # lhs and random; grid takes `levels` per parameter; corners: 2^n
seed = 7                # lhs and random: the same seed gives the same designs, on any machine

[[parameter]]
name = "engine_kw"                      # column name in the result table
target = "engine.translational.w"       # <mount>.<translational|rotational>.<u|v|w>
scale = [0.7, 1.3]                      # multiplies that curve's forces (all k1..k5, or the
                                        # tabulated forces); tuning points stay

[[parameter]]
name = "strut_ku"
target = "torque_strut/mount1.translational.u"   # strut mounts as <strut>/mount1|mount2
scale = [0.5, 1.5]

[[parameter]]
name = "engine_z"
target = "engine.position.z"            # <mount>.position.<x|y|z>
offset = [-10.0, 10.0]                  # mm added to that coordinate
'''

#: every kind of parameter, for the comparison with pms solve
EVERYTHING = '''[study]
method = "random"
samples = {n}
seed = {seed}

[[parameter]]
name = "ekw"
target = "engine.translational.w"
scale = [0.85, 1.15]

[[parameter]]
name = "tru"
target = "transmission.rotational.u"
scale = [0.5, 2.0]

[[parameter]]
name = "s2v"
target = "torque_strut/mount2.translational.v"
scale = [0.8, 1.2]

[[parameter]]
name = "ez"
target = "engine.position.z"
offset = [-8.0, 8.0]

[[parameter]]
name = "s1x"
target = "torque_strut/mount1.position.x"
offset = [-6.0, 6.0]

[[parameter]]
name = "tw"
target = "transmission.orientation.w"
angle = [-12.0, 12.0]

[[parameter]]
name = "cgy"
target = "powertrain.cg.y"
offset = [-15.0, 15.0]

[[parameter]]
name = "mass"
target = "powertrain.mass"
scale = [0.9, 1.1]

[[parameter]]
name = "inertia"
target = "powertrain.inertia"
scale = [0.8, 1.2]

[[parameter]]
name = "loads"
target = "loads"
scale = [0.8, 1.1]

[[parameter]]
name = "lat"
target = "load_case.lateral"
scale = [0.9, 1.1]
'''


def run(*args) -> tuple[int, str]:
    """``pms`` in this process: (exit status, standard output)."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = main([str(a) for a in args])
    return rc, out.getvalue()


def pms(*args):
    """``pms`` run from the project folder (in the test process: ``run_pms`` of tests/conftest.py):
    (exit status, stdout, stderr); never a traceback."""
    return run_pms(*args, cwd=ROOT)


def read_csv(path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def paper():
    return read_model(PAPER_MODEL)


def test_the_minimum_study_runs_exactly_as_written(tmp_path):
    study = tmp_path / "study.toml"
    study.write_text(SPEC_STUDY)
    rc, out, err = pms("sweep", PAPER_MODEL, study, "-o", tmp_path / "t.csv", "--workers", "2")
    assert rc == 0, err
    rows = read_csv(tmp_path / "t.csv")
    assert len(rows) == 2000 * 6 * 4
    assert list(rows[0])[:4] == ["design", "engine_kw", "strut_ku", "engine_z"]
    assert list(rows[0])[4:4 + len(CSV_COLUMNS)] == CSV_COLUMNS
    assert [int(r["design"]) for r in rows[::24]] == list(range(2000))
    assert all(r["converged"] == "true" for r in rows)
    assert "2000 designs x 6 load cases" in out and "12000 of 12000 cases" in out
    v = np.array([[float(r["engine_kw"]), float(r["strut_ku"]), float(r["engine_z"])] for r in rows[::24]])
    width = np.array([0.6, 1.0, 20.0]) / 2000  # one stratum of the hypercube
    assert np.all((v.min(axis=0) >= [0.7, 0.5, -10.0]) & (v.min(axis=0) < np.array([0.7, 0.5, -10.0]) + width))
    assert np.all((v.max(axis=0) <= [1.3, 1.5, 10.0]) & (v.max(axis=0) > np.array([1.3, 1.5, 10.0]) - width))
    # a Latin hypercube: each tenth of each range holds a tenth of the designs
    for j, (lo, hi) in enumerate([(0.7, 1.3), (0.5, 1.5), (-10.0, 10.0)]):
        assert np.all(np.histogram(v[:, j], bins=10, range=(lo, hi))[0] == 200)


def _solve_csv(path: Path, tmp_path: Path, kinematics: str) -> list[dict[str, str]]:
    out = tmp_path / (path.stem + ".csv")
    rc, _ = run("solve", path, "--format", "csv", "--kinematics", kinematics, "-o", out)
    assert rc == 0
    return read_csv(out)


NUMERIC = [c for c in CSV_COLUMNS if c not in ("case", "mount", "converged", "iterations") and not
           c.startswith("range") and c not in ("ill_posed", "unstable", "extrapolated", "small_angle_exceeded")]


@pytest.mark.parametrize("kinematics, n, seed", [("paper", 4, 11), ("exact", 2, 5)])
def test_a_design_gives_what_pms_solve_gives_on_the_model_edited_by_hand(tmp_path, paper, kinematics, n, seed):
    study = tmp_path / "study.toml"
    study.write_text(EVERYTHING.format(n=n, seed=seed))
    table = tmp_path / "sweep.csv"
    rc, _ = run("sweep", PAPER_MODEL, study, "-o", table, "--kinematics", kinematics, "--workers", "1")
    assert rc == 0
    rows = read_csv(table)
    st = parse_study(study.read_text(), paper, str(study))
    values = designs(st)
    assert len(rows) == n * 6 * 4
    for d in range(n):
        edited = tmp_path / f"design{d}.toml"
        edited.write_text(model_toml(apply_design(paper, st.parameters, values[d])))
        ref = _solve_csv(edited, tmp_path, kinematics)
        mine = [r for r in rows if int(r["design"]) == d]
        assert len(mine) == len(ref) == 24
        for a, b in zip(mine, ref):
            for p in st.parameters:
                assert float(a[p.name]) == values[d, st.names.index(p.name)]
            for col in ("case", "mount", "converged", "iterations", "range_u", "range_v", "range_w", "range_ru",
                        "range_rv", "range_rw", "ill_posed", "unstable", "extrapolated", "small_angle_exceeded"):
                assert a[col] == b[col], (d, col, a[col], b[col])
            for col in NUMERIC:
                tol = 1e-5 if col.endswith("_N") or col.endswith("_Nm") else 1e-6
                if col == "max_residual":
                    assert float(a[col]) < 1e-6 and float(b[col]) < 1e-6
                else:
                    assert float(a[col]) == pytest.approx(float(b[col]), abs=tol), (d, col)


def test_a_position_offset_is_what_editing_the_file_by_hand_gives(tmp_path, paper):
    text = PAPER_MODEL.read_text()
    old = "position = [1179.3, 374.5, 529.3]"
    assert text.count(old) == 1
    by_hand = tmp_path / "by_hand.toml"
    by_hand.write_text(text.replace(old, "position = [1179.3, 374.5, 535.55]"))
    st = parse_study('[study]\nmethod = "grid"\nlevels = 1\n[[parameter]]\nname = "ez"\ntarget = "engine.position.z"\n'
                     'offset = [0.0, 12.5]\n', paper)
    res = solve_designs(paper, Options(), st.parameters, np.array([[6.25]]))
    ref = analyse(read_model(by_hand))
    for k, c in enumerate(ref.cases):
        assert res.cg_mm[0, k] == pytest.approx(c.cg_translation_mm, abs=1e-9)
        for i, m in enumerate(c.mounts):
            assert res.force_N[0, k, i] == pytest.approx(m.force_N, abs=1e-7)


def test_the_modes_of_a_design_are_those_of_pms_modes(paper):
    st = parse_study(EVERYTHING.format(n=3, seed=2) + "\n[outputs]\nmodes = true\n", paper)
    values = designs(st)
    res = solve_designs(paper, Options(), st.parameters, values, with_modes=True)
    for d in range(3):
        m = operating_modes(analyse(apply_design(paper, st.parameters, values[d]), []), [None])[0]
        assert res.frequencies_Hz[d] == pytest.approx(m.frequencies_Hz, rel=1e-9)
        assert res.decoupling_percent[d] == pytest.approx(m.decoupling_percent, rel=1e-9)
        assert [("x", "y", "z", "rx", "ry", "rz")[i] for i in res.dominant[d]] == list(m.dominant)


def test_the_table_does_not_depend_on_the_chunks_or_the_output_format(tmp_path):
    study = tmp_path / "s.toml"
    study.write_text(EVERYTHING.format(n=12, seed=3))
    tables = []
    for chunk in (1, 5, 12):
        out = tmp_path / f"t{chunk}.csv"
        assert run("sweep", PAPER_MODEL, study, "-o", out, "--chunk", chunk, "--workers", "1")[0] == 0
        tables.append(out.read_bytes())
    assert tables[0] == tables[1] == tables[2]
    again = tmp_path / "again.csv"
    assert run("sweep", PAPER_MODEL, study, "-o", again, "--workers", "1")[0] == 0
    assert again.read_bytes() == tables[0]  # the same seed, the same table
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    pq_out = tmp_path / "t.parquet"
    assert run("sweep", PAPER_MODEL, study, "-o", pq_out, "--chunk", 4, "--workers", "1")[0] == 0
    a, b = pq.read_table(pq_out), pacsv.read_csv(tmp_path / "t1.csv")
    assert a.column_names == b.column_names and a.num_rows == b.num_rows == 12 * 24
    for name in ("cg_x_mm", "w_mm", "Fz_N", "ekw", "design"):
        assert np.array_equal(a[name].to_numpy(), b[name].to_numpy())


def test_an_interrupted_sweep_resumes_without_losing_or_doubling_a_row(tmp_path):
    study = tmp_path / "s.toml"
    study.write_text(EVERYTHING.format(n=10, seed=9))
    whole = tmp_path / "whole.csv"
    assert run("sweep", PAPER_MODEL, study, "-o", whole, "--chunk", 3, "--workers", "1")[0] == 0
    part = tmp_path / "part.csv"
    rc, out = run("sweep", PAPER_MODEL, study, "-o", part, "--chunk", 3, "--workers", "1", "--limit", 4)
    assert rc == 5 and "Not finished: 2 of 4 chunks" in out and not part.exists()
    assert sorted(p.name for p in (tmp_path / "part.csv.parts").glob("*.parquet")) == \
        ["chunk-000000.parquet", "chunk-000001.parquet"]
    rc = main(["sweep", str(PAPER_MODEL), str(study), "-o", str(part), "--chunk", "3", "--workers", "1"])
    assert rc == 2  # a sweep is there: neither silently redone nor overwritten
    rc, out = run("sweep", PAPER_MODEL, study, "-o", part, "--chunk", 3, "--workers", "1", "--resume")
    assert rc == 0 and part.read_bytes() == whole.read_bytes()
    assert not (tmp_path / "part.csv.parts").exists()
    designs_seen = [int(r["design"]) for r in read_csv(part)]
    assert designs_seen == sorted(designs_seen) and len(designs_seen) == 10 * 24
    assert "240 of 240" not in out  # the summary counts designs and cases
    assert "60 of 60 cases" in out and "10 of 10 designs" in out


def test_local_processes_and_a_dask_cluster_give_the_same_table(tmp_path):
    distributed = pytest.importorskip("distributed")
    study = tmp_path / "s.toml"
    study.write_text(EVERYTHING.format(n=8, seed=4))
    local = tmp_path / "local.csv"
    assert run("sweep", PAPER_MODEL, study, "-o", local, "--chunk", 2, "--workers", "1")[0] == 0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None,
                                  processes=True) as cluster:
        remote = tmp_path / "dask.csv"
        assert run("sweep", PAPER_MODEL, study, "-o", remote, "--chunk", 2, "--scheduler",
                   cluster.scheduler_address)[0] == 0
    assert remote.read_bytes() == local.read_bytes()


REQ = '''
[requirements]
travel = [{ mount = "engine", direction = "w", min = -12.0, max = 8.0 }]
cg = [{ component = "y", max = 6.0, cases = ["lateral"] }]
frequency = [{ mode = 1, min = 5.0 }]
'''


def test_pms_solve_reports_requirements_with_margins_and_exit_4(tmp_path):
    model = tmp_path / "m.toml"
    model.write_text(PAPER_MODEL.read_text() + REQ)
    rc, out, err = pms("solve", model)
    assert rc == 4
    assert "cg y              lateral" in out and "FAIL" in out
    import json

    rc, out, _ = pms("solve", model, "--format", "json")
    rows = json.loads(out)["requirements"]
    lateral = [r for r in rows if r["requirement"] == "cg y"]
    assert len(lateral) == 1 and lateral[0]["case"] == "lateral" and not lateral[0]["satisfied"]
    system = analyse(read_model(model))
    assert lateral[0]["value"] == system.case("lateral").cg_translation_mm[1]
    assert lateral[0]["margin"] == pytest.approx(6.0 - lateral[0]["value"])
    travel = [r for r in rows if r["requirement"] == "travel engine w"]
    assert len(travel) == 6 and all(r["satisfied"] for r in travel)
    f1 = operating_modes(system, [None])[0].frequencies_Hz[0]
    assert [r["value"] for r in rows if r["quantity"] == "frequency_Hz"] == [f1]
    model.write_text(PAPER_MODEL.read_text() + REQ.replace("max = 6.0", "max = 16.0"))
    assert pms("solve", model)[0] == 0


def test_a_sweep_reports_the_pass_rate_and_the_governing_requirement(tmp_path):
    model = tmp_path / "m.toml"
    model.write_text(PAPER_MODEL.read_text() + REQ.replace("max = 6.0", "max = 12.0"))
    study = tmp_path / "s.toml"
    study.write_text('[study]\nmethod = "corners"\n[[parameter]]\nname = "tv"\ntarget = "transmission.translational.v"\n'
                     'scale = [0.85, 1.15]\n[[parameter]]\nname = "ev"\ntarget = "engine.translational.v"\n'
                     'scale = [0.85, 1.15]\n')
    out = tmp_path / "t.csv"
    rc, text = run("sweep", model, study, "-o", out, "--workers", "1")
    rows = read_csv(out)
    lateral = {int(r["design"]): float(r["cg_y_mm"]) for r in rows if r["case"] == "lateral"}
    passing = sum(y <= 12.0 for y in lateral.values())
    assert 0 < passing < 4  # the corners straddle the limit
    assert rc == 4 and f"{passing} of 4 designs meet every one" in text
    for r in rows:
        if r["case"] == "lateral":
            assert r["requirement"] == "cg y" or float(r["margin_relative"]) < (12.0 - float(r["cg_y_mm"])) / 12.0
            assert (r["case_pass"] == "true") == (float(r["cg_y_mm"]) <= 12.0)
        assert (r["design_pass"] == "true") == (lateral[int(r["design"])] <= 12.0)
    assert {r["tv"] for r in rows} == {"0.85", "1.15"}


BAD = [
    ('[study]\nmethod = "lhs"\n', "parameter: required key is missing"),
    ('[study]\nmethod = "lhs"\nsamples = 5\n[[parameter]]\nname = "a"\ntarget = "engin.translational.w"\nscale = [0.9, 1.1]\n',
     "parameter 'a' target: 'engin.translational.w': no mount 'engin' (did you mean 'engine'?)"),
    ('[study]\nmethod = "lhs"\nsamples = 5\n[[parameter]]\nname = "a"\ntarget = "engine.translational.w"\noffset = [0.9, 1.1]\n',
     "parameter 'a': target 'engine.translational.w' takes `scale = [low, high]`, not `offset`"),
    ('[study]\nmethod = "lhs"\nsamples = 5\n[[parameter]]\nname = "a"\ntarget = "engine.translational.w"\nscale = [1.1, 0.9]\n',
     "parameter 'a' scale: the low bound must be below the high one: [1.1, 0.9]"),
    ('[study]\nmethod = "lhs"\nsamples = 0\n[[parameter]]\nname = "a"\ntarget = "loads"\nscale = [0.9, 1.1]\n',
     "study.samples: must be a positive whole number, got 0"),
    ('[study]\nmethod = "sobol"\n[[parameter]]\nname = "a"\ntarget = "loads"\nscale = [0.9, 1.1]\n',
     "study.method: must be one of 'grid', 'lhs', 'random', 'corners', got 'sobol'"),
    ('[study]\nmethod = "corners"\nsede = 3\n[[parameter]]\nname = "a"\ntarget = "loads"\nscale = [0.9, 1.1]\n',
     "study.sede: unknown key (did you mean 'seed'?)"),
    ('[study]\nmethod = "corners"\n[[parameter]]\nname = "a"\ntarget = "load_case.nope"\nscale = [0.9, 1.1]\n',
     "parameter 'a' target: 'load_case.nope': no load case 'nope'"),
    ('[study]\nmethod = "corners"\n[[parameter]]\nname = "a"\ntarget = "engine.position.q"\noffset = [-1, 1]\n',
     "parameter 'a' target: 'engine.position.q': position is along x, y, z, not 'q'"),
    ('[study]\nmethod = "corners"\n[[parameter]]\nname = "a"\ntarget = "loads"\nscale = [0.9, 1.1]\n'
     '[[parameter]]\nname = "b"\ntarget = "loads"\nscale = [0.9, 1.1]\n',
     "parameter 'b' target: 'loads' is already varied by parameter 'a'"),
    ('[study]\nmethod = "corners"\n[[parameter]]\nname = "Fz_N"\ntarget = "loads"\nscale = [0.9, 1.1]\n',
     "parameter[0].name: 'Fz_N' is a column of the result table already"),
    ('[study]\nmethod = "corners"\n[[parameter]]\nname = "a"\ntarget = "loads"\nscale = [0.9, 1.1]\n'
     '[objective]\nmaximize = "happiness"\n',
     "objective.maximize: must be one of min_decoupling_percent"),
    ('[study]\nmethod = "corners"\n[[parameter]]\nname = "a"\ntarget = "loads"\nscale = [0.9, 1.1]\n'
     '[[constraint]]\nquantity = "mount_travel_mm"\nmount = "engine"\ndirection = "q"\nmax = 9\n',
     "constraint[0].direction: must be one of 'u', 'v', 'w', got 'q'"),
    ('[study]\nmethod = "corners"\n[[parameter]]\nname = "a"\ntarget = "loads"\nscale = [0.9, 1.1]\n'
     '[requirements]\ntravel = [{ mount = "engine", direction = "w", min = 3, max = 1 }]\n',
     "requirements.travel[0].min: must be below max: min 3, max 1"),
]


@pytest.mark.parametrize("text, message", BAD, ids=[b[1][:40] for b in BAD])
def test_a_bad_study_is_one_line_naming_the_file_the_key_and_the_value(tmp_path, paper, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ModelError) as exc:
        parse_study(text, paper, str(path))
    assert str(exc.value).startswith(f"{path}: ") and message in str(exc.value), str(exc.value)
    assert "\n" not in str(exc.value)


def test_a_bad_study_exits_2_with_one_line_and_no_traceback(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(BAD[1][0])
    rc, out, err = pms("sweep", PAPER_MODEL, path)
    assert rc == 2 and err.count("\n") == 1 and BAD[1][1] in err and str(path) in err
    path.write_text(BAD[1][0].replace("engin.", "torque_strut/mount1."))
    rc, out, err = pms("sweep", PAPER_MODEL, path, "--strut", "simplified")
    assert rc == 2 and "has no mount 'torque_strut/mount1'" in err and err.count("\n") == 1


def test_a_bad_requirement_in_the_model_is_one_line(tmp_path):
    text = PAPER_MODEL.read_text() + '\n[requirements]\ntravel = [{ mount = "engin", direction = "w", max = 8.0 }]\n'
    with pytest.raises(ModelError, match=r"^m.toml: requirements.travel\[0\].mount: no mount 'engin' "
                                         r"\(did you mean 'engine'\?\)$"):
        parse_model(text, "m.toml")
    no_inertia = PAPER_MODEL.read_text().replace("inertia = [1.8, 1.3, 1.9, 0.0, 0.0, 0.0]\ninertia_assumed = true\n", "")
    with pytest.raises(ModelError, match=r"requirements.frequency\[0\]: the modes need powertrain.inertia"):
        parse_model(no_inertia + '\n[requirements]\nfrequency = [{ mode = 1, min = 5 }]\n', "m.toml")


def test_grid_and_corners_sample_every_combination(paper):
    st = parse_study('[study]\nmethod = "grid"\nlevels = 3\n[[parameter]]\nname = "a"\ntarget = "loads"\n'
                     'scale = [0.8, 1.2]\n[[parameter]]\nname = "b"\ntarget = "engine.position.x"\noffset = [-2, 2]\n'
                     'levels = 2\n', paper)
    assert designs(st).tolist() == [[0.8, -2], [0.8, 2], [1.0, -2], [1.0, 2], [1.2, -2], [1.2, 2]]
    st = parse_study('[study]\nmethod = "corners"\n' + "".join(
        f'[[parameter]]\nname = "p{i}"\ntarget = "engine.translational.{d}"\nscale = [0.9, 1.1]\n'
        for i, d in enumerate("uvw")), paper)
    v = designs(st)
    assert len(v) == 8 and {tuple(r) for r in v.tolist()} == {(a, b, c) for a in (0.9, 1.1) for b in (0.9, 1.1)
                                                             for c in (0.9, 1.1)}


def test_the_written_model_reads_back_to_the_same_answers(tmp_path):
    for path in sorted((ROOT / "models").glob("*.toml")):
        m = read_model(path)
        back = parse_model(model_toml(m), str(tmp_path / "x.toml"))
        a, b = analyse(m), analyse(back)
        for ca, cb in zip(a.cases, b.cases):
            assert ca.cg_translation_mm == pytest.approx(cb.cg_translation_mm, abs=1e-12)
            assert np.ravel([m.force_N for m in ca.mounts]) == pytest.approx(np.ravel([m.force_N for m in cb.mounts]),
                                                                            abs=1e-9)


OPT = '''[study]
seed = 3

[[parameter]]
name = "el_w"
target = "engine_left.translational.w"
scale = [0.7, 1.3]

[[parameter]]
name = "tr_v"
target = "trans_right.translational.v"
scale = [0.7, 1.3]

[objective]
maximize = "min_decoupling_percent"

[[constraint]]
quantity = "frequency_Hz"
mode = 1
min = 6.0

[[constraint]]
quantity = "mount_travel_mm"
mount = "engine_left"
direction = "w"
max = 10.0
'''


def test_pms_optimize_reports_values_of_the_edited_model(tmp_path):
    import json

    model_path = ROOT / "models" / "longitudinal_4mount.toml"
    study = tmp_path / "opt.toml"
    study.write_text(OPT)
    written = tmp_path / "best.toml"
    rc, out = run("optimize", model_path, study, "--format", "json", "--generations", 4, "--popsize", 5,
                  "--workers", "1", "--write-model", written)
    d = json.loads(out)
    assert rc == 0 and set(d) >= {"parameters", "objective", "constraints", "converged"}
    assert isinstance(d["converged"], bool) and d["feasible"]
    assert 0.7 <= d["parameters"]["el_w"] <= 1.3 and 0.7 <= d["parameters"]["tr_v"] <= 1.3
    model = read_model(model_path)
    st = parse_study(OPT, model, sampled=False)
    edited = apply_design(model, st.parameters, [d["parameters"]["el_w"], d["parameters"]["tr_v"]])
    system = analyse(edited)
    modes = operating_modes(system, [None])[0]
    assert d["objective"]["name"] == "min_decoupling_percent"
    assert d["objective"]["value"] == pytest.approx(min(modes.decoupling_percent), rel=1e-12)
    assert d["objective"]["value"] > d["objective"]["before"]  # it improved on the model as given
    f1, travel = d["constraints"]
    assert f1["quantity"] == "frequency_Hz" and f1["value"] == pytest.approx(modes.frequencies_Hz[0], rel=1e-12)
    assert f1["margin"] == pytest.approx(f1["value"] - 6.0) and f1["satisfied"]
    worst = max(abs(c.mount("engine_left").deflection_mm[2]) for c in system.cases)
    assert travel["value"] == pytest.approx(worst, rel=1e-12) and travel["margin"] == pytest.approx(10.0 - worst)
    again = operating_modes(analyse(read_model(written)), [None])[0]  # the written model re-checks
    assert again.decoupling_percent == pytest.approx(modes.decoupling_percent, rel=1e-9)


def test_a_case_that_does_not_converge_says_so_in_the_table(tmp_path):
    model_path = ROOT / "models" / "transverse_3mount_inclined.toml"
    study = tmp_path / "s.toml"
    study.write_text('[study]\nmethod = "grid"\nlevels = 2\n[[parameter]]\nname = "rev"\n'
                     'target = "load_case.reverse_max"\nscale = [0.5, 1.5]\n')
    out = tmp_path / "t.csv"
    rc, text = run("sweep", model_path, study, "-o", out, "--kinematics", "exact", "--workers", "1")
    assert rc == 3 and "Converged: 17 of 18 cases" in text
    rows = [r for r in read_csv(out) if r["case"] == "reverse_max"]
    assert {(r["design"], r["converged"]) for r in rows} == {("0", "true"), ("1", "false")}
    failed = [r for r in rows if r["design"] == "1"]
    assert float(failed[0]["max_residual"]) > 1e-6  # its own residual says why (the strut snaps through)
    assert all(r["case_pass"] == "false" for r in failed) if "case_pass" in failed[0] else True


def test_every_case_of_a_large_batch_has_its_own_time_budget(monkeypatch):
    """A clock that jumps a second per reading: a batch-wide limit of MAX_SOLVE_SECONDS would
    stop the whole batch after a few iterations; per-case budgets share each second among the
    cases still iterating."""
    import pms_analytic.statics.newton as solver
    from pms_analytic.statics.analysis import case_kinematics
    from pms_analytic.statics.assembly import assemble
    from pms_analytic.model.model import LoadCase

    paper = read_model(PAPER_MODEL)
    asm = assemble(paper)
    cases = [LoadCase(f"c{i}", c.force * (0.5 + i / 200), c.moment * (0.5 + i / 200))
             for i, c in enumerate(paper.load_cases * 20)]
    kin = case_kinematics(asm, cases)
    ticks = iter(range(10**6))
    monkeypatch.setattr(solver.time, "perf_counter", lambda: float(next(ticks)))
    outs = solver.newton(kin, np.zeros((len(cases), asm.n)))
    assert all(o.converged for o in outs)
    late = solver.newton(kin, np.zeros((len(cases), asm.n)), deadline=float(next(ticks)) + 3.0)
    assert not any(o.converged for o in late) and "time limit" in late[0].message  # an explicit deadline holds


def test_the_table_joined_while_the_chunks_arrive_is_the_table_joined_at_the_end(tmp_path):
    """parts.TableJoin: chunks that finish out of order are written in design order as soon as
    the ones before them are there; the file is byte for byte the end-of-run join's, and an
    aborted join leaves no temporary file behind."""
    from pms.studies.parts import TableJoin, assemble_table

    study = tmp_path / "s.toml"
    study.write_text(EVERYTHING.format(n=10, seed=5))
    part = tmp_path / "p.parquet"
    rc, _ = run("sweep", PAPER_MODEL, study, "-o", part, "--chunk", 2, "--workers", "1", "--limit", 8)
    parts = tmp_path / "p.parquet.parts"
    assert rc == 5 and len(list(parts.glob("chunk-*.parquet"))) == 4  # unfinished: chunks 0..3 kept for a resume
    for suffix in (".parquet", ".csv"):
        at_end, streamed = tmp_path / f"end{suffix}", tmp_path / f"streamed{suffix}"
        assemble_table(parts, 4, str(at_end))
        join = TableJoin(parts, 4, str(streamed))
        for arrived in ({2}, {2, 1}, {2, 1, 0}, {0, 1, 2, 3}):
            join.add(arrived)
            assert join.next == min(set(range(5)) - arrived)
        join.finish()
        assert streamed.read_bytes() == at_end.read_bytes()
    join = TableJoin(parts, 4, str(tmp_path / "dropped.parquet"))
    join.add({0, 1})
    join.abort()
    assert not list(tmp_path.glob("*dropped*"))


def test_a_sweep_on_worker_processes_keeps_numba_out_of_the_main_process(tmp_path):
    """The compiled kernels are warmed up on a worker, not in the main process (numba and the
    loaded kernels cost it about 150 MB resident)."""
    import subprocess
    import sys

    study = tmp_path / "s.toml"
    study.write_text(EVERYTHING.format(n=8, seed=2))
    code = ("import sys; from pms.cli.main import main; rc = main(sys.argv[1:]); "
            "print('numba imported' if 'numba' in sys.modules else 'no numba'); sys.exit(rc)")
    done = subprocess.run([sys.executable, "-c", code, "sweep", str(PAPER_MODEL), str(study), "-o",
                           str(tmp_path / "t.parquet"), "--chunk", "2", "--workers", "2", "--engine", "compiled"],
                          capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().endswith("no numba")
    assert (tmp_path / "t.parquet").stat().st_size > 0
