"""``pms optimize``: the study's parameters within their bounds, for its objective, under its
constraints.

    pms optimize MODEL STUDY [--kinematics ...] [--strut ...] [--rotational ...]
                 [--workers N] [--scheduler ADDRESS] [--generations N] [--popsize N]
                 [--format text|json] [-o FILE] [--figure FILE.png] [--write-model FILE.toml]

Differential evolution (``scipy.optimize.differential_evolution``, seeded by the study's
``seed``, deferred updating) whose ``workers`` map evaluates each generation in batches:
the population is cut into chunks, each chunk solved as one batch (``batch.solve_designs``)
on local processes or a Dask cluster; then a local polish (Nelder-Mead within the bounds)
from the best member.  A constraint enters as a penalty: a design that breaks one ranks
behind every design that keeps them all, by how far it breaks them (relative margins).

The reported numbers are those of the model edited with the reported parameters
(``design.apply_design``), solved again the way ``pms solve`` and ``pms modes`` solve it, so
that anyone can re-check them (``--write-model`` writes that model).  Exit status: 0 the
optimum meets every constraint; 4 it does not (the best found is still reported); 3 its
solve did not converge; 2 bad input.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from pms_analytic.model.model import Model, ModelError
from pms_analytic.model.options import Options
from pms_analytic.model.requirements import Requirement
from pms_analytic.model.study import OBJECTIVES, Study

PENALTY = 1e6  #: an infeasible design scores PENALTY + its relative violation (minimised)
FAILED = 1e12  #: a design whose solve did not converge


def add_command(sub) -> None:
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


@dataclass(frozen=True)
class Problem:
    """What one evaluation needs (picklable, for the workers).

    Attributes:
        model: the model (its load cases dropped when nothing needs them).
        options: the analysis options.
        study: the study (parameters, objective, constraints).
    """

    model: Model
    options: Options
    study: Study

    @property
    def with_modes(self) -> bool:
        """Some constraint or the objective needs the modes."""
        return self.study.needs_modes


def needs_cases(study: Study) -> bool:
    """The objective or a constraint looks at the load cases (else only the dead-weight
    point is solved)."""
    return any(not c.per_mode for c in study.constraints) or (
        study.objective is not None and study.goal.name.startswith("max_"))


@dataclass(frozen=True)
class Evaluation:
    """Designs evaluated (B of them).

    Attributes:
        objective: (B,) the objective's value (its unit; NaN: not converged).
        values: (B, C) each constraint's governing value.
        margins: (B, C) each constraint's margin (its unit).
        relative: (B, C) margins over the limits' magnitude.
        converged: (B,) every case (and the static step) converged.
    """

    objective: np.ndarray
    values: np.ndarray
    margins: np.ndarray
    relative: np.ndarray
    converged: np.ndarray

    def score(self, sense: str) -> np.ndarray:
        """What differential evolution minimises: the objective (negated to maximise), or
        PENALTY + the relative violation for a design that breaks a constraint, FAILED for
        one that did not converge."""
        f = -self.objective if sense == "maximize" else self.objective.copy()
        viol = np.clip(-np.nan_to_num(self.relative, nan=-np.inf), 0.0, None).sum(axis=1) if self.relative.size else \
            np.zeros(len(f))
        out = np.where(viol > 0, PENALTY + viol, f)
        return np.where(self.converged & np.isfinite(out), out, FAILED)


def evaluate_batch(problem: Problem, X: np.ndarray) -> Evaluation:
    """Solve the designs X (B, P) in one batch and evaluate objective and constraints."""
    from pms_analytic.statics.batch import solve_designs

    from pms.studies.sweep import DESIGN_METRICS, design_metrics, evaluate

    res = solve_designs(problem.model, problem.options, problem.study.parameters, np.asarray(X, dtype=float),
                        problem.with_modes)
    metrics = design_metrics(res)
    obj = metrics[:, DESIGN_METRICS.index(problem.study.goal.name)]
    checks, _ = evaluate(res, problem.study.constraints)
    B = len(X)
    vals, mar, rel = (np.full((B, len(checks)), np.nan) for _ in range(3))
    for i, c in enumerate(checks):
        m, v, _ = c.worst()
        vals[:, i], mar[:, i] = v, np.where(np.isinf(m), np.nan, m)
        rel[:, i] = mar[:, i] / _scale(c.requirement)
    conv = res.static_converged & (res.converged.all(axis=1) if res.converged.size else True)
    return Evaluation(obj, vals, mar, rel, conv)


def _scale(r: Requirement) -> float:
    from pms_analytic.model.requirements import scale

    return scale(r)


def _score_chunk(job: tuple[Problem, np.ndarray]) -> np.ndarray:
    problem, X = job
    return evaluate_batch(problem, X).score(problem.study.goal.sense)


class BatchMap:
    """The ``workers`` map of differential evolution: ``map(func, xs)`` scores the designs
    xs in batches of ``chunk`` on the workers (the same numbers ``func`` would give one by
    one, at batch speed); ``evaluations`` counts the designs."""

    def __init__(self, problem: Problem, pool, chunk: int):
        self.problem = problem
        self.pool = pool
        self.chunk = chunk
        self.evaluations = 0
        self.best: list[float] = []  #: the best score after each call (a generation: deferred updating)

    def __call__(self, func, xs) -> list[float]:
        """Scores of every x in ``xs`` (``func`` is scipy's wrapper of ``score_one``)."""
        X = np.array(list(xs), dtype=float).reshape(-1, len(self.problem.study.parameters))
        self.evaluations += len(X)
        jobs = [(self.problem, X[i:i + self.chunk]) for i in range(0, len(X), self.chunk)]
        out = np.empty(len(X))
        for j, s in self.pool.run(_score_chunk, jobs):
            out[j * self.chunk:j * self.chunk + len(s)] = s
        self.best.append(min([float(out.min())] + self.best[-1:]))
        return out.tolist()


@dataclass(frozen=True)
class ScoreOne:
    """The score of one design (what the polish minimises; picklable)."""

    problem: Problem

    def __call__(self, x: np.ndarray) -> float:
        """The score of design x (P,)."""
        return float(evaluate_batch(self.problem, np.asarray(x, dtype=float)[None]).score(
            self.problem.study.goal.sense)[0])


def nominal(study: Study) -> np.ndarray:
    """The parameter values that leave the model as it is: scale 1, offset 0, angle 0."""
    return np.array([1.0 if p.kind == "scale" else 0.0 for p in study.parameters])


def reference_report(model: Model, options: Options, study: Study, x: np.ndarray) -> dict[str, Any]:
    """Objective, constraints and modes of the model edited with x, solved as ``pms solve``
    and ``pms modes`` solve it (the numbers anyone can re-check)."""
    from pms_analytic.statics.analysis import analyse
    from pms_analytic.model.design import apply_design
    from pms_analytic.linear.modes import operating_modes

    from pms.report.requirements import check_solved

    edited = apply_design(model, study.parameters, [float(v) for v in x])
    system = analyse(edited, options=options)
    modes = operating_modes(system, [None])[0] if edited.powertrain.inertia is not None else None
    cases = system.cases
    conv = system.all_converged
    name = study.goal.name
    if name in ("min_decoupling_percent", "mean_decoupling_percent"):
        assert modes is not None  # a decoupling objective needs the inertia (the study reader checks)
        decoupling = modes.decoupling_percent
        obj = min(decoupling) if name == "min_decoupling_percent" else float(np.mean(decoupling))
    elif name == "max_cg_translation_mm":
        obj = max((float(np.linalg.norm(c.cg_translation_mm)) for c in cases), default=float("nan"))
    elif name == "max_cg_rotation_deg":
        obj = max((float(np.linalg.norm(c.cg_rotation_deg)) for c in cases), default=float("nan"))
    elif name == "max_mount_travel_mm":
        obj = max((abs(v) for c in cases for m in c.mounts for v in m.deflection_mm), default=float("nan"))
    else:
        obj = max((float(np.linalg.norm(m.force_N)) for c in cases for m in c.mounts), default=float("nan"))
    constraints = []
    for chk in check_solved(system, study.constraints):
        r = chk.requirement
        m, v, k = chk.worst()
        constraints.append({"quantity": r.quantity, "label": r.label, "mount": r.mount, "direction": r.component
                            if r.quantity.startswith("mount_") else None, "component": r.component, "mode": r.mode,
                            "cases": list(r.cases) if r.cases else None, "min": r.min, "max": r.max,
                            "value": float(v[0]), "margin": float(m[0]), "satisfied": bool(chk.satisfied.all()),
                            "unit": r.unit, "case": None if r.per_mode else system.cases[int(k[0])].name})
    return {"objective": float(obj), "constraints": constraints, "converged": conv, "model": edited,
            "frequencies_Hz": list(modes.frequencies_Hz) if modes else None,
            "decoupling_percent": list(modes.decoupling_percent) if modes else None,
            "dominant": list(modes.dominant) if modes else None}


def optimize(model: Model, options: Options, study: Study, workers: int, scheduler: str | None,
             generations: int, popsize: int) -> dict[str, Any]:
    """Differential evolution then a polish (see the module docstring): the best design, the
    history of the best score per generation, and the reports before and after."""
    from scipy.optimize import differential_evolution, minimize

    run_model = model if needs_cases(study) else replace(model, load_cases=())
    problem = Problem(run_model, options, study)
    P = len(study.parameters)
    bounds = [(p.low, p.high) for p in study.parameters]
    from pms.studies.parallel import Pool

    pool = Pool(workers, scheduler)
    mapper = BatchMap(problem, pool, chunk=max(1, int(np.ceil(popsize * P / max(workers, 1)))))
    sense = study.goal.sense

    def to_objective(score: float) -> float:
        return -score if sense == "maximize" and score < PENALTY else score

    with pool:
        de = differential_evolution(ScoreOne(problem), bounds, seed=study.seed, popsize=popsize, maxiter=generations,
                                    tol=1e-6, atol=1e-6, updating="deferred", workers=mapper, polish=False,
                                    init="latinhypercube")
    score_one = ScoreOne(problem)
    polish = minimize(score_one, de.x, method="Nelder-Mead", bounds=bounds,
                      options={"maxfev": 40 * P, "xatol": 1e-6, "fatol": 1e-8})
    best_x, best_score = (polish.x, float(polish.fun)) if polish.fun < de.fun else (de.x, float(de.fun))
    best_x = np.clip(best_x, [b[0] for b in bounds], [b[1] for b in bounds])
    return {"x": best_x, "score": best_score, "de_converged": bool(de.success), "de_message": str(de.message),
            "generations": int(de.nit), "evaluations": mapper.evaluations + int(polish.nfev),
            "history": [to_objective(h) for h in mapper.best[1:]],
            "before": reference_report(model, options, study, nominal(study)),
            "after": reference_report(model, options, study, best_x)}


def result_dict(study: Study, out: dict[str, Any]) -> dict[str, Any]:
    """The JSON form (docs/study-format.md)."""
    after, before = out["after"], out["before"]
    feasible = all(c["satisfied"] for c in after["constraints"])
    return {"parameters": {p.name: float(v) for p, v in zip(study.parameters, out["x"])},
            "objective": {"name": study.goal.name, "sense": study.goal.sense, "value": after["objective"],
                          "before": before["objective"], "what": OBJECTIVES[study.goal.name]},
            "constraints": [{k: v for k, v in c.items()} | {"before": b["value"]}
                            for c, b in zip(after["constraints"], before["constraints"])],
            "converged": bool(out["de_converged"] and after["converged"]),
            "feasible": feasible, "solved": after["converged"],
            "method": {"global": "scipy.optimize.differential_evolution", "polish": "Nelder-Mead",
                       "generations": out["generations"], "evaluations": out["evaluations"],
                       "message": out["de_message"], "seed": study.seed},
            "history": out["history"],
            "modes": {"before": {"frequencies_Hz": before["frequencies_Hz"], "decoupling_percent":
                                 before["decoupling_percent"], "dominant": before["dominant"]},
                      "after": {"frequencies_Hz": after["frequencies_Hz"], "decoupling_percent":
                                after["decoupling_percent"], "dominant": after["dominant"]}}}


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
        lim = (f"[{c['min']:g}, {c['max']:g}]" if c["min"] is not None and c["max"] is not None else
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


def written_model(edited: Model, model: Model, model_path: str, output: str, header: str) -> tuple[str, list[str]]:
    """The text of ``--write-model``: the edited model, with what the design left unchanged
    written as the model file ``model_path`` wrote it (``writer.Original``), its curve files
    referenced relative to the folder of ``output`` (absolute when no relative path reaches
    them); and the curve files' paths (inputs never to be overwritten)."""
    import os
    import tomllib

    from pms_analytic.model.reader import read_text_file
    from pms_analytic.model.writer import Original, curve_files, model_toml

    raw = tomllib.loads(read_text_file(model_path))
    base = Path(model_path).parent
    out_dir = Path(output).parent if output not in ("-", "") else Path(".")
    files, paths = {}, []
    for name in curve_files(raw):
        target = Path(name).expanduser()
        target = target if target.is_absolute() else base / target
        paths.append(str(target))
        real = os.path.realpath(target)
        rel = os.path.relpath(real, os.path.realpath(out_dir))
        files[name] = rel if os.path.realpath(out_dir / rel) == real else real
    return model_toml(edited, header, Original(model, raw, files)), paths


def cmd_optimize(args) -> int:
    """``pms optimize``; returns the exit status."""
    from pms_analytic.model.design import unused
    from pms_analytic.model.model import connections
    from pms_analytic.model.reader import read_model
    from pms_analytic.model.study import read_study

    from pms.cli.arguments import options_from
    from pms.cli.files import check_output, emit, model_inputs
    from pms.studies.parallel import address_problem, default_workers

    model = read_model(args.model)
    study = read_study(args.study, model, sampled=False)
    if study.objective is None:
        raise ModelError(f"{args.study}: objective: required for pms optimize ([objective] maximize = ... or "
                         f"minimize = ...; one of {', '.join(OBJECTIVES)})")
    options = options_from(args)
    conns = connections(model, options.strut, options.rotational_set)
    idle = unused(study.parameters, conns, [s.name for s in model.struts])
    if idle:
        raise ModelError(f"{args.study}: parameter '{idle[0].name}' target: {idle[0].target!r}: the {options.strut} "
                         f"strut model has no mount {idle[0].mount!r}")
    inputs = model_inputs(args.model, args.study)
    for path in (args.output, args.write_model, args.figure):  # before the search, not after it
        if path is not None:
            check_output(path, inputs)
    if args.scheduler is not None and address_problem(args.scheduler):
        raise ModelError(address_problem(args.scheduler))
    workers = args.workers or default_workers()
    if workers > 1 and args.scheduler is None:  # compiled here once, loaded from the cache by the workers
        from pms_analytic.statics.batch import warm_up

        warm_up(model, options, study.parameters, nominal(study)[None])
    out = optimize(model, options, study, workers, args.scheduler, args.generations, args.popsize)
    d = result_dict(study, out)
    text = json.dumps(d, indent=2) + "\n" if args.format == "json" else result_text(model, study, d)
    emit(text, args.output, inputs)
    if args.write_model:
        header = (f"{model.name}, optimised by pms optimize ({args.study}): "
                  + ", ".join(f"{k} = {v:.6g}" for k, v in d["parameters"].items()))
        text, curves = written_model(out["after"]["model"], model, args.model, args.write_model, header)
        emit(text, args.write_model, [*inputs, *curves])
    if args.figure:
        from pms.plots import convergence_figure

        emit(convergence_figure(d["history"], f"{model.name}: {study.goal.sense} {study.goal.name}",
                                study.goal.name), args.figure, inputs)
    if not d["solved"]:
        return 3
    return 0 if d["feasible"] else 4

