"""The public Python API (``import pms``): every name of ``__all__`` resolves; ``run_sweep``
gives the table ``pms sweep`` writes, resumes an interrupted sweep and runs on a Dask
cluster; ``optimize`` gives what ``pms optimize`` reports; the API page builds."""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys

import numpy as np
import pytest

import pms
from pms.cli.main import main
from tests.conftest import PAPER_MODEL, ROOT

STUDY = '''[study]
method = "random"
samples = 7
seed = 3

[[parameter]]
name = "ekw"
target = "engine.translational.w"
scale = [0.85, 1.15]

[[parameter]]
name = "ez"
target = "engine.position.z"
offset = [-8.0, 8.0]

[[parameter]]
name = "tw"
target = "transmission.orientation.w"
angle = [-12.0, 12.0]

[requirements]
travel = [{ mount = "engine", direction = "w", min = -7.0, max = 8.0 }]
'''

OPTIMISE = '''[study]
seed = 2

[[parameter]]
name = "el_w"
target = "engine_left.translational.w"
scale = [0.7, 1.3]

[objective]
maximize = "min_decoupling_percent"

[[constraint]]
quantity = "mount_travel_mm"
mount = "engine_left"
direction = "w"
max = 10.0
'''
FOUR_MOUNT = ROOT / "models" / "longitudinal_4mount.toml"


def run(*args) -> tuple[int, str]:
    """``pms`` in this process: (exit status, standard output)."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = main([str(a) for a in args])
    return rc, out.getvalue()


@pytest.fixture
def study(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(STUDY)
    return path


@pytest.fixture
def cli_table(tmp_path, study):
    """The table of ``pms sweep`` (Parquet, 3 designs per chunk, in this process)."""
    path = tmp_path / "cli.parquet"
    rc, _ = run("sweep", PAPER_MODEL, study, "-o", path, "--chunk", 3, "--workers", 1)
    assert rc == 4  # some designs break the travel requirement: the exit status says so
    return path.read_bytes()


def test_every_public_name_resolves_and_is_documented():
    assert 15 <= len(pms.__all__) <= 25 and len(set(pms.__all__)) == len(pms.__all__)
    assert set(pms.__all__) == set(pms._WHERE)  # every name listed is one the package knows where to find
    for name in pms.__all__:
        obj = getattr(pms, name)
        assert obj.__doc__ and obj.__doc__.strip(), name
        assert name in dir(pms)
    with pytest.raises(AttributeError):
        pms.no_such_name  # noqa: B018


def test_import_pms_loads_no_heavy_module():
    code = ("import sys\nimport pms\n"
            "print(' '.join(m for m in ('numba', 'mujoco', 'scipy', 'dask', 'distributed', 'pyarrow', 'matplotlib', "
            "'pms_analytic.statics.analysis') if m in sys.modules))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert p.returncode == 0 and p.stdout.strip() == "", p.stdout + p.stderr


def test_run_sweep_writes_the_table_pms_sweep_writes(tmp_path, study, cli_table):
    out = tmp_path / "api.parquet"
    res = pms.run_sweep(PAPER_MODEL, study, pms.Options(engine="compiled"), executor=1, out=out, chunk=3)
    assert res.finished and res.path == str(out) and res.table is None and res.error is None
    assert out.read_bytes() == cli_table  # bit for bit
    assert (res.designs, res.cases, res.chunks, res.chunks_done) == (7, 6, 3, 3)
    assert res.rows == 7 * 6 * 4 and res.failed_rows == 0 and res.converged_designs == 7
    assert res.requirements_met is False and 0 < res.passed_designs < 7
    import pyarrow.parquet as pq

    t = pq.read_table(out)
    assert res.passed_designs == len(set(np.asarray(t["design"])[np.asarray(t["design_pass"])]))
    assert res.summary_text().startswith("Sweep: 7 designs x 6 load cases (random, seed 3)")


def test_run_sweep_without_out_keeps_the_same_table_in_memory(study, cli_table):
    import pyarrow as pa
    import pyarrow.parquet as pq

    model = pms.read_model(PAPER_MODEL)
    res = pms.run_sweep(model, pms.read_study(study, model), pms.Options(engine="compiled"), executor=1, chunk=3)
    assert res.finished and res.path is None
    written = pq.read_table(pa.BufferReader(cli_table))
    assert res.table.num_rows == written.num_rows == 7 * 24
    assert res.table.column_names == written.column_names
    for name in res.table.column_names:
        assert res.table[name].to_pylist() == written[name].to_pylist(), name


def test_run_sweep_resumes_an_interrupted_sweep_to_the_uninterrupted_table(tmp_path, study, cli_table):
    out = tmp_path / "part.parquet"
    first = pms.run_sweep(PAPER_MODEL, study, pms.Options(engine="compiled"), executor=1, out=out, chunk=3, limit=4)
    assert first.status == "unfinished" and first.chunks_done == 2 and first.path is None and not out.exists()
    assert sorted(p.name for p in (tmp_path / "part.parquet.parts").glob("*.parquet")) == \
        ["chunk-000000.parquet", "chunk-000001.parquet"]
    with pytest.raises(pms.ModelError, match="continue it with --resume"):
        pms.run_sweep(PAPER_MODEL, study, pms.Options(engine="compiled"), executor=1, out=out, chunk=3)
    rest = pms.run_sweep(PAPER_MODEL, study, pms.Options(engine="compiled"), executor=1, out=out, resume=True)
    assert rest.finished and rest.chunk == 3  # the interrupted run's chunks, kept in its manifest
    assert out.read_bytes() == cli_table and not (tmp_path / "part.parquet.parts").exists()
    assert rest.summary.designs == 7  # the kept chunks counted once, the others solved


def test_run_sweep_on_a_dask_cluster_gives_the_same_table(tmp_path, study, cli_table):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) \
            as cluster, distributed.Client(cluster) as client:
        out = tmp_path / "dask.parquet"
        res = pms.run_sweep(PAPER_MODEL, study, pms.Options(engine="compiled"), executor=client, out=out, chunk=3)
        assert client.status == "running"  # the caller's client is left open
        by_address = pms.run_sweep(PAPER_MODEL, study, pms.Options(engine="compiled"),
                                   executor=cluster.scheduler_address, chunk=3)
    assert res.finished and out.read_bytes() == cli_table
    assert by_address.finished and by_address.table.num_rows == 7 * 24


def test_run_sweep_refuses_bad_input_in_one_line(tmp_path, study):
    with pytest.raises(pms.ModelError, match=r"\.csv or \.parquet"):
        pms.run_sweep(PAPER_MODEL, study, out=tmp_path / "t.txt")
    with pytest.raises(pms.ModelError, match="needs -o TABLE"):
        pms.run_sweep(PAPER_MODEL, study, resume=True)
    with pytest.raises(pms.ModelError, match="not a Dask scheduler address"):
        pms.run_sweep(PAPER_MODEL, study, executor="localhost:8786")
    with pytest.raises(pms.ModelError, match="over the limit of 5 designs"):
        pms.run_sweep(PAPER_MODEL, study, max_designs=5)


def test_optimize_returns_what_pms_optimize_reports(tmp_path):
    study = tmp_path / "o.toml"
    study.write_text(OPTIMISE)
    rc, text = run("optimize", FOUR_MOUNT, study, "--format", "json", "--generations", 3, "--popsize", 4,
                   "--workers", 1, "--engine", "numpy")
    d = json.loads(text)
    res = pms.optimize(FOUR_MOUNT, study, pms.Options(engine="numpy"), executor=1, generations=3, popsize=4)
    assert isinstance(res, pms.OptimizeResult)
    assert res.parameters == d["parameters"] and res.as_dict() == d
    assert rc == (0 if res.feasible else 4) and res.after.converged
    # the reported objective is that of the edited model, re-solved as pms modes solves it
    modes = pms.operating_modes(pms.analyse(res.after.model), [None])[0]
    assert res.after.objective == pytest.approx(min(modes.decoupling_percent), rel=1e-12)
    assert res.after.objective >= res.before.objective  # the search kept the model as given or improved on it


def test_optimize_needs_an_objective(tmp_path):
    study = tmp_path / "o.toml"
    study.write_text(OPTIMISE.split("[objective]")[0])
    with pytest.raises(pms.ModelError, match="objective: required"):
        pms.optimize(FOUR_MOUNT, study)


def test_the_api_page_builds_without_warnings(tmp_path):
    import importlib.util

    if importlib.util.find_spec("mkdocs") is None or importlib.util.find_spec("mkdocstrings") is None:
        pytest.skip("mkdocs and mkdocstrings are not installed (pip install '.[docs]'; CI installs them)")
    p = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")], capture_output=True,
                       text=True, cwd=ROOT, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    page = (tmp_path / "site" / "api" / "index.html").read_text(encoding="utf-8")
    for name in pms.__all__:
        assert name in page, name
