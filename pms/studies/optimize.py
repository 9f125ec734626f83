"""The optimiser: the study's parameters within their bounds, for its objective, under its
constraints (``optimize``, what ``pms optimize`` calls).

Differential evolution (``scipy.optimize.differential_evolution``, seeded by the study's
``seed``, deferred updating) whose ``workers`` map evaluates each generation in batches:
the population is cut into chunks, each chunk solved as one batch (``batch.solve_designs``)
on local processes or a Dask cluster; then a local polish (Nelder-Mead within the bounds)
from the best member.  A constraint enters as a penalty: a design that breaks one ranks
behind every design that keeps them all, by how far it breaks them (relative margins).

The reported numbers are those of the model edited with the reported parameters
(``design.apply_design``), solved again the way ``pms solve`` and ``pms modes`` solve it, so
that anyone can re-check them (``written_model`` gives that model's file).  The objective is
one of ``metrics.DESIGN_METRICS``, computed by the same ``metrics.design_metrics`` on the
batch and on the re-solved model.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from pms_analytic.model.design import has_frequency_dependent, unused
from pms_analytic.model.model import Model, ModelError, connections
from pms_analytic.model.options import Options
from pms_analytic.model.requirements import Requirement
from pms_analytic.model.study import OBJECTIVES, Study

from pms.studies.metrics import DESIGN_METRICS, design_metrics
from pms.studies.parallel import Pool, address_problem, default_workers

__all__ = ["optimize", "OptimizeResult", "DesignReport", "written_model", "nominal", "PENALTY", "FAILED"]

PENALTY = 1e6  #: an infeasible design scores PENALTY + its relative violation (minimised)
FAILED = 1e12  #: a design whose solve did not converge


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
        study.objective is not None and study.objective.name.startswith("max_"))


@dataclass(frozen=True)
class Evaluation:
    """Designs evaluated (B of them).

    Attributes:
        objective: (B,) the objective's value (its unit; NaN: not converged).
        values: (B, C) each constraint's governing value, SI.
        margins: (B, C) each constraint's margin, SI.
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
    from pms.studies.sweep import case_quantities, evaluate, solve_study_designs

    res = solve_study_designs(problem.model, problem.options, problem.study.parameters, np.asarray(X, dtype=float),
                        problem.with_modes)
    metrics = design_metrics(case_quantities(res), res.frequencies_Hz, res.decoupling_percent, res.dynamic_Hz,
                             res.damping_ratio)
    obj = metrics[:, DESIGN_METRICS.index(_objective(problem.study).name)]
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
    return evaluate_batch(problem, X).score(_objective(problem.study).sense)


class BatchMap:
    """The ``workers`` map of differential evolution: ``map(func, xs)`` scores the designs
    xs in batches of ``chunk`` on the workers (the same numbers ``func`` would give one by
    one, at batch speed); ``evaluations`` counts the designs."""

    def __init__(self, problem: Problem, pool: Pool, chunk: int):
        self.problem = problem
        self.pool = pool
        self.chunk = chunk
        self.evaluations = 0
        self.best: list[float] = []  #: the best score after each call (a generation: deferred updating)

    def __call__(self, func: Any, xs: Any) -> list[float]:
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
            _objective(self.problem.study).sense)[0])


def nominal(study: Study) -> np.ndarray:
    """The parameter values that leave the model as it is: scale 1, offset 0, angle 0."""
    return np.array([1.0 if p.kind == "scale" else 0.0 for p in study.parameters])


@dataclass(frozen=True)
class DesignReport:
    """A design re-solved as ``pms solve`` and ``pms modes`` solve it: the numbers anyone can
    re-check on the edited model.

    Attributes
    ----------
    model : Model
        The model edited with the design (``design.apply_design``).
    objective : float
        The objective's value (its unit: ``OBJECTIVES``; NaN when a case did not converge).
    constraints : list of dict
        Per constraint: quantity, label, mount, direction, component, mode, cases, min, max,
        value, margin (its unit), satisfied, unit and the governing case.
    converged : bool
        Every load case converged.
    frequencies_Hz : list of float or None
        The six modes at the dead-weight point, Hz (None without the powertrain's inertia).
    decoupling_percent : list of float or None
        Each mode's dominant kinetic-energy share, %.
    dominant : list of str or None
        Each mode's dominant coordinate.
    """

    model: Model
    objective: float
    constraints: list[dict[str, Any]]
    converged: bool
    frequencies_Hz: list[float] | None
    decoupling_percent: list[float] | None
    dominant: list[str] | None


def reference_report(model: Model, options: Options, study: Study, x: np.ndarray) -> DesignReport:
    """Objective, constraints and modes of the model edited with x, solved as ``pms solve``
    and ``pms modes`` solve it (the numbers anyone can re-check)."""
    from pms_analytic.linear.modes import operating_modes
    from pms_analytic.model.design import apply_design
    from pms_analytic.statics.analysis import analyse

    from pms.report.requirements import check_solved, solved_quantities

    edited = apply_design(model, study.parameters, x)
    system = analyse(edited, options=options)
    modes = operating_modes(system, [None])[0] if edited.powertrain.inertia is not None else None
    freq = np.array(modes.frequencies_Hz).reshape(1, 6) if modes else None
    dec = np.array(modes.decoupling_percent).reshape(1, 6) if modes else None
    hz = zeta = None
    if modes and has_frequency_dependent(edited):  # the modes at their own frequency, as pms modes
        from pms_analytic.linear.modal_energy import dynamic_modes

        dm = dynamic_modes(system)
        ok = np.array(dm.converged, dtype=bool)
        hz = np.where(ok, dm.frequencies_Hz, np.nan).reshape(1, 6)
        zeta = np.where(ok, dm.damping_ratio, np.nan).reshape(1, 6)
    obj = design_metrics(solved_quantities(system), freq, dec, hz, zeta)[0, DESIGN_METRICS.index(_objective(study).name)]
    constraints = []
    for chk in check_solved(system, study.constraints):
        r = chk.requirement
        m, v, k = chk.worst()  # SI; shown in the field's unit
        constraints.append({"quantity": r.quantity, "label": r.label, "mount": r.mount, "direction": r.component
                            if r.quantity.startswith("mount_") else None, "component": r.component, "mode": r.mode,
                            "cases": list(r.cases) if r.cases else None, "min": r.min_in_unit, "max": r.max_in_unit,
                            "value": float(r.in_unit(v[0])), "margin": float(r.in_unit(m[0])),
                            "satisfied": bool(chk.satisfied.all()), "unit": r.unit,
                            "case": None if r.per_mode else system.cases[int(k[0])].name}
                           | ({"keep": r.speed.keep, "order": r.speed.order, "rpm": [r.speed.rpm_min, r.speed.rpm_max],
                               "factor": r.speed.factor} if r.speed is not None else {}))
    return DesignReport(edited, float(obj), constraints, system.all_converged,
                        list(modes.frequencies_Hz) if modes else None,
                        list(modes.decoupling_percent) if modes else None, list(modes.dominant) if modes else None)


@dataclass(frozen=True)
class OptimizeResult:
    """What the optimiser found.

    Attributes
    ----------
    study : Study
        The study (parameters, objective, constraints).
    x : numpy.ndarray
        (P,) the best design: each parameter's value (its kind's unit: factor, mm or deg).
    score : float
        Its score (the objective, negated to maximise, or PENALTY + the relative violation).
    search_converged : bool
        Differential evolution met its tolerance within the generations.
    message : str
        Differential evolution's message.
    generations : int
        Generations run.
    evaluations : int
        Designs evaluated (the search's and the polish's).
    history : list of float
        The best objective after each generation.
    before : DesignReport
        The model as given (scale 1, offset 0, angle 0), re-solved.
    after : DesignReport
        The model edited with ``x``, re-solved (``after.model``).
    """

    study: Study
    x: np.ndarray
    score: float
    search_converged: bool
    message: str
    generations: int
    evaluations: int
    history: list[float]
    before: DesignReport
    after: DesignReport

    @property
    def parameters(self) -> dict[str, float]:
        """Each parameter's value at the optimum, by name."""
        return {p.name: float(v) for p, v in zip(self.study.parameters, self.x)}

    @property
    def feasible(self) -> bool:
        """The optimum meets every constraint."""
        return all(c["satisfied"] for c in self.after.constraints)

    @property
    def converged(self) -> bool:
        """The search converged and the optimum's every load case converged."""
        return self.search_converged and self.after.converged

    def as_dict(self) -> dict[str, Any]:
        """The JSON form of ``pms optimize --format json`` (docs/study-format.md)."""
        after, before, study = self.after, self.before, self.study
        objective = _objective(study)

        def modes(r: DesignReport) -> dict[str, Any]:
            return {"frequencies_Hz": r.frequencies_Hz, "decoupling_percent": r.decoupling_percent,
                    "dominant": r.dominant}

        return {"parameters": self.parameters,
                "objective": {"name": objective.name, "sense": objective.sense, "value": after.objective,
                              "before": before.objective, "what": OBJECTIVES[objective.name]},
                "constraints": [dict(c) | {"before": b["value"]} for c, b in zip(after.constraints, before.constraints)],
                "converged": self.converged, "feasible": self.feasible, "solved": after.converged,
                "method": {"global": "scipy.optimize.differential_evolution", "polish": "Nelder-Mead",
                           "generations": self.generations, "evaluations": self.evaluations,
                           "message": self.message, "seed": study.seed},
                "history": self.history, "modes": {"before": modes(before), "after": modes(after)}}


def optimize(model: Model | str | os.PathLike[str], study: Study | str | os.PathLike[str],
             options: Options | None = None, *, executor: Any = None, generations: int = 60,
             popsize: int = 12) -> OptimizeResult:
    """Search the study's parameters for its objective under its constraints, as ``pms
    optimize`` does (see the module docstring).

    Parameters
    ----------
    model : Model or path
        The model, or its file.
    study : Study or path
        The study (read with ``sampled=False``: its parameters are bounds), or its file; it
        needs an ``[objective]``.
    options : Options, optional
        The analysis options (default ``Options()``).
    executor : None, int, str or distributed.Client, optional
        Where the batches run: None every core, N local processes (1: this process), a Dask
        scheduler's address or a ``distributed.Client`` (left open).
    generations : int, optional
        At most this many generations of differential evolution.
    popsize : int, optional
        The population: popsize x the number of parameters.

    Returns
    -------
    OptimizeResult
        The best design, the search's history and the model before and after, re-solved.

    Raises
    ------
    ModelError
        Bad input (one line naming the file, the key and the value).
    """
    from scipy.optimize import differential_evolution, minimize

    from pms.studies.run import read_inputs

    model, study, _, study_path = read_inputs(model, study, sampled=False)
    options = options or Options()
    if study.objective is None:
        raise ModelError(f"{study_path}: objective: required for pms optimize ([objective] maximize = ... or "
                         f"minimize = ...; one of {', '.join(OBJECTIVES)})")
    conns = connections(model, options.strut, options.rotational_set)
    idle = unused(study.parameters, conns, [s.name for s in model.struts])
    if idle:
        raise ModelError(f"{study_path}: parameter '{idle[0].name}' target: {idle[0].target!r}: the {options.strut} "
                         f"strut model has no mount {idle[0].mount!r}")
    if isinstance(executor, str) and address_problem(executor):
        raise ModelError(str(address_problem(executor)))
    local = executor is None or (isinstance(executor, int) and not isinstance(executor, bool))
    workers = (executor if local and executor else None) or default_workers()
    if workers > 1 and local:  # compiled here once, loaded from the cache by the workers
        from pms_analytic.statics.batch import warm_up

        warm_up(model, options, study.parameters, nominal(study)[None])
    run_model = model if needs_cases(study) else replace(model, load_cases=())
    problem = Problem(run_model, options, study)
    P = len(study.parameters)
    bounds = [(p.low, p.high) for p in study.parameters]
    pool = Pool(workers, None if local else executor)
    mapper = BatchMap(problem, pool, chunk=max(1, int(np.ceil(popsize * P / max(workers, 1)))))
    sense = study.objective.sense

    def to_objective(score: float) -> float:
        return -score if sense == "maximize" and score < PENALTY else score

    with pool:
        de = differential_evolution(ScoreOne(problem), bounds, seed=study.seed, popsize=popsize, maxiter=generations,
                                    tol=1e-6, atol=1e-6, updating="deferred", workers=mapper, polish=False,
                                    init="latinhypercube")
    polish = minimize(ScoreOne(problem), de.x, method="Nelder-Mead", bounds=bounds,
                      options={"maxfev": 40 * P, "xatol": 1e-6, "fatol": 1e-8})
    best_x, best_score = (polish.x, float(polish.fun)) if polish.fun < de.fun else (de.x, float(de.fun))
    best_x = np.clip(best_x, [b[0] for b in bounds], [b[1] for b in bounds])
    return OptimizeResult(study, best_x, best_score, bool(de.success), str(de.message), int(de.nit),
                          mapper.evaluations + int(polish.nfev), [to_objective(h) for h in mapper.best[1:]],
                          reference_report(model, options, study, nominal(study)),
                          reference_report(model, options, study, best_x))


def _objective(study: Study) -> Any:
    """The study's objective (checked present by ``optimize``)."""
    if study.objective is None:
        raise ModelError(f"{study.source}: objective: required for the optimiser")
    return study.objective


def written_model(edited: Model, model: Model, model_path: str, output: str, header: str) -> tuple[str, list[str]]:
    """The text of ``--write-model``: the edited model, with what the design left unchanged
    written as the model file ``model_path`` wrote it (``writer.Original``), its curve files
    referenced relative to the folder of ``output`` (absolute when no relative path reaches
    them); and the curve files' paths (inputs never to be overwritten)."""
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
