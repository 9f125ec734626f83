"""Benchmark: the frequency response at 1000 frequencies for one operating point of the paper
model (paper kinematics, generic strut: 12 unknowns, the strut condensed), beside a baseline
measured in the same run.

    python benchmarks/bench_frf.py [--frequencies N] [--repeat R] [--kinematics paper|exact]

The model is solved once with ``analyse`` (timed apart).  Then, median over R repetitions:

- ours: ``frf.frequency_response(system, f, load)``: the linearisation (tangent stiffness,
  mass and damping matrices, deflection and force maps) and the batched solve of every
  frequency, the struts condensed, the transmitted forces;
- ours, the solve alone: ``frf.solve(lin, f, load)`` on a linearisation made beforehand;
- baseline: a plain numpy loop over the frequencies with the same matrices, one
  ``np.linalg.solve`` of the full (n, n) complex system K + i H + i w C - w^2 M per frequency
  (no condensation: the struts' massless block is solvable as it is) and the transmitted
  forces per frequency.

Target: ours <= 0.2 s for 1000 frequencies.  Prints all three, the ratio, and checks that
ours and the baseline give the same responses.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from timing import cpu_name, timed

from pms_analytic.statics.analysis import analyse
from pms_analytic.linear.frf import frequency_response, linearise, solve, transmitted
from pms_analytic.model.reader import read_model

MODEL = Path(__file__).resolve().parents[1] / "models" / "shangguan2011.toml"
TARGET_S = 0.2
LOAD = np.array([0.0, 0.0, 100.0, 0.0, 10.0, 0.0])






def baseline(lin, f: np.ndarray, load: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """X (nf, n) and the transmitted forces (nf, nc, 6), frequency by frequency with
    np.linalg.solve of the full system."""
    n = lin.n
    F = np.zeros(n, dtype=complex)
    F[:6] = load
    X = np.zeros((f.size, n), dtype=complex)
    T = np.zeros((f.size, len(lin.names), 6), dtype=complex)
    for i, fi in enumerate(f):
        w = 2 * np.pi * fi
        Z = lin.K + 1j * lin.H + 1j * w * lin.C - w * w * lin.M
        X[i] = np.linalg.solve(Z, F)
        T[i] = transmitted(lin, np.array([w]), X[i][None])[0]
    return X, T


def main() -> int:
    """Run the benchmark and print the result; 0 when within the target, 1 otherwise."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frequencies", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--kinematics", choices=("paper", "exact"), default="paper")
    args = ap.parse_args()
    model = read_model(MODEL)
    t0 = time.perf_counter()
    system = analyse(model, [], kinematics=args.kinematics)
    t_solve = time.perf_counter() - t0
    f = np.linspace(0.5, 200.0, args.frequencies)
    lin = linearise(system)
    t_ours, ours = timed(lambda: frequency_response(system, f, LOAD), args.repeat)
    t_batch, _ = timed(lambda: solve(lin, f, LOAD), args.repeat)
    t_base, (Xb, Tb) = timed(lambda: baseline(lin, f, LOAD), max(1, args.repeat // 2))
    err = max(float(np.abs(ours.x - Xb).max() / np.abs(Xb).max()),
              float(np.abs(ours.transmitted - Tb).max() / np.abs(Tb).max()))
    print(f"pms frf benchmark: {MODEL.name}, {args.kinematics} kinematics, {system.assembly.n} unknowns, "
          f"{args.frequencies} frequencies, one operating point (the dead weight's)")
    print(f"CPU: {cpu_name()}; numpy {np.__version__}")
    print(f"  analyse (not timed below):              {t_solve * 1e3:8.1f} ms")
    print(f"  ours, linearisation + batched solve:    {t_ours * 1e3:8.1f} ms  (target {TARGET_S * 1e3:.0f} ms)")
    print(f"  ours, the batched solve alone:          {t_batch * 1e3:8.1f} ms")
    print(f"  baseline, np.linalg.solve per frequency: {t_base * 1e3:8.1f} ms")
    print(f"  ratio baseline / ours: {t_base / t_ours:.1f} (solve alone: {t_base / t_batch:.1f}); "
          f"largest relative difference {err:.1e}")
    ok = t_ours <= TARGET_S and err < 1e-9
    print("within the target" if ok else "NOT within the target")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
