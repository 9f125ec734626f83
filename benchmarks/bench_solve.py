"""Benchmark: solve time per load case of the paper model (paper kinematics, generic, all six
cases), beside a baseline measured in the same run: scipy.optimize.root (its default hybr,
finite-difference Jacobian) on the same residual function, from the same start.

    python benchmarks/bench_solve.py [--repeat N]

Figures: the median over N repetitions of (a) the six cases solved as one batch, per case,
(b) each case solved alone, and (c) the baseline per case; the ratios baseline / ours.
The static step and the assembly (once per model and options) are timed apart.
"""

from __future__ import annotations

import argparse
import platform
import statistics
from pathlib import Path

import numpy as np
from scipy.optimize import root

from timing import cpu_name, median_time

from pms_analytic.statics.analysis import case_kinematics
from pms_analytic.statics.assembly import assemble, static_step
from pms_analytic.model.reader import read_model
from pms_analytic.statics.newton import solve_step

MODEL = Path(__file__).resolve().parents[1] / "models" / "shangguan2011.toml"






def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=50)
    args = ap.parse_args()
    model = read_model(MODEL)
    cases = list(model.load_cases)
    nb = len(cases)

    t_setup = median_time(lambda: static_step(assemble(model)), args.repeat)
    asm = assemble(model)
    batch = case_kinematics(asm, cases)
    singles = [case_kinematics(asm, [c]) for c in cases]
    x0 = np.zeros((nb, asm.n))

    ours = solve_step(batch, x0)
    assert all(o.converged for o in ours)
    t_batch = median_time(lambda: solve_step(batch, x0), args.repeat) / nb
    t_single = [median_time(lambda k=k: solve_step(k, x0[:1]), args.repeat) for k in singles]

    def baseline(i: int):
        fun = lambda x: batch.residual(x[None], np.array([i]), jacobian=False)[0][0]  # noqa: E731
        return root(fun, np.zeros(asm.n))

    t_base, worst_diff = [], 0.0
    for i in range(nb):
        sol = baseline(i)
        res = np.abs(batch.residual(sol.x[None], np.array([i]), jacobian=False)[0]).max()
        worst_diff = max(worst_diff, float(np.abs(sol.x - ours[i].x).max()) * 1e3)
        print(f"  baseline {cases[i].name:20s} success={sol.success} nfev={sol.nfev:3d} "
              f"max residual {res:.1e} (ours {ours[i].max_residual:.1e}, {ours[i].iterations} Newton iterations)")
        t_base.append(median_time(lambda i=i: baseline(i), args.repeat))
    base = statistics.median(t_base)
    single = statistics.median(t_single)
    print(f"machine: {cpu_name()}, {platform.python_implementation()} {platform.python_version()}, numpy {np.__version__}")
    print(f"repetitions: {args.repeat}; baseline and ours differ by at most {worst_diff:.2e} mm/mrad")
    print(f"assembly + static step (once per model/options): {t_setup * 1e3:.3f} ms")
    print(f"ours, six cases as one batch:  {t_batch * 1e3:.3f} ms per case   baseline / ours = {base / t_batch:.1f}x")
    print(f"ours, each case alone:         {single * 1e3:.3f} ms per case   baseline / ours = {base / single:.1f}x")
    print(f"baseline scipy.optimize.root:  {base * 1e3:.3f} ms per case")


if __name__ == "__main__":
    main()
