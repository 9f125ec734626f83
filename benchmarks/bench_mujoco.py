"""Benchmark: MuJoCo static settling and MuJoCo Newton per load case of the paper model,
beside the analytic solves measured in the same run (median of N repetitions each); then
the cost of a time step of ``simulate`` (mount forces and damping in the callback).

    python benchmarks/bench_mujoco.py [--repeat N] [--strut generic|simplified]

Targets: settle <= 0.2 s per case, MuJoCo Newton <= 20 ms per case.
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings
from pathlib import Path


from timing import cpu_name, median_time

from pms_analytic.statics.analysis import analyse
from pms_analytic.model.reader import read_model
from pms_mujoco.dynamics import simulate
from pms_mujoco.statics import newton_static, settle
from pms_mujoco.system import build_system

MODEL = Path(__file__).resolve().parents[1] / "models" / "shangguan2011.toml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--strut", default="generic", choices=("generic", "simplified"))
    args = ap.parse_args()
    model = read_model(MODEL)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        system = build_system(model, strut=args.strut)
        t_build = time.perf_counter() - t0
    names = [c.name for c in model.load_cases]
    print(f"machine: {cpu_name()}; MJCF generation + compile + preload: {t_build * 1e3:.1f} ms (first call, "
          "includes the MuJoCo import)")
    print(f"{'case':20s} {'paper ms':>9s} {'exact ms':>9s} {'settle ms':>10s} {'steps':>6s} {'newton ms':>10s} "
          f"{'it':>3s} {'settle/exact':>13s} {'newton/exact':>13s}")
    rows = []
    for name in names:
        t_paper = median_time(lambda name=name: analyse(model, [name], strut=args.strut), args.repeat)
        t_exact = median_time(lambda name=name: analyse(model, [name], kinematics="exact", strut=args.strut),
                              args.repeat)
        s = settle(system, name)
        n = newton_static(system, name)
        assert s.converged and n.converged, (s.message, n.message)
        t_settle = median_time(lambda name=name: settle(system, name), args.repeat)
        t_newton = median_time(lambda name=name: newton_static(system, name), args.repeat)
        rows.append((t_paper, t_exact, t_settle, t_newton))
        print(f"{name:20s} {t_paper * 1e3:9.2f} {t_exact * 1e3:9.2f} {t_settle * 1e3:10.1f} {s.iterations:6d} "
              f"{t_newton * 1e3:10.2f} {n.iterations:3d} {t_settle / t_exact:13.1f} {t_newton / t_exact:13.2f}")
    med = [statistics.median(r[k] for r in rows) for k in range(4)]
    print(f"{'median':20s} {med[0] * 1e3:9.2f} {med[1] * 1e3:9.2f} {med[2] * 1e3:10.1f} {'':6s} {med[3] * 1e3:10.2f}"
          f" {'':3s} {med[2] / med[1]:13.1f} {med[3] / med[1]:13.2f}")
    print(f"worst case: settle {max(r[2] for r in rows) * 1e3:.1f} ms (target 200), "
          f"newton {max(r[3] for r in rows) * 1e3:.2f} ms (target 20)")
    print("(paper and exact: one case through the whole model chain, assembly and static step included)")
    hist = simulate(system, "large_torque", ramp_s=0.0, duration_s=0.05)
    print(f"simulate: {hist.steps} steps of {hist.dt:.3g} s (the written timestep) in {hist.wall_s * 1e3:.0f} ms, "
          f"{hist.wall_s / hist.steps * 1e6:.0f} us per step")


if __name__ == "__main__":
    main()
