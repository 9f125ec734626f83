"""Benchmark: the exact kinematics at speed, each figure beside its baseline in the same run.

    python benchmarks/bench_exact.py [--cases 400] [--designs 2000] [--repeat 3]
                                     [--baseline DIR] [--no-sweep]

(a) ``pms solve --kinematics exact --format json`` on a model of the paper's system with
    ``--cases`` random load cases of larger loads (seeded: forces up to 8 g per axis, moments
    up to 15 times the engine torque per axis), in-process from reading the file to the
    JSON text, per case, with the breakdown (read, Newton at the full load, load stepping,
    stability and results, JSON) in wall time and the total in CPU time.  With
    ``--baseline DIR`` (another checkout of the package, e.g. ``git worktree add DIR main``)
    the same measurement runs there too, in a subprocess taking turns with this one.
(b) exact kinematics in a design sweep (``batch.solve_designs``), ``--designs`` LHS designs
    of models/studies/shangguan2011_lhs.toml x 6 cases: per design-case, the compiled engine
    (warm cache) against the numpy engine (on a tenth of the designs); ``--no-sweep`` skips it.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from timing import cpu_name, timed

from pms_analytic.statics import newton as solver
from pms_analytic.statics.batch import solve_designs
from pms_analytic.model.options import Options
from pms_analytic.model.output import render
from pms_analytic.model.reader import read_model
from pms_analytic.model.study import designs, read_study

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "shangguan2011.toml"
STUDY = ROOT / "models" / "studies" / "shangguan2011_lhs.toml"
ENGINE_TORQUE = 2009.0 / 15.0  #: N m: the model's large_torque case is 15 times it


def random_cases_model(path: Path, cases: int, seed: int = 0) -> None:
    """The paper's system with ``cases`` random load cases of larger loads."""
    text = MODEL.read_text()
    head = text[:text.index("[[load_case]]")]
    rng = np.random.default_rng(seed)
    g = 66.48 * 9.8
    out = [head]
    for k in range(cases):
        f = rng.uniform(-8, 8, 3) * g
        m = rng.uniform(-15, 15, 3) * ENGINE_TORQUE
        out.append(f'[[load_case]]\nname = "r{k}"\nforce = [{", ".join(repr(float(v)) for v in f)}]\n'
                   f'moment = [{", ".join(repr(float(v)) for v in m)}]\n\n')
    path.write_text("".join(out))


def solve_json(path: Path, phases: dict) -> str:
    """``pms solve --kinematics exact --format json`` in-process, timing its phases."""
    import pms_analytic.statics.analysis as analysis

    c0 = time.process_time()
    t0 = time.perf_counter()
    model = read_model(path)
    t1 = time.perf_counter()
    newton, stepping = solver.newton, solver.load_stepping_rows
    spent = {"newton": 0.0, "stepping": 0.0}

    def timed_newton(*a, **k):
        t = time.perf_counter()
        out = newton(*a, **k)
        spent["newton"] += time.perf_counter() - t
        return out

    def timed_stepping(*a, **k):
        t = time.perf_counter()
        out = stepping(*a, **k)
        spent["stepping"] += time.perf_counter() - t
        return out

    solver.newton, solver.load_stepping_rows = timed_newton, timed_stepping
    try:
        res = analysis.analyse(model, options=Options(kinematics="exact"))
    finally:
        solver.newton, solver.load_stepping_rows = newton, stepping
    t2 = time.perf_counter()
    text = render(res, "json", {c.name: c.description for c in model.load_cases})
    t3 = time.perf_counter()
    phases["cpu"] = time.process_time() - c0
    phases.update(read=t1 - t0, newton=spent["newton"] - spent["stepping"], stepping=spent["stepping"],
                  rest=(t2 - t1) - spent["newton"], json=t3 - t2, total=t3 - t0,
                  converged=sum(c.converged for c in res.cases),
                  stepped=sum(c.strategy.startswith("load stepping") for c in res.cases))
    return text


def part_a(path: Path) -> dict:
    """One measurement of (a): the phases (s) and counts."""
    ph: dict = {}
    solve_json(path, ph)
    return ph


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=400)
    ap.add_argument("--designs", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--baseline", type=Path, help="another checkout: (a) measured there too, in turns")
    ap.add_argument("--no-sweep", action="store_true", help="skip (b) (it compiles the kernel on a cold cache)")
    ap.add_argument("--part-a", type=Path, help=argparse.SUPPRESS)  # one (a) on this file, as JSON (the baseline's)
    args = ap.parse_args()
    if args.part_a:
        print(json.dumps(part_a(args.part_a)))
        return
    print(f"machine: {cpu_name()}, {platform.python_implementation()} {platform.python_version()}, "
          f"numpy {np.__version__}; load average {os.getloadavg()[0]:.2f}")

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "random.toml"
        random_cases_model(path, args.cases)
        runs: dict[str, list[dict]] = {"this checkout": []}
        if args.baseline:
            runs[f"baseline ({args.baseline})"] = []
        env = {**os.environ, "PYTHONPATH": str(args.baseline.resolve()) if args.baseline else "",
               "PYTHONDONTWRITEBYTECODE": "1"}
        for _ in range(args.repeat):  # in turns, so that a change of the machine's load hits both
            runs["this checkout"].append(part_a(path))
            if args.baseline:
                out = subprocess.run([sys.executable, __file__, "--part-a", str(path)], env=env, check=True,
                                     capture_output=True, text=True, cwd=args.baseline).stdout
                runs[f"baseline ({args.baseline})"].append(json.loads(out.splitlines()[-1]))
        print(f"\n(a) pms solve --kinematics exact --format json, {args.cases} random cases "
              f"(best of {args.repeat}), ms per case (wall; cpu: the total's CPU time):")
        print(f"{'':26s} {'total':>7s} {'cpu':>6s} {'read':>6s} {'newton':>7s} {'stepping':>8s} {'rest':>6s} "
              f"{'json':>6s}  converged  stepped")
        best = {}
        for label, phs in runs.items():
            ph = best[label] = min(phs, key=lambda p: p["total"])
            per = {k: 1e3 * v / args.cases for k, v in ph.items() if isinstance(v, float)}
            print(f"{label[:26]:26s} {per['total']:7.2f} {per['cpu']:6.2f} {per['read']:6.2f} {per['newton']:7.2f} "
                  f"{per['stepping']:8.2f} {per['rest']:6.2f} {per['json']:6.2f}  {ph['converged']:9d}  "
                  f"{ph['stepped']:7d}")
        if args.baseline:
            base = best[f"baseline ({args.baseline})"]
            print(f"baseline / this: {base['total'] / best['this checkout']['total']:.2f}x wall, "
                  f"{base['cpu'] / best['this checkout']['cpu']:.2f}x cpu; load average {os.getloadavg()[0]:.2f}")
    if args.no_sweep:
        return

    model = read_model(MODEL)
    st = read_study(STUDY, model)
    values = designs(st)[:args.designs]
    t0 = time.perf_counter()
    solve_designs(model, Options(kinematics="exact", engine="compiled"), st.parameters, values[:1])
    first = time.perf_counter() - t0
    t_c, a = timed(lambda: solve_designs(model, Options(kinematics="exact", engine="compiled"), st.parameters, values),
                   args.repeat)
    few = values[:max(1, len(values) // 10)]
    t_n, b = timed(lambda: solve_designs(model, Options(kinematics="exact"), st.parameters, few), 1)
    per_c = t_c / a.converged.size * 1e6
    per_n = t_n / b.converged.size * 1e6
    print(f"\n(b) exact kinematics in a sweep, {len(values)} LHS designs x {len(model.load_cases)} cases:")
    print(f"compiled engine: {per_c:7.1f} us per design-case (converged {a.converged.mean():.3f}); "
          f"first call in this process (cache load or compile) {first:.2f} s")
    print(f"numpy engine:    {per_n:7.1f} us per design-case ({len(few)} designs)")
    print(f"numpy / compiled: {per_n / per_c:.1f}x; load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
