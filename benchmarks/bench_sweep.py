"""Benchmark: design sweeps (designs x load cases of the paper model) and the exact
kinematics, each beside baselines measured in the same run.

    python benchmarks/bench_sweep.py [--designs N] [--loop N] [--plain N] [--exact-cases N] [--engines]
                                     [--kinematics paper|exact]

Figures, per design and load case (us) unless said otherwise:

1. the batched solve of N designs in one process (``batch.solve_designs`` + the table of
   ``pms sweep``, ``sweep.run_chunk``), for a study that varies curve scales only (shared
   geometry) and one that also moves a mount (per-design geometry);
2. ``pms sweep`` end to end (process start, local worker processes, Parquet written), wall
   time per design-case with the default workers and with one;
3. baseline A: a loop of ``analyse`` on models edited by ``dataclasses.replace``
   (``design.apply_design``) and their CSV rows (``output.to_csv``), over ``--loop`` designs;
4. baseline B: the paper's plain method, the range iteration (``--method range-iteration``),
   over ``--plain`` designs;
5. exact kinematics on ``--exact-cases`` random load cases of the paper model: ``analyse``
   with the analytic Jacobian (today's) against the same solve with the stacked
   finite-difference Jacobian (before), ms per case.

With ``--engines`` it measures only the engines, in one run: ``pms sweep`` of N LHS designs
(a mount moved, curve scales) x 6 cases of the paper model, one worker, warm kernel cache,
per design-case end to end less the process start-up (a 2-design sweep with the same
engine, run alternately with it), with the numpy engine and the compiled one, each as the
command run in this process (``pms.cli.main.main``: everything the command does, the
interpreter's start-up and imports excluded; the figure the targets speak of) and as two
processes (whose difference also carries the start-up's own spread), and in this
process the same chunk (``sweep.run_chunk``) and the same sweep less a 2-design one
(``run_sweep``, the table written, the kernels already loaded: the start-up's own spread,
about 0.1 s of CPU under load, does not enter it), beside the paper's plain method (the range
iteration, ``analyse`` on the edited models); then the same compiled sweep on
models/transverse_3mount_measured.toml (pchip and loop-mean curves) against that model with
every measured curve replaced by its five-range fit (``fit.fit_five_range``), end to end and
as one chunk in this process.  With
``--kinematics exact`` these sweeps use the exact kinematics (the plain baseline stays the
paper's range iteration).

Each wall figure is the median of ``--repeat`` runs, each CPU figure the least (other jobs
on the machine only add to it); the ratios are baseline / ours.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from timing import cpu_name, median_time

from pms_analytic.statics.analysis import analyse
from pms_analytic.statics.batch import solve_designs
from pms_analytic.model.design import apply_design
from pms_analytic.statics.exact import ExactKinematics
from pms_analytic.model.model import LoadCase
from pms_analytic.model.options import Options
from pms_analytic.model.output import to_csv
from pms_analytic.model.reader import read_model
from pms_analytic.model.study import designs, parse_study

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "shangguan2011.toml"

SCALES = """
[[parameter]]
name = "engine_kw"
target = "engine.translational.w"
scale = [0.85, 1.15]

[[parameter]]
name = "trans_kv"
target = "transmission.translational.v"
scale = [0.85, 1.15]

[[parameter]]
name = "strut_ku"
target = "torque_strut/mount1.translational.u"
scale = [0.85, 1.15]
"""
POSITION = """
[[parameter]]
name = "engine_z"
target = "engine.position.z"
offset = [-10.0, 10.0]
"""


def study_text(n: int, geometry: bool) -> str:
    return f'[study]\nmethod = "lhs"\nsamples = {n}\nseed = 7\n' + SCALES + (POSITION if geometry else "")






class FiniteDifferenceExact(ExactKinematics):
    """The exact kinematics as it was: no Jacobian, so the solver differences the residual
    (every column in one stacked call)."""

    analytic_jacobian = False

    def residual(self, x, rows, segments=None, jacobian=True):
        return super().residual(x, rows, segments, jacobian=False)[0], None


def random_cases(model, n: int, seed: int = 1) -> tuple[LoadCase, ...]:
    """n load cases: each of the paper's six scaled by U(0.3, 1) plus a random load of up to
    a fifth of its size in every direction."""
    rng = np.random.default_rng(seed)
    base = model.load_cases
    out = []
    for i in range(n):
        c = base[i % len(base)]
        s = rng.uniform(0.3, 1.0)
        big = max(np.abs(c.force).max(), 1.0)
        bigm = max(np.abs(c.moment).max(), 1.0)
        out.append(LoadCase(f"r{i}", c.force * s + rng.uniform(-0.2, 0.2, 3) * big * s,
                            c.moment * s + rng.uniform(-0.2, 0.2, 3) * bigm * s))
    return tuple(out)


def mount_study_text(model, n: int) -> str:
    """An LHS study of any model: its first mount's vertical rate and its last mount's
    height, a 10 % load scale."""
    m = [mt.name for mt in model.mounts]
    return (f'[study]\nmethod = "lhs"\nsamples = {n}\nseed = 7\n'
            f'[[parameter]]\nname = "kw"\ntarget = "{m[0]}.translational.w"\nscale = [0.85, 1.15]\n'
            f'[[parameter]]\nname = "z"\ntarget = "{m[-1]}.position.z"\noffset = [-5.0, 5.0]\n'
            '[[parameter]]\nname = "loads"\ntarget = "loads"\nscale = [0.9, 1.1]\n')


def five_range_twin(model):
    """The model with every measured (pchip or tabulated) curve replaced by its five-range fit."""
    from dataclasses import replace

    from pms_analytic.model.curves import Curve, five_range
    from pms_analytic.model.fit import fit_five_range

    def fitted(c):
        if isinstance(c, Curve) and c.kind in ("five-range", "linear"):
            return c
        lo, hi = c.data_range
        x = np.linspace(lo, hi, 200)
        f = fit_five_range([(xi, c.force(xi)) for xi in x])
        return five_range(f.stiffness, f.tuning)

    mounts = tuple(replace(m, translational=tuple(fitted(c) for c in m.translational),
                           rotational=tuple(fitted(c) for c in m.rotational)) for m in model.mounts)
    return replace(model, mounts=mounts)


def alternately(once, first, second, repeat: int) -> tuple[list, list]:
    """``once`` of ``first`` and of ``second`` taken in turns ``repeat`` times, after one
    untimed run of each (imports, caches): the two lists of what it returned, so that a load
    change on the machine falls on both alike."""
    once(first)
    once(second)
    a, b = [], []
    for _ in range(repeat):
        a.append(once(first))
        b.append(once(second))
    return a, b


def sweep_net(model_path: Path, study_path: Path, tiny_path: Path, engine: str, out: Path,
              repeat: int, kinematics: str = "paper") -> tuple[float, float, float, float]:
    """``pms sweep`` with one worker of the study and of a 2-design one (the process start-up,
    reading, kernel loading and writing that do not grow with the designs), run alternately
    ``repeat`` times after one warm-up each (which also fills the kernel cache): (median wall
    of the study, median wall of the tiny one, least CPU (user + system) of the study, least
    CPU of the tiny one), s.  On a shared machine the least CPU is the steadier figure: other
    jobs add to it, never take from it, while the wall time also counts the waits for a core."""
    import resource

    def cmd(study: Path) -> list[str]:
        return [sys.executable, "-m", "pms.cli.main", "sweep", str(model_path), str(study), "-o", str(out),
                "--workers", "1", "--engine", engine, "--kinematics", kinematics]

    def once(study: Path) -> tuple[float, float]:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(cmd(study), check=True, capture_output=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        return wall, after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime

    big, tiny = alternately(once, study_path, tiny_path, repeat)
    return (float(np.median([w for w, _ in big])), float(np.median([w for w, _ in tiny])),
            min(c for _, c in big), min(c for _, c in tiny))


def in_process(model, st, V, engine: str, repeat: int, kinematics: str = "paper") -> float:
    """Least CPU time per design-case of one chunk of every design in this process
    (``sweep.run_chunk``: the batch, the requirements, the table encoded as Parquet), s."""
    from pms.studies.sweep import ChunkJob, run_chunk

    job = ChunkJob(0, model, Options(engine=engine, kinematics=kinematics), st.parameters, V, 0, False, ())
    run_chunk(job)
    best = np.inf
    for _ in range(repeat):
        c0 = time.process_time()
        run_chunk(job)
        best = min(best, time.process_time() - c0)
    return best / (len(V) * len(model.load_cases))


def warm_sweep(big: Path, tiny: Path, rows: int, engine: str, out: Path, repeat: int,
               kinematics: str = "paper") -> float:
    """``run_sweep`` (what ``pms sweep`` runs, the table written to ``out``) of the study and
    of the 2-design one in this process once the kernels are loaded, alternately ``repeat``
    times: the least CPU of the study less the least of the tiny one, per design-case of the
    study's ``rows`` (designs x cases), s.
    The process start-up (interpreter, imports, the kernels' cache) is not in it, and the
    difference is not buried under that start-up's own spread."""
    from pms.studies.run import run_sweep

    opts = Options(engine=engine, kinematics=kinematics)

    def once(study: Path) -> float:
        c0 = time.process_time()
        run_sweep(MODEL, study, opts, executor=1, out=out)
        return time.process_time() - c0

    a, b = alternately(once, big, tiny, repeat)
    return (min(a) - min(b)) / rows


def command_net(model_path: Path, big: Path, tiny: Path, rows: int, engine: str, out: Path, repeat: int,
                kinematics: str = "paper") -> tuple[float, float]:
    """``pms sweep`` itself (``pms.cli.main.main``: the files read, the designs drawn, every
    chunk solved, the Parquet table written and synced, the summary printed) in this process,
    of the study and of the 2-design one alternately ``repeat`` times after a warm-up of
    each, one worker: (median wall, least CPU) of the study less those of the tiny one, per
    design-case of the study's ``rows``, s.  End to end without the process start-up
    (interpreter, imports, the kernels' cache), which is the same for both and whose own
    spread (+-75 ms between runs) the difference of two processes carries."""
    import contextlib
    import io

    from pms.cli.main import main as pms

    def once(study: Path) -> tuple[float, float]:
        c0, t0 = time.process_time(), time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):
            status = pms(["sweep", str(model_path), str(study), "-o", str(out), "--workers", "1", "--engine", engine,
                          "--kinematics", kinematics])
        assert status == 0, status
        return time.perf_counter() - t0, time.process_time() - c0

    a, b = alternately(once, big, tiny, repeat)
    return ((float(np.median([w for w, _ in a])) - float(np.median([w for w, _ in b]))) / rows,
            (min(c for _, c in a) - min(c for _, c in b)) / rows)


def engines(args) -> None:
    """The ``--engines`` benchmark (module docstring)."""
    from pms_analytic.model.writer import model_toml

    model = read_model(MODEL)
    K = len(model.load_cases)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        big, tiny = tmp / "study.toml", tmp / "tiny.toml"
        big.write_text(study_text(args.designs, True))
        tiny.write_text(study_text(2, True))
        st = parse_study(study_text(args.designs, True), model)
        V = designs(st)
        net, cpu, inner, warm, cmd, cmd_cpu = {}, {}, {}, {}, {}, {}
        for engine in ("numpy", "compiled"):
            t, t0, c, c0 = sweep_net(MODEL, big, tiny, engine, tmp / "t.parquet", args.repeat, args.kinematics)
            net[engine], cpu[engine] = (t - t0) / (args.designs * K), (c - c0) / (args.designs * K)
            cmd[engine], cmd_cpu[engine] = command_net(MODEL, big, tiny, args.designs * K, engine, tmp / "c.parquet",
                                                       args.repeat, args.kinematics)
            inner[engine] = in_process(model, st, V, engine, args.repeat, args.kinematics)
            warm[engine] = warm_sweep(big, tiny, args.designs * K, engine, tmp / "w.parquet", args.repeat,
                                       args.kinematics)
            print(f"pms sweep, {args.kinematics} kinematics, {engine:8s} engine: {t:7.2f} s (least CPU {c:6.2f} s), start-up {t0:5.2f} s "
                  f"({c0:5.2f} s); in one process {inner[engine] * 1e6:.1f} us CPU per design-case; "
                  f"load average {os.getloadavg()[0]:.1f}")
        for what, fig in (("one chunk in this process (run_chunk)", inner),
                          ("run_sweep in this process, less a 2-design one", warm)):
            print(f"  {what}, least CPU: compiled {fig['compiled'] * 1e6:.1f} us, numpy {fig['numpy'] * 1e6:.1f} us "
                  f"per design-case, numpy / compiled = {fig['numpy'] / fig['compiled']:.1f}")
        m = min(args.plain, len(V))
        plain_opts = Options(method="range-iteration")
        c_start = time.process_time()
        t_plain = median_time(lambda: [analyse(apply_design(model, st.parameters, V[d]), options=plain_opts)
                                       for d in range(m)], 1) / (m * K)
        c_plain = (time.process_time() - c_start) / (m * K)
        print(f"  {'what':62s} {'us per design-case':>19s} {'(CPU)':>8s} {'numpy / it':>11s} {'(CPU)':>7s} "
              f"{'plain / it':>11s} {'(CPU)':>7s}")
        for name, t, c, ref, ref_cpu in (
                ("pms sweep, compiled engine (in this process)", cmd["compiled"], cmd_cpu["compiled"], cmd, cmd_cpu),
                ("pms sweep, numpy engine (in this process)", cmd["numpy"], cmd_cpu["numpy"], cmd, cmd_cpu),
                ("pms sweep, compiled engine (processes)", net["compiled"], cpu["compiled"], net, cpu),
                ("pms sweep, numpy engine (processes)", net["numpy"], cpu["numpy"], net, cpu),
                (f"the paper's range iteration ({m} designs)", t_plain, c_plain, cmd, cmd_cpu)):
            print(f"  {name:62s} {t * 1e6:19.1f} {c * 1e6:8.1f} {ref['numpy'] / t:11.1f} {ref_cpu['numpy'] / c:7.1f} "
                  f"{t_plain / t:11.0f} {c_plain / c:7.0f}")
        print("  (in this process: the pms sweep command less a 2-design one, its start-up excluded; processes: two "
              "pms sweep processes, start-up spread included)")

        measured = read_model(ROOT / "models" / "transverse_3mount_measured.toml")
        twin = tmp / "five_range.toml"
        twin.write_text(model_toml(five_range_twin(measured), "five-range fits of the measured curves"))
        (tmp / "ms.toml").write_text(mount_study_text(measured, args.designs))
        (tmp / "mt.toml").write_text(mount_study_text(measured, 2))
        Km = len(measured.load_cases)
        per, per_cpu = {}, {}
        for name, path in (("measured curves (pchip, loop mean)", ROOT / "models" / "transverse_3mount_measured.toml"),
                           ("their five-range fits", twin)):
            t, t0, c, c0 = sweep_net(path, tmp / "ms.toml", tmp / "mt.toml", "compiled", tmp / "m.parquet", args.repeat,
                                     args.kinematics)
            per[name], per_cpu[name] = (t - t0) / (args.designs * Km), (c - c0) / (args.designs * Km)
            print(f"  transverse_3mount_measured, {name:36s} {per[name] * 1e6:7.1f} us per design-case "
                  f"({per_cpu[name] * 1e6:.1f} CPU)")
        (a, b), (ac, bc) = per.values(), per_cpu.values()
        print(f"  measured / five-range, processes: {a / b:.2f}x ({ac / bc:.2f}x CPU); load average "
              f"{os.getloadavg()[0]:.1f}")
        here = {name: command_net(path, tmp / "ms.toml", tmp / "mt.toml", args.designs * Km, "compiled",
                                  tmp / "mc.parquet", args.repeat, args.kinematics)
                for name, path in (("measured", ROOT / "models" / "transverse_3mount_measured.toml"),
                                   ("five-range", twin))}
        (a, ac), (b, bc) = here.values()
        print(f"  the pms sweep command in this process, less a 2-design one: measured {a * 1e6:.1f} us ({ac * 1e6:.1f} "
              f"CPU), five-range {b * 1e6:.1f} us ({bc * 1e6:.1f} CPU) per design-case: {a / b:.2f}x ({ac / bc:.2f}x CPU)")
        # the same comparison in this process (one chunk of every design, least CPU): free of
        # the start-up's spread, which the difference of two pms sweep runs carries
        chunk = {}
        for name, m in (("measured", measured), ("five-range", read_model(twin))):
            sm = parse_study(mount_study_text(m, args.designs), m)  # the same designs (the same seed)
            chunk[name] = in_process(m, sm, designs(sm), "compiled", args.repeat, args.kinematics)
        print(f"  one chunk in this process, least CPU: measured {chunk['measured'] * 1e6:.1f} us, five-range "
              f"{chunk['five-range'] * 1e6:.1f} us per design-case: {chunk['measured'] / chunk['five-range']:.2f}x")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=2000)
    ap.add_argument("--loop", type=int, default=100)
    ap.add_argument("--plain", type=int, default=3)
    ap.add_argument("--exact-cases", type=int, default=400)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--engines", action="store_true", help="only the engines' comparison (module docstring)")
    ap.add_argument("--kinematics", choices=("paper", "exact"), default="paper",
                    help="the kinematics of the --engines sweeps (the plain baseline is the paper's)")
    args = ap.parse_args()
    model = read_model(MODEL)
    K = len(model.load_cases)
    opts = Options()
    print(f"machine: {cpu_name()}, {os.cpu_count()} cores, {platform.python_implementation()} "
          f"{platform.python_version()}, numpy {np.__version__}; load average {os.getloadavg()[0]:.1f}")
    print(f"model: {MODEL.name}, {K} load cases; {args.designs} designs (LHS)")
    if args.engines:
        engines(args)
        return

    from pms.studies.sweep import ChunkJob, run_chunk

    rows = []
    for geometry in (False, True):
        st = parse_study(study_text(args.designs, geometry), model)
        V = designs(st)
        job = ChunkJob(0, model, opts, st.parameters, V, 0, False, ())
        out = run_chunk(job)
        assert out.rows_not_converged == 0
        t = median_time(lambda job=job: run_chunk(job), args.repeat) / (len(V) * K)
        rows.append(("batch, one process, " + ("per-design geometry" if geometry else "shared geometry"), t))
        if geometry:
            V_geo, st_geo = V, st

    with tempfile.TemporaryDirectory() as tmp:
        sp = Path(tmp) / "study.toml"
        sp.write_text(study_text(args.designs, True))
        tiny = Path(tmp) / "tiny.toml"
        tiny.write_text(study_text(2, True))
        start = [sys.executable, "-m", "pms.cli.main", "sweep", str(MODEL), str(tiny), "-o", str(Path(tmp) / "s.parquet")]
        t_start = median_time(lambda: subprocess.run(start, check=True, capture_output=True), args.repeat)
        for workers in (None, 1):
            cmd = [sys.executable, "-m", "pms.cli.main", "sweep", str(MODEL), str(sp), "-o", str(Path(tmp) / "t.parquet")]
            cmd += ["--workers", str(workers)] if workers else []
            t = median_time(lambda cmd=cmd: subprocess.run(cmd, check=True, capture_output=True), args.repeat)
            rows.append((f"pms sweep end to end, {'default workers' if workers is None else '1 worker'}, Parquet",
                         t / (args.designs * K)))
            rows.append(("  the same less its start-up (a 2-design sweep: "
                         f"{t_start:.2f} s)", (t - t_start) / (args.designs * K)))

    n = min(args.loop, len(V_geo))

    def loop():
        for d in range(n):
            res = analyse(apply_design(model, st_geo.parameters, V_geo[d]), options=opts)
            to_csv(res)

    t_loop = median_time(loop, args.repeat) / (n * K)
    m = min(args.plain, len(V_geo))
    plain_opts = Options(method="range-iteration")

    def plain():
        for d in range(m):
            analyse(apply_design(model, st_geo.parameters, V_geo[d]), options=plain_opts)

    t_plain = median_time(plain, 1) / (m * K)
    print()
    print(f"{'what':62s} {'us per design-case':>20s} {'loop / it':>10s} {'plain / it':>11s}")
    for name, t in rows:
        print(f"{name:62s} {t * 1e6:20.1f} {t_loop / t:10.1f} {t_plain / t:11.0f}")
    print(f"{'baseline A: loop of analyse on replace()d models + CSV rows':62s} {t_loop * 1e6:20.1f}")
    print(f"{'baseline B: plain paper method (range iteration)':62s} {t_plain * 1e6:20.1f}")

    cases = random_cases(model, args.exact_cases)
    rmodel = type(model)(model.name, model.source, model.gravity, model.powertrain, model.mounts, model.struts, cases)
    import pms_analytic.statics.batch as batch

    def exact_with(cls):
        saved = batch.KINEMATICS["exact"]
        batch.KINEMATICS["exact"] = cls
        try:
            return analyse(rmodel, options=Options(kinematics="exact"))
        finally:
            batch.KINEMATICS["exact"] = saved

    new = exact_with(ExactKinematics)
    old = exact_with(FiniteDifferenceExact)
    ok_new = sum(c.converged for c in new.cases)
    ok_old = sum(c.converged for c in old.cases)
    diff = max(max(abs(a - b) for a, b in zip(cn.cg_translation_mm, co.cg_translation_mm))
               for cn, co in zip(new.cases, old.cases) if cn.converged and co.converged)
    t_new = median_time(lambda: exact_with(ExactKinematics), args.repeat) / len(cases)
    t_old = median_time(lambda: exact_with(FiniteDifferenceExact), args.repeat) / len(cases)
    print()
    print(f"exact kinematics, analyse on {len(cases)} random cases (converged: {ok_new} analytic, {ok_old} differences; "
          f"CG agrees to {diff:.1e} mm)")
    print(f"  analytic Jacobian (now):            {t_new * 1e3:8.3f} ms per case")
    print(f"  finite-difference Jacobian (before): {t_old * 1e3:8.3f} ms per case   before / now = {t_old / t_new:.1f}x")
    st_exact = parse_study(study_text(200, True), model)
    Ve = designs(st_exact)
    t_sweep_exact = median_time(lambda: solve_designs(model, Options(kinematics="exact"), st_exact.parameters, Ve),
                                1) / (len(Ve) * K)
    print(f"  exact sweep, batch of {len(Ve)} designs:   {t_sweep_exact * 1e3:8.3f} ms per design-case")


if __name__ == "__main__":
    main()
