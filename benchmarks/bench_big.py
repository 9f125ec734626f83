"""Benchmark: a large sweep (default 10^6 LHS designs x 6 cases of the paper model) to
Parquet on the default workers, with the wall time, the CPU time and the peak memory of the
main process and of its workers measured apart.

    PYTHONPATH=. python benchmarks/bench_big.py [--designs 1000000] [--workers 2] [--engine compiled]
                                                [--out DIR]

``pms sweep models/shangguan2011.toml <the LHS study of models/studies/shangguan2011_lhs.toml
with --designs samples> -o DIR/big.parquet`` runs in a child process, which reports at its
end its own peak resident set (``getrusage(RUSAGE_SELF).ru_maxrss``: the main process alone)
and the largest of its reaped children's (``RUSAGE_CHILDREN``: the worker processes), and
the CPU time of each.  Printed: wall, CPU (user + system) of the main process and of the
workers, the two peaks, the table's size, and the load average before and after.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "shangguan2011.toml"
STUDY = ROOT / "models" / "studies" / "shangguan2011_lhs.toml"

CHILD = """
import json, resource, sys
from pms.cli.main import main
try:
    code = main(sys.argv[1:])
finally:
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    print("BENCH_BIG " + json.dumps({"main_rss_MB": me.ru_maxrss / 1024, "main_cpu_s": me.ru_utime + me.ru_stime,
          "worker_rss_MB": kids.ru_maxrss / 1024, "worker_cpu_s": kids.ru_utime + kids.ru_stime}), file=sys.stderr)
sys.exit(code)
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=1_000_000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--engine", default="compiled")
    ap.add_argument("--out", default=None, help="folder of the table (default: a temporary one, removed)")
    a = ap.parse_args()
    text = re.sub(r"(?m)^samples = \d+", f"samples = {a.designs}", STUDY.read_text())
    with tempfile.TemporaryDirectory(dir=a.out) as tmp:
        study = Path(tmp) / "study.toml"
        study.write_text(text)
        table = Path(tmp) / "big.parquet"
        cmd = [sys.executable, "-c", CHILD, "sweep", str(MODEL), str(study), "-o", str(table),
               "--workers", str(a.workers), "--engine", a.engine]
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        load0 = os.getloadavg()
        t0 = time.perf_counter()
        run = subprocess.run(cmd, capture_output=True, text=True, env=env)
        wall = time.perf_counter() - t0
        load1 = os.getloadavg()
        figures = next((json.loads(line.split(" ", 1)[1]) for line in run.stderr.splitlines()
                        if line.startswith("BENCH_BIG ")), None)
        if run.returncode != 0 or figures is None:
            sys.exit(f"pms sweep failed ({run.returncode}): {run.stderr[-2000:]}")
        size = table.stat().st_size
    converged = next((line for line in run.stdout.splitlines() if line.startswith("Converged")), "")
    print(f"{a.designs} designs x 6 cases, {a.workers} workers, engine {a.engine}: wall {wall:.1f} s "
          f"({wall / (a.designs * 6) * 1e6:.1f} us per design-case); CPU main {figures['main_cpu_s']:.1f} s, "
          f"workers {figures['worker_cpu_s']:.1f} s; peak RSS main {figures['main_rss_MB']:.0f} MB, "
          f"largest worker {figures['worker_rss_MB']:.0f} MB; table {size / 1e9:.2f} GB; "
          f"load average {load0[0]:.1f} before, {load1[0]:.1f} after")
    print(converged)


if __name__ == "__main__":
    main()
