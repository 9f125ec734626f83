"""A sweep: designs in chunks, each chunk solved in one batch into a table (Arrow) and the
per-design numbers that the summary and the optimiser need.

The table's layout (docs/study-format.md): a leading ``design`` column, one column per
parameter, then the columns of ``pms solve --format csv`` (``output.CSV_COLUMNS``) in their
order, one row per design, load case and mount; then ``static_converged``; with
requirements ``requirement`` (the governing one for that case), ``margin`` (in its unit),
``margin_relative``, ``case_pass`` and ``design_pass``; with modes ``mode<j>_Hz``,
``mode<j>_dominant`` and ``mode<j>_decoupling_percent`` for j = 1..6 (the design's, on
each of its rows), and where the model has frequency-dependent laws ``mode<j>_dynamic_Hz``
and ``mode<j>_damping_ratio`` (the modes at their own frequency).

A chunk's result travels from its worker as buffers: the table already encoded as Parquet
(``ChunkOutput.table``, bytes, with its SHA-256) and the per-design numbers as numpy arrays,
never as pickled Python objects per row.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace
from collections.abc import Sequence

import numpy as np

from pms_analytic.linear.modal_energy import dynamic_modes
from pms_analytic.model.design import apply_design, has_frequency_dependent
from pms_analytic.statics.analysis import analyse
from pms_analytic.statics.batch import DesignResults, solve_designs, warm_up
from pms_analytic.model.model import Model
from pms_analytic.linear.modes import COORDINATES
from pms_analytic.model.options import Options
from pms_analytic.model.output import CSV_COLUMNS, FLAGS
from pms_analytic.model.requirements import CaseQuantities, Check, Requirement, RowVerdict, check, verdict
from pms_analytic.model.study import DESIGN_COLUMN, RESERVED, Parameter

from pms.studies.metrics import DESIGN_METRICS, design_metrics
from pms.studies.summary import summary_notes  # the summary's footnotes, named here as before

__all__ = ["DESIGN_METRICS", "ChunkJob", "ChunkOutput", "case_quantities", "chunk_table", "parquet_bytes", "evaluate",
           "own_frequency_modes", "run_chunk", "solve_study_designs", "summary_notes", "warm_up_chunk"]

@dataclass(frozen=True)
class ChunkJob:
    """One chunk of a sweep, everything a worker needs (picklable).

    Attributes:
        index: the chunk's number.
        model: the model (SI).
        options: the analysis options.
        parameters: the study's parameters.
        values: (Dc, P) the chunk's designs.
        start: the number of its first design.
        with_modes: compute the modes of every design.
        requirements: the model's and the study's requirements.
    """

    index: int
    model: Model
    options: Options
    parameters: tuple[Parameter, ...]
    values: np.ndarray
    start: int
    with_modes: bool
    requirements: tuple[Requirement, ...]


@dataclass
class ChunkOutput:
    """What a worker returns for a chunk.

    Attributes:
        index: the chunk's number.
        table: the chunk's rows in the sweep's layout, encoded as a Parquet file (bytes).
        table_sha256: the SHA-256 of ``table`` (hex), kept in the sweep's manifest.
        metrics: (Dc, len(DESIGN_METRICS)) per-design numbers (NaN where not computed).
        required: (Dc, len(requirements)) each requirement's governing value per design, in
            its field unit (mm, deg, N, Hz, %).
        satisfied: (Dc, len(requirements)) each requirement holds for the design.
        design_pass: (Dc,) every requirement holds and every case converged.
        converged: (Dc,) every case of the design converged (and its static step).
        rows_not_converged: how many (design, case) rows did not converge.
    """

    index: int
    table: bytes
    table_sha256: str
    metrics: np.ndarray
    required: np.ndarray
    satisfied: np.ndarray
    design_pass: np.ndarray
    converged: np.ndarray
    rows_not_converged: int


def case_quantities(res: DesignResults) -> CaseQuantities:
    """The per-case quantities of the requirements, from the results (SI)."""
    return CaseQuantities(res.cases, res.mounts, res.cg_m, res.cg_rad, res.deflection_m, res.force_N,
                          res.converged)


def _dictionary(indices: np.ndarray, names: Sequence[str]):
    import pyarrow as pa

    return pa.DictionaryArray.from_arrays(pa.array(np.asarray(indices, dtype=np.int32)), pa.array(list(names)))


def chunk_table(res: DesignResults, parameters: Sequence[Parameter], values: np.ndarray, start: int,
                row_verdict: RowVerdict | None):
    """The chunk's rows as a pyarrow Table (the layout of the module docstring)."""
    import pyarrow as pa

    D, K = res.converged.shape
    nc = len(res.mounts)
    per_case = K * nc

    def case_col(a: np.ndarray) -> np.ndarray:  # (D, K) -> one value per row
        return np.repeat(np.asarray(a).reshape(D * K), nc)

    def design_col(a: np.ndarray) -> np.ndarray:  # (D,) -> one value per row
        return np.repeat(np.asarray(a).reshape(D), per_case)

    cols: dict[str, object] = {DESIGN_COLUMN: design_col(start + np.arange(D))}
    for j, p in enumerate(parameters):
        cols[p.name] = design_col(values[:, j])
    cols["case"] = _dictionary(np.tile(np.repeat(np.arange(K), nc), D), res.cases)
    cols["converged"] = case_col(res.converged)
    cols["iterations"] = case_col(res.iterations).astype(np.int64)
    cols["max_residual"] = case_col(res.max_residual)
    for i, name in enumerate(("cg_x_mm", "cg_y_mm", "cg_z_mm")):
        cols[name] = case_col(res.cg_mm[..., i])
    for i, name in enumerate(("cg_alpha_deg", "cg_beta_deg", "cg_gamma_deg")):
        cols[name] = case_col(res.cg_deg[..., i])
    cols["mount"] = _dictionary(np.tile(np.arange(nc), D * K), res.mounts)
    for block, names in ((res.deflection_mm, ("u_mm", "v_mm", "w_mm")), (res.rotation_deg, ("ru_deg", "rv_deg", "rw_deg")),
                         (res.force_N, ("Fx_N", "Fy_N", "Fz_N")), (res.moment_Nm, ("Mx_Nm", "My_Nm", "Mz_Nm")),
                         (res.range_t, ("range_u", "range_v", "range_w")),
                         (res.range_r, ("range_ru", "range_rv", "range_rw"))):
        for i, name in enumerate(names):
            v = block[..., i].reshape(-1)
            cols[name] = v.astype(np.int64) if block.dtype.kind == "i" else v
    for f in FLAGS:
        cols[f] = case_col(getattr(res, f))
    assert list(cols)[1 + len(parameters):] == CSV_COLUMNS
    cols["static_converged"] = design_col(res.static_converged)
    if row_verdict is not None:
        labels, idx = np.unique(row_verdict.governing.reshape(-1), return_inverse=True)  # sorted, as str sorts
        cols["requirement"] = _dictionary(np.repeat(idx, nc), labels.tolist())
        cols["margin"] = case_col(row_verdict.margin)
        cols["margin_relative"] = case_col(row_verdict.relative)
        cols["case_pass"] = case_col(row_verdict.case_pass)
        cols["design_pass"] = design_col(row_verdict.design_pass)
    if res.frequencies_Hz is not None and res.dominant is not None and res.decoupling_percent is not None:
        coords = [*COORDINATES, "none"]
        for j in range(6):
            cols[f"mode{j + 1}_Hz"] = design_col(res.frequencies_Hz[:, j])
            cols[f"mode{j + 1}_dominant"] = _dictionary(design_col(np.where(res.dominant[:, j] < 0, 6,
                                                                            res.dominant[:, j])), coords)
            cols[f"mode{j + 1}_decoupling_percent"] = design_col(res.decoupling_percent[:, j])
    if res.dynamic_Hz is not None and res.damping_ratio is not None:
        for j in range(6):
            cols[f"mode{j + 1}_dynamic_Hz"] = design_col(res.dynamic_Hz[:, j])
            cols[f"mode{j + 1}_damping_ratio"] = design_col(res.damping_ratio[:, j])
    assert set(list(cols)[1 + len(parameters) + len(CSV_COLUMNS):]) <= RESERVED  # the names a parameter may not take
    return pa.table(cols)


def parquet_options(schema) -> dict:
    """The Parquet writer's options for a sweep table of this (pyarrow) schema: dictionary
    encoding for the dictionary-typed columns only (case, mount, requirement, a mode's
    dominant coordinate).  The writer's default tries a dictionary on every column, which for
    the float columns (almost every value distinct) costs three quarters of the encoding and
    ends in a larger file (measured on 48,000 rows: 152 against 40 ms, 6.2 against 5.3 MB)."""
    import pyarrow as pa

    return {"use_dictionary": [f.name for f in schema if pa.types.is_dictionary(f.type)]}


def parquet_bytes(table) -> bytes:
    """A pyarrow Table encoded as a Parquet file, in memory (``parquet_options``)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, **parquet_options(table.schema))
    return sink.getvalue().to_pybytes()


def evaluate(res: DesignResults, requirements: Sequence[Requirement]) -> tuple[list[Check], RowVerdict | None]:
    """Every requirement checked on the results, and the verdict per design and case (None
    without requirements)."""
    if not requirements:
        return [], None
    try:
        checks = check(tuple(requirements), case_quantities(res), res.frequencies_Hz, res.decoupling_percent)
    except KeyError as exc:
        from pms_analytic.model.model import ModelError

        raise ModelError(f"requirement on mount {exc.args[0]!r}: the analysed system has no such mount (a strut's "
                         "mounts exist under --strut generic, its one mount under --strut simplified)") from None
    return checks, verdict(checks, res.converged & res.static_converged[:, None])


def own_frequency_modes(model: Model, options: Options, parameters: Sequence[Parameter], values: np.ndarray,
                        valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The modes at the stiffness of their own frequency of every design (``values`` (D, P)),
    each solved as the model edited by hand (``apply_design``, then
    ``modal_energy.dynamic_modes`` at its dead weight, as ``pms modes``): frequencies (D, 6)
    Hz, ascending, and modal damping ratios (D, 6); NaN for a design whose static step is not
    ``valid`` (D,) and for a mode whose iteration did not converge."""
    D = values.shape[0]
    hz, zeta = np.full((D, 6), np.nan), np.full((D, 6), np.nan)
    for d in np.flatnonzero(valid):
        dm = dynamic_modes(analyse(apply_design(model, parameters, values[d]), [], options=options))
        ok = np.array(dm.converged, dtype=bool)
        hz[d] = np.where(ok, dm.frequencies_Hz, np.nan)
        zeta[d] = np.where(ok, dm.damping_ratio, np.nan)
    return hz, zeta


def solve_study_designs(model: Model, options: Options, parameters: Sequence[Parameter], values: np.ndarray,
                        with_modes: bool = False) -> DesignResults:
    """``batch.solve_designs``; with ``with_modes`` on a model with frequency-dependent laws
    (tables, hydraulic, Maxwell), also every design's modes at their own frequency
    (``dynamic_Hz``, ``damping_ratio``: ``own_frequency_modes``)."""
    res = solve_designs(model, options, parameters, values, with_modes)
    if with_modes and has_frequency_dependent(model):
        values = np.asarray(values, dtype=float).reshape(res.converged.shape[0], -1)
        hz, zeta = own_frequency_modes(model, options, parameters, values, res.static_converged)
        res = replace(res, dynamic_Hz=hz, damping_ratio=zeta)
    return res


def run_chunk(job: ChunkJob) -> ChunkOutput:
    """Solve one chunk and build its table and per-design numbers (a worker's whole job)."""
    res = solve_study_designs(job.model, job.options, job.parameters, job.values, job.with_modes)
    checks, rv = evaluate(res, job.requirements)
    D = job.values.shape[0]
    required = np.full((D, len(checks)), np.nan)
    satisfied = np.ones((D, len(checks)), dtype=bool)
    for i, c in enumerate(checks):
        m, v, _ = c.worst()
        required[:, i] = c.requirement.in_unit(v)  # the summary's figures: in the field's unit
        satisfied[:, i] = c.satisfied.all(axis=1)
    converged = res.static_converged & (res.converged.all(axis=1) if res.converged.size else True)
    design_pass = rv.design_pass & converged if rv is not None else converged
    table = parquet_bytes(chunk_table(res, job.parameters, job.values, job.start, rv))
    metrics = design_metrics(case_quantities(res), res.frequencies_Hz, res.decoupling_percent, res.dynamic_Hz,
                             res.damping_ratio)
    return ChunkOutput(job.index, table, hashlib.sha256(table).hexdigest(), metrics, required, satisfied,
                       design_pass, converged, int((~res.converged).sum()))


def warm_up_chunk(job: ChunkJob) -> None:
    """``batch.warm_up`` on the chunk's model, options and first design: run alone on one
    worker before the other workers start, it compiles the compiled engine's kernels (or loads
    them from the disk cache), so that the others load them from the cache instead of each
    compiling them."""
    warm_up(job.model, job.options, job.parameters, job.values[:1])
