"""Benchmark: ``pms layout`` and ``pms view`` on the paper's model, as a user runs them (a fresh
process each: the imports are part of what a user waits for), beside a baseline measured in
the same run: ``pms solve`` of the same model (a fresh process too).

    python benchmarks/bench_figures.py [--repeat R]

Prints, median over R runs, the wall and CPU time of each command (CPU: the child's user +
system time, the steadier figure on a loaded machine), their ratio to the baseline, the load
average, and the size of the HTML page.  Target (issue: "seconds, not minutes"): each under
10 s of CPU.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from timing import cpu_name

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "shangguan2011.toml"
TARGET_CPU_S = 10.0


def run(args: list[str]) -> tuple[float, float]:
    """(wall s, CPU s) of one ``pms`` command in a fresh process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "pms.cli.main", *args], check=True, capture_output=True,
                   env={**os.environ, "PYTHONPATH": str(ROOT)})
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> None:
    """Run the benchmark and print its table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        page = Path(tmp) / "view.html"
        commands = {"pms solve (baseline)": ["solve", str(MODEL), "-o", str(Path(tmp) / "s.txt")],
                    "pms layout": ["layout", str(MODEL), "-o", str(Path(tmp) / "l.png")],
                    "pms layout --case typical1": ["layout", str(MODEL), "--case", "typical1", "-o",
                                                   str(Path(tmp) / "c.png")],
                    "pms view": ["view", str(MODEL), "-o", str(page)]}
        times = {k: [run(v) for _ in range(a.repeat)] for k, v in commands.items()}
        size = page.stat().st_size
    base = statistics.median(c for _, c in times["pms solve (baseline)"])
    print(f"{cpu_name()}; load average {os.getloadavg()[0]:.1f}; median of {a.repeat}")
    for k, t in times.items():
        wall, cpu = statistics.median(w for w, _ in t), statistics.median(c for _, c in t)
        print(f"{k:28s} wall {wall:6.2f} s  CPU {cpu:6.2f} s  CPU / baseline {cpu / base:5.2f}"
              + ("" if "baseline" in k else f"  {'meets' if cpu <= TARGET_CPU_S else 'MISSES'} {TARGET_CPU_S:g} s"))
    print(f"pms view page: {size / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
