"""``pms sweep``: every design of a study solved for every load case, streamed to a table.

    pms sweep MODEL STUDY [-o TABLE.csv|TABLE.parquet] [--workers N] [--scheduler ADDRESS]
              [--kinematics paper|exact] [--strut generic|simplified] [--rotational ...]
              [--chunk N] [--resume] [--limit N] [--max-designs N] [--figure FILE.png]
              [--summary FILE.xlsx]

The designs are drawn chunk by chunk (``study.Designs``: never all at once) and each chunk
is solved in one batch on a local process (``--workers``, default every core) or on a Dask
cluster (``--scheduler tcp://HOST:PORT``).  The chunk size (``--chunk``, or the study's
``[study] chunk``, or ``chunk_size``) is chosen from the measured solve time per design so
that a chunk takes at least ten times a task's round trip; it is kept in the manifest, so a
resumed run cuts the same chunks.  With ``-o`` each finished chunk is written at once to
``TABLE.parts/`` (atomically) and entered, with its checksums, in ``TABLE.parts/manifest.json``;
when every chunk is there they are joined into TABLE in design order and the folder is
removed.  ``TABLE.lock`` (the owner's pid, an advisory lock) keeps a second run off the same
table.  An interrupted run (Ctrl-C, SIGTERM, SIGHUP, a kill, ``--limit``, a worker fault)
keeps its finished chunks; ``--resume`` checks the inputs against the manifest (naming what
changed), verifies every chunk's checksum (solving again, and saying so, what fails) and
solves only the others; ``--resume`` after an interruption before the first chunk simply
solves every chunk.

The summary (standard output): converged rows, the pass rate against the requirements (the
model's ``[requirements]`` and the study's), per output the min, percentiles and max over the
designs; ``--figure`` draws histograms and scatter against each parameter; ``--summary
FILE.xlsx`` writes the summary as a spreadsheet too (``pms.report.spreadsheet.sweep_sheets``).

Exit status: 0 every case of every design converged and met every requirement (or none was
set); 3 some case did not converge (its rows say converged false); 4 every case converged but
some design fails a requirement; 5 not finished (``--limit``, or the workers failed: the
finished chunks are kept, ``--resume`` goes on); 2 bad input; 130 interrupted (finished
chunks kept).
"""

from __future__ import annotations

import argparse
import functools
import sys
from collections.abc import Callable
from typing import NoReturn

import numpy as np

from pms.studies.run import MAX_DESIGNS, SweepInterrupted, SweepResult, run_sweep

__all__ = ["add_command", "cmd_sweep"]

EXIT_OK, EXIT_USAGE, EXIT_NOT_CONVERGED, EXIT_REQUIREMENT, EXIT_UNFINISHED, EXIT_INTERRUPTED = 0, 2, 3, 4, 5, 130


def add_command(sub: argparse._SubParsersAction) -> None:
    """Register ``pms sweep`` on the ``pms`` parser's subparsers ``sub``."""
    from pms.cli.arguments import add_engine, add_model, add_option, count

    p = sub.add_parser("sweep", help="solve every design of a study (grid, LHS, random, tolerance corners)")
    add_model(p, cases=False)  # MODEL, --strut, --rotational
    p.add_argument("study", help="study file (TOML, docs/study-format.md)")
    add_option(p, "kinematics")
    add_engine(p)
    p.add_argument("-o", "--output", metavar="TABLE", help="the result table: TABLE.csv or TABLE.parquet")
    p.add_argument("--workers", type=count, default=None, metavar="N",
                   help="local processes (default: every core, and a sweep estimated under 2 s runs in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run the chunks on this Dask scheduler (tcp://HOST:PORT)")
    p.add_argument("--chunk", type=count, default=None, metavar="N", help="designs per chunk")
    p.add_argument("--resume", action="store_true", help="go on with an interrupted sweep into the same -o TABLE")
    p.add_argument("--limit", type=count, default=None, metavar="N",
                   help="solve only the chunks that hold the first N designs (the rest stays for --resume)")
    p.add_argument("--max-designs", type=count, default=MAX_DESIGNS, metavar="N",
                   help=f"refuse a study of more designs than this (default {MAX_DESIGNS:.0e})")
    p.add_argument("--figure", metavar="FILE.png", help="histograms and scatter against each parameter")
    p.add_argument("--summary", metavar="FILE.xlsx",
                   help="also write the summary as a spreadsheet: the run, the parameters, the pass count per "
                        "requirement and per output its min, percentiles and max (units in the header)")
    p.set_defaults(func=functools.partial(cmd_sweep, fail=p.error))


def cmd_sweep(args: argparse.Namespace, fail: Callable[[str], NoReturn]) -> int:
    """``pms sweep``; returns the exit status (``fail``: a usage error, exit 2)."""
    if args.summary is not None and not args.summary.lower().endswith(".xlsx"):
        fail(f"argument --summary: {args.summary!r}: a spreadsheet's name ends in .xlsx")
    from pms_analytic.model.reader import read_model
    from pms_analytic.model.study import read_study

    from pms.cli.arguments import options_from
    from pms.files import check_output, model_inputs

    model = read_model(args.model)
    study = read_study(args.study, model)
    inputs = model_inputs(args.model, args.study)
    for extra in (args.figure, args.summary):
        if extra:
            check_output(extra, inputs + ([args.output] if args.output else []))
    try:
        res = run_sweep(model, study, options_from(args), executor=args.scheduler or args.workers, out=args.output,
                        resume=args.resume, chunk=args.chunk, limit=args.limit, max_designs=args.max_designs,
                        keep_table=False)
    except SweepInterrupted as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_INTERRUPTED
    if res.error is not None:
        where = (f"; the {res.chunks_done} finished chunks of {res.chunks} are in {args.output}.parts: continue with "
                 "--resume" if args.output else f" after {res.chunks_done} of {res.chunks} chunks")
        print(f"error: {res.error}{where}", file=sys.stderr)
        return EXIT_UNFINISHED
    text = res.summary_text()
    if res.path is not None:
        text += f"\nTable: {args.output} ({res.rows} rows)\n"
    elif not res.finished:
        text += (f"\nNot finished: {res.chunks_done} of {res.chunks} chunks ({res.summary.designs} of {res.designs} "
                 f"designs) solved (--limit {args.limit}); " +
                 (f"no table is written until every chunk is: continue with --resume -o {args.output}\n"
                  if args.output else "without -o nothing is kept\n"))
    if args.figure:
        _figure(res, model.name, args.figure, inputs)
    if args.summary:
        from pms.files import emit
        from pms.report.spreadsheet import sweep_sheets, workbook

        emit(workbook(sweep_sheets(res.summary, res.study, res.options, res.designs, res.cases)), args.summary, inputs)
    sys.stdout.write(text)
    if not res.finished:
        print(f"error: not finished: {res.chunks_done} of {res.chunks} chunks solved (--limit {args.limit}); no table "
              "was written" + (f": continue with --resume -o {args.output}" if args.output else ""), file=sys.stderr)
        return EXIT_UNFINISHED
    if res.failed_rows:
        return EXIT_NOT_CONVERGED
    if res.requirements_met is False:
        return EXIT_REQUIREMENT
    return EXIT_OK


def _figure(res: SweepResult, name: str, path: str, inputs: list[str]) -> None:
    """``--figure``: histograms and scatter of the sampled designs against each parameter."""
    from pms.files import emit
    from pms.plots import sweep_figure

    s, study = res.summary, res.study
    sv = np.concatenate(s.sample_values) if s.sample_values else np.zeros((0, len(study.parameters)))
    sm = np.concatenate(s.sample_metrics) if s.sample_metrics else np.zeros((0, len(s.metric_names)))
    emit(sweep_figure(study.names, sv, s.metric_names, sm, f"{name}: {res.designs} designs ({study.method})"), path,
         inputs)
