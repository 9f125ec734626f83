"""Benchmark: the modes at 1000 operating points of the paper model (paper kinematics, generic
strut, the crank axis of the file), beside a baseline measured in the same run.

    python benchmarks/bench_modes.py [--points N] [--repeat R] [--seed S]

The model gets N random load cases (force and moment components uniform within the range of
the paper's six cases, halved), solved once with ``analyse`` (timed apart: not part of the
modes).  Then, median over R repetitions:

- ours: ``operating_modes(system, points)`` for the N points (tangent stiffnesses, struts
  condensed, eigen solve, KED, shapes, stability, TRA);
- baseline: a plain numpy loop that does, point by point, the same tangent stiffness
  (``system.tangent_stiffness(case)``), condenses the strut (pseudo-inverse) and calls
  ``np.linalg.eig(np.linalg.solve(M, K))``: frequencies only, no KED or TRA.

Target: ours <= 1 s for 1000 points.  Prints both, their ratio, and checks that the two give
the same frequencies.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from timing import cpu_name, timed

from pms_analytic.statics.analysis import analyse
from pms_analytic.model.model import LoadCase
from pms_analytic.linear.modes import operating_modes
from pms_analytic.model.options import Options
from pms_analytic.model.reader import read_model

MODEL = Path(__file__).resolve().parents[1] / "models" / "shangguan2011.toml"
TARGET_S = 1.0






def random_cases(model, n: int, seed: int) -> tuple[LoadCase, ...]:
    """n load cases, each component uniform in +-0.5 x the largest of the paper's cases (N, N m)."""
    F = 0.5 * np.abs([c.force for c in model.load_cases]).max(axis=0)
    Mo = 0.5 * np.abs([c.moment for c in model.load_cases]).max(axis=0)
    rng = np.random.default_rng(seed)
    return tuple(LoadCase(f"r{i}", rng.uniform(-F, F), rng.uniform(-Mo, Mo)) for i in range(n))


def baseline(system, points) -> np.ndarray:
    """Frequencies (Hz) point by point: tangent stiffness, condensation, eig(solve(M, K))."""
    out = []
    for p in points:
        K = system.tangent_stiffness(p, dynamic=True)
        M = system.mass_matrix(p)[:6, :6]
        Kc = K[:6, :6] - K[:6, 6:] @ np.linalg.pinv(K[6:, 6:], rcond=1e-12) @ K[6:, :6]
        lam = np.sort(np.linalg.eig(np.linalg.solve(M, Kc))[0].real)
        out.append(np.sign(lam) * np.sqrt(np.abs(lam)) / (2 * np.pi))
    return np.array(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--seed", type=int, default=2012)
    args = ap.parse_args()
    model = read_model(MODEL)
    model = replace(model, load_cases=random_cases(model, args.points, args.seed))

    t0 = time.perf_counter()
    system = analyse(model, options=Options(kinematics="paper"))
    t_solve = time.perf_counter() - t0
    bad = [c.name for c in system.cases if not c.converged]
    points = [c.name for c in system.cases if c.converged]

    t_ours, ours = timed(lambda: operating_modes(system, points), args.repeat)
    t_base, base = timed(lambda: baseline(system, points), args.repeat)
    f_ours = np.array([m.frequencies_Hz for m in ours])
    agree = float(np.max(np.abs(f_ours - base) / np.abs(base)))

    print(f"pms modes benchmark: {MODEL.name}, paper kinematics, {len(points)} operating points "
          f"({len(bad)} of {args.points} random cases did not converge and are left out); "
          f"median of {args.repeat}; {cpu_name()}")
    print(f"  solve (analyse, once, not part of the modes):  {t_solve:8.3f} s")
    print(f"  ours: operating_modes                          {t_ours:8.3f} s  "
          f"({1e3 * t_ours / len(points):.3f} ms per point; target <= {TARGET_S:g} s for 1000)")
    print(f"  baseline: tangent_stiffness + eig, one by one  {t_base:8.3f} s  "
          f"({1e3 * t_base / len(points):.3f} ms per point)")
    print(f"  ratio baseline / ours:                         {t_base / t_ours:8.2f}")
    print(f"  largest relative difference of the frequencies: {agree:.2e}")
    print(f"  stable points: {sum(m.stable for m in ours)} of {len(ours)}")


if __name__ == "__main__":
    main()
