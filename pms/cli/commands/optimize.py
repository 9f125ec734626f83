"""``pms optimize``: the study's parameters within their bounds, for its objective, under its
constraints.

    pms optimize MODEL STUDY [--kinematics ...] [--strut ...] [--rotational ...]
                 [--workers N] [--scheduler ADDRESS] [--generations N] [--popsize N]
                 [--format text|json] [-o FILE] [--figure FILE.png] [--write-model FILE.toml]

The search and what it reports: ``pms.studies.optimize`` (``optimize``, ``OptimizeResult``);
this module parses, calls and formats.  Exit status: 0 the optimum meets every constraint;
4 it does not (the best found is still reported); 3 its solve did not converge; 2 bad input.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from pms_analytic.model.model import Model
from pms_analytic.model.study import Study

__all__ = ["add_command", "cmd_optimize", "result_text"]


def add_command(sub: argparse._SubParsersAction) -> None:
    """Register ``pms optimize`` on the ``pms`` parser's subparsers ``sub``."""
    from pms.cli.arguments import add_engine, add_model, add_option, count

    p = sub.add_parser("optimize", help="optimise the study's parameters for its objective under its constraints")
    add_model(p, cases=False)  # MODEL, --strut, --rotational
    p.add_argument("study", help="study file with [[parameter]] bounds, [objective] and [[constraint]]")
    add_option(p, "kinematics")
    add_engine(p)
    p.add_argument("--workers", type=count, default=None, metavar="N", help="local processes (default: every core)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="evaluate on this Dask scheduler (tcp://HOST:PORT)")
    p.add_argument("--generations", type=count, default=60, metavar="N", help="at most N generations (default 60)")
    p.add_argument("--popsize", type=count, default=12, metavar="N",
                   help="population: N x the number of parameters (default 12)")
    p.add_argument("--format", choices=("text", "json"), default="text", help="output format (default: text)")
    p.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of standard output")
    p.add_argument("--figure", metavar="FILE.png", help="the convergence history")
    p.add_argument("--write-model", metavar="FILE.toml", help="write the optimised model file")
    p.set_defaults(func=cmd_optimize)


def result_text(model: Model, study: Study, d: dict[str, Any]) -> str:
    """The text report: the optimum, every constraint's margin and a before/after table."""
    o = d["objective"]
    lines = [f"Optimisation of {model.name} ({model.source}): {o['sense']} {o['name']} ({o['what']})",
             f"Method: differential evolution (seed {d['method']['seed']}, {d['method']['generations']} generations, "
             f"{d['method']['evaluations']} designs evaluated), then Nelder-Mead; "
             f"{'converged' if d['converged'] else 'NOT converged'} ({d['method']['message']})", "",
             "Parameters at the optimum:"]
    for p in study.parameters:
        unit = {"scale": "", "offset": " mm", "angle": " deg"}[p.kind]
        lines.append(f"  {p.name} ({p.target}) = {d['parameters'][p.name]:.6g}{unit}   bounds [{p.low:g}, {p.high:g}]")
    rows = [["objective: " + o["name"], f"{o['before']:.4g}", f"{o['value']:.4g}", "", ""]]
    for c in d["constraints"]:
        lim = (("outside " if c.get("keep") == "outside" else "") + f"[{c['min']:g}, {c['max']:g}]"
               if c["min"] is not None and c["max"] is not None else
               f"<= {c['max']:g}" if c["max"] is not None else f">= {c['min']:g}")
        rows.append([f"{c['label']} ({c['unit']})", f"{c['before']:.4g}", f"{c['value']:.4g}", lim,
                     f"{c['margin']:.4g} {'ok' if c['satisfied'] else 'FAIL'}"])
    m = d["modes"]
    if m["after"]["frequencies_Hz"]:
        for j in range(6):
            rows.append([f"mode {j + 1}: f (Hz)", f"{m['before']['frequencies_Hz'][j]:.3f}",
                         f"{m['after']['frequencies_Hz'][j]:.3f}", "", ""])
        for j in range(6):
            rows.append([f"mode {j + 1}: decoupling (%)",
                         f"{m['before']['decoupling_percent'][j]:.1f} {m['before']['dominant'][j]}",
                         f"{m['after']['decoupling_percent'][j]:.1f} {m['after']['dominant'][j]}", "", ""])
    head = ["", "before", "after", "limits", "margin"]
    widths = [max(len(r[i]) for r in [head] + rows) for i in range(5)]
    lines += ["", "Before (the model as given) and after (the model edited with the optimum):"]
    for r in [head, ["-" * w for w in widths]] + rows:
        lines.append("  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths))).rstrip())
    lines += ["", "Convergence history (best objective per generation): "
              + ", ".join(f"{h:.4g}" for h in d["history"][:: max(1, len(d["history"]) // 12)])]
    if not d["feasible"]:
        lines.append("warning: the best design found does not meet every constraint")
    return "\n".join(lines) + "\n"


def cmd_optimize(args: argparse.Namespace) -> int:
    """``pms optimize``; returns the exit status."""
    from pms_analytic.model.reader import read_model
    from pms_analytic.model.study import read_study

    from pms.cli.arguments import options_from
    from pms.files import check_output, emit, model_inputs
    from pms.studies.optimize import optimize, written_model

    model = read_model(args.model)
    study = read_study(args.study, model, sampled=False)
    inputs = model_inputs(args.model, args.study)
    for path in (args.output, args.write_model, args.figure):  # before the search, not after it
        if path is not None:
            check_output(path, inputs)
    res = optimize(model, study, options_from(args), executor=args.scheduler or args.workers,
                   generations=args.generations, popsize=args.popsize)
    d = res.as_dict()
    text = json.dumps(d, indent=2) + "\n" if args.format == "json" else result_text(model, study, d)
    emit(text, args.output, inputs)
    if args.write_model:
        header = (f"{model.name}, optimised by pms optimize ({args.study}): "
                  + ", ".join(f"{k} = {v:.6g}" for k, v in d["parameters"].items()))
        text, curves = written_model(res.after.model, model, args.model, args.write_model, header)
        emit(text, args.write_model, [*inputs, *curves])
    if args.figure:
        from pms.plots import convergence_figure

        objective = res.study.objective
        assert objective is not None  # optimize refuses a study without one
        emit(convergence_figure(d["history"], f"{model.name}: {objective.sense} {objective.name}", objective.name),
             args.figure, inputs)
    if not res.after.converged:
        return 3
    return 0 if res.feasible else 4
