"""Benchmark: MuJoCo's harmonic check (``pms frf --crosscheck``) with the compiled mount-force
callback, beside the Python callback and bare MuJoCo in the same run.

    python benchmarks/bench_harmonic.py [--steps N]

The model is a user's transverse four-cylinder (tests/data/transverse_i4_user.toml: 160 kg,
three mounts, one inclined, and a rear strut of 0.16 kg; products of inertia, loss factors,
dynamic factors).  Measured:

- one RK4 step (``mj_step``, the integrator the check uses) with no callback, the compiled
  callback and the Python one (mount forces, damping and the staged load), median of 3 runs
  of N steps;
- the cross-check of an inline four's second order over 700-6500 rpm (23.3-216.7 Hz), three
  frequencies of the band as ``pms frf --crosscheck`` chooses them, with the compiled
  callback and with the Python one (the first compiled run includes numba's compilation of
  the callback, about 1 s, reported apart).

Prints the figures, the ratios, and checks that both callbacks give the same answers.
"""

from __future__ import annotations

import argparse
import functools
import math
import statistics
import time
from pathlib import Path

import numpy as np

from timing import cpu_name

from pms.checks.frf import band_frequencies, frf_crosscheck
from pms_analytic.linear.excitation import band, inline4_excitation
from pms_analytic.linear.frf_run import run_frf
from pms_analytic.statics.analysis import analyse
from pms_analytic.model.options import Options
from pms_analytic.model.reader import read_model
from pms_mujoco import harmonic
from pms_mujoco.compiled_forces import compiled_mount_forces
from pms_mujoco.system import build_system

MODEL = Path(__file__).resolve().parents[1] / "tests" / "data" / "transverse_i4_user.toml"
STRUT_MASS = 0.16


def step_cost(system, kind: str, steps: int) -> float:
    """Median wall time (s) of one RK4 step with the callback ``kind`` (none, compiled, python)."""
    import mujoco

    m = system.model
    d = mujoco.MjData(m)
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    m.opt.timestep = 1e-4
    F = np.array([0, 0, 20.0, 0, 1.0, 0], dtype=complex)
    times = []
    for _ in range(3):
        d.qpos[:] = m.qpos0
        d.qvel[:] = 0.0
        d.time = 0.0
        if kind == "compiled":
            ctx = compiled_mount_forces(system, d, damping=True, harmonic=(F, 2 * math.pi * 50, 0.1))
        elif kind == "python":
            ctx = harmonic._forces(system, d, ([0.0] * 3, [0.0] * 3), (F, 2 * math.pi * 50, 0.1), "python")
        else:
            ctx = None
        t0 = time.perf_counter()
        if ctx is None:
            for _ in range(steps):
                mujoco.mj_step(m, d)
        else:
            with ctx:
                for _ in range(steps):
                    mujoco.mj_step(m, d)
        times.append((time.perf_counter() - t0) / steps)
    return statistics.median(times)


def crosscheck(callback: str):
    """The three-frequency check of the user's band with ``callback``: (wall s, check)."""
    original = harmonic.harmonic_response
    harmonic.harmonic_response = functools.partial(original, callback=callback)
    try:
        model = read_model(MODEL)
        options = Options(strut_mass=STRUT_MASS)
        system = analyse(model, [], options=options)
        rpm = np.arange(700.0, 6500.1, 50.0)
        f = 2 * rpm / 60
        exc = inline4_excitation(0.5, 43.0, 140.0, band(rpm=rpm, order=2.0, engine=True))
        assert np.allclose(exc.frequencies_Hz, f)
        run = run_frf(system, None, exc)
        t0 = time.perf_counter()
        check = frf_crosscheck(model, options, exc.direction, None, band_frequencies(run),
                               dynamic=True, printed=run)
        return time.perf_counter() - t0, check
    finally:
        harmonic.harmonic_response = original


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=4000)
    args = ap.parse_args()
    print(f"CPU: {cpu_name()}")
    system = build_system(read_model(MODEL), strut_mass=STRUT_MASS)
    t0 = time.perf_counter()
    step_cost(system, "compiled", 10)  # numba compiles the callback once per process
    print(f"first compiled use (numba compiles the callback): {time.perf_counter() - t0:.2f} s")
    costs = {k: step_cost(system, k, args.steps) for k in ("none", "compiled", "python")}
    print("one RK4 step (us): " + ", ".join(f"{k} {1e6 * v:.1f}" for k, v in costs.items())
          + f"; compiled / bare {costs['compiled'] / costs['none']:.1f}x, python / bare "
            f"{costs['python'] / costs['none']:.1f}x, python / compiled {costs['python'] / costs['compiled']:.1f}x")
    results = {k: crosscheck(k) for k in ("compiled", "python")}
    for k, (wall, check) in results.items():
        rows = ", ".join(f"{r.frequency_Hz:.4g} Hz {r.worst[1]:.2e} ({r.mujoco.steps} steps)" for r in check.rows)
        print(f"cross-check, {k} callback: {wall:.2f} s; {rows}; all agree {check.all_agree}")
    print(f"python / compiled: {results['python'][0] / results['compiled'][0]:.1f}x")
    a, b = (results[k][1] for k in ("compiled", "python"))
    same = max(abs(x.worst[1] - y.worst[1]) for x, y in zip(a.rows, b.rows))
    print(f"largest difference of the two callbacks' agreement figures: {same:.1e}")
    assert same < 1e-8


if __name__ == "__main__":
    main()
