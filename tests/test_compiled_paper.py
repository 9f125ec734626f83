"""The compiled engine (pms_analytic.statics.compiled.paper, compiled_static) gives what the numpy
engine gives: on every example model with designs that scale, move and turn mounts, scale
the mass and the loads, under every strut model and rotational set, and on the random models
of the property-based tests.  Every number to 1e-10 mm (deg) and 1e-8 N (N m), every flag,
range and iteration count identical.

The kernels compile once per test session from an empty cache (about 20-40 s of CPU under
load); the example counts are bounded to keep the run short.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pms_analytic.statics.batch import solve_designs
from pms_analytic.model.model import ModelError, load_matrix
from pms_analytic.model.options import Options
from pms_analytic.model.reader import parse_model, read_model
from pms_analytic.model.study import designs, parse_study
from pms_analytic.model.units import MM

from .conftest import FUZZ_COUNTS, ROOT, models
from .engines import round_off_spread

EXAMPLE_MODELS = sorted((ROOT / "models").glob("*.toml"))
MM_TOL = 1e-10  #: mm and deg
N_TOL = 1e-8  #: N and N m
OPTION_SETS = (dict(strut="generic", rotational="all"), dict(strut="generic", rotational="strut-mount1"),
               dict(strut="generic", rotational="none"), dict(strut="simplified"))
#: random models of the property-based part; PMS_FUZZ_EXAMPLES raises it for a long run
FUZZ_EXAMPLES = min(int(os.environ.get("PMS_FUZZ_EXAMPLES", "25")), 200)

LARGEST: dict[str, float] = {}  #: the largest differences seen, for the terminal summary


def rotation_tol_deg(model) -> float:
    """MM_TOL as a rotation (deg): a rotation moves every point of the model by at most
    itself times the model's size L (the largest distance of a mount from the CG), so two
    rotations that agree to MM_TOL / L put every point within MM_TOL of each other; at least
    MM_TOL deg (the bound of models larger than 0.57 m).  On a model a few mm across the
    rotations carry the conditioning of mm-long lever arms (round-off of 1e-16 m in the
    static step turns into 1e-10 deg there)."""
    size_mm = max(float(np.linalg.norm(np.asarray(m.position) - np.asarray(model.powertrain.cg))) / MM
                  for m in [*model.mounts, *(s.mount1 for s in model.struts), *(s.mount2 for s in model.struts)])
    return max(MM_TOL, float(np.degrees(MM_TOL / max(size_mm, 1e-300))))


def assert_same(a, b, rotation_tol: float = MM_TOL, spread: dict | None = None) -> None:
    """Two DesignResults agree: numbers to MM_TOL / N_TOL (rotations to ``rotation_tol``
    deg, see ``rotation_tol_deg``; NaN where the other is NaN), everything else exactly.
    The numbers and iteration counts of a case that did not converge (a stalled load
    stepping's last equilibrium below a limit point) are round-off's to decide: with
    ``spread`` (``engines.round_off_spread``: how far a 1e-14 change of the loads moves the
    numpy engine's own answers there) they are compared within ten times that (numbers) and
    twice it (iterations) where that is more."""
    stalled = ~a.converged
    spread = spread or {}
    for name, bound in (("cg_mm", MM_TOL), ("cg_deg", rotation_tol), ("deflection_mm", MM_TOL),
                        ("rotation_deg", rotation_tol),
                        ("force_N", N_TOL), ("moment_Nm", N_TOL), ("max_residual", N_TOL)):
        x, y = getattr(a, name), getattr(b, name)
        assert np.array_equal(np.isnan(x), np.isnan(y)), name
        d = np.abs(x - y)
        case_stalled = stalled[(...,) + (None,) * (d.ndim - 2)]  # (D, K) against each number of a case
        diff = float(np.max(d, initial=0.0, where=~np.isnan(x) & ~case_stalled))
        LARGEST[name] = max(LARGEST.get(name, 0.0), diff)
        assert diff <= bound, f"{name}: the engines differ by {diff:.3g}"
        loose = max(bound, 10.0 * spread.get(name, 0.0))
        worst = float(np.max(d, initial=0.0, where=~np.isnan(x) & case_stalled))
        assert worst <= loose, f"{name}: the engines differ by {worst:.3g} in a case that did not converge"
    assert np.array_equal(a.iterations[~stalled], b.iterations[~stalled]), "iterations"
    assert np.abs(a.iterations - b.iterations)[stalled].max(initial=0) <= 2 * spread.get("iterations", 0.0), "iterations"
    for name in ("converged", "range_t", "range_r", "ill_posed", "unstable", "extrapolated",
                 "small_angle_exceeded", "static_converged"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.messages.keys() == b.messages.keys()
    for key, text in a.messages.items():  # a wall-clock limit's wording depends on the machine's load
        if "time limit" not in text + b.messages[key]:
            assert text == b.messages[key], key


def example_study(model, strut: str, samples: int = 10) -> str:
    """An LHS study of ``model``: a mount's vertical rate, another's height and orientation,
    a strut mount's axial rate (where there is one), the mass and the loads."""
    m = [mt.name for mt in model.mounts]
    text = [f'[study]\nmethod = "lhs"\nsamples = {samples}\nseed = 3\n',
            f'[[parameter]]\nname = "kw"\ntarget = "{m[0]}.translational.w"\nscale = [0.6, 1.4]\n',
            f'[[parameter]]\nname = "z"\ntarget = "{m[-1]}.position.z"\noffset = [-15.0, 15.0]\n',
            f'[[parameter]]\nname = "turn"\ntarget = "{m[-1]}.orientation.u"\nangle = [-20.0, 20.0]\n',
            '[[parameter]]\nname = "mass"\ntarget = "powertrain.mass"\nscale = [0.9, 1.1]\n',
            '[[parameter]]\nname = "loads"\ntarget = "loads"\nscale = [0.7, 1.3]\n']
    if model.struts and strut == "generic":
        s = model.struts[0].name
        text.append(f'[[parameter]]\nname = "ku"\ntarget = "{s}/mount1.translational.u"\nscale = [0.5, 1.5]\n')
    return "\n".join(text)


@pytest.mark.parametrize("path", EXAMPLE_MODELS, ids=lambda p: p.stem)
def test_engines_agree_on_the_example_models(path: Path):
    model = read_model(path)
    for opts in OPTION_SETS:
        study = parse_study(example_study(model, opts["strut"]), model)
        values = designs(study)
        a = solve_designs(model, Options(**opts), study.parameters, values)
        b = solve_designs(model, Options(engine="compiled", **opts), study.parameters, values)
        assert_same(a, b)
        assert a.converged.any()


def test_engines_agree_on_the_paper_sweep():
    """The paper's LHS study (models/studies/shangguan2011_lhs.toml), 200 designs."""
    model = read_model(ROOT / "models" / "shangguan2011.toml")
    study = parse_study((ROOT / "models" / "studies" / "shangguan2011_lhs.toml").read_text(), model)
    values = designs(study)[:200]
    a = solve_designs(model, Options(), study.parameters, values)
    b = solve_designs(model, Options(engine="compiled"), study.parameters, values)
    assert_same(a, b)
    assert a.converged.all() and a.extrapolated.any()


#: the random models' designs: the loads scaled and the first mount turned about its v axis
FUZZ_STUDY = ('[study]\nmethod = "lhs"\nsamples = 2\n[[parameter]]\nname = "loads"\ntarget = "loads"\n'
              'scale = [0.5, 1.5]\n[[parameter]]\nname = "turn"\ntarget = "m0.orientation.v"\nangle = [-20.0, 20.0]\n')


def test_engines_agree_on_random_models():
    counts = {"models": 0, "rows": 0, "converged": 0}

    @settings(max_examples=FUZZ_EXAMPLES, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(models(), st.sampled_from(["generic", "simplified"]), st.floats(0.5, 1.5), st.floats(-20.0, 20.0))
    def check(text, strut, load, angle):
        try:
            model = parse_model(text, "fuzz.toml")
        except ModelError:
            return
        params = parse_study(FUZZ_STUDY, model).parameters
        values = np.array([[1.0, 0.0], [load, angle]])
        a = solve_designs(model, Options(strut=strut), params, values)
        b = solve_designs(model, Options(strut=strut, engine="compiled"), params, values)
        assert_same(a, b, rotation_tol_deg(model), round_off_spread(model, Options(strut=strut), params, values, a))
        counts["models"] += 1
        counts["rows"] += a.converged.size
        counts["converged"] += int(a.converged.sum())

    try:
        check()
    finally:
        FUZZ_COUNTS.update({f"compiled vs numpy: {k}": v for k, v in counts.items()})
        FUZZ_COUNTS.update({f"compiled vs numpy: largest {k} difference (1e-15)": int(v * 1e15)
                            for k, v in LARGEST.items()})
    # what the comparison covered: most models read, and converged rows among them (how many
    # depends on the draws, which hypothesis does not repeat exactly from one environment to
    # another: 108 to 150 of 150 rows seen; the equality above holds on every row either way)
    assert counts["models"] >= FUZZ_EXAMPLES // 2 and counts["converged"] >= 0.5 * counts["rows"], counts


def test_parallel_variant_gives_the_serial_answers():
    from pms_analytic.statics import batch
    from pms_analytic.statics.compiled import paper as compiled_paper
    from pms_analytic.statics.assembly import assemble
    from pms_analytic.model.design import effects

    model = read_model(ROOT / "models" / "shangguan2011.toml")
    study = parse_study(example_study(model, "generic", 40), model)
    asm = assemble(model, "generic", "all")
    cases = list(model.load_cases)
    eff = effects(study.parameters, designs(study), asm.conns, [s.name for s in model.struts],
                  [c.name for c in cases])
    geo = batch.geometry(asm, eff)
    static = batch.static_steps_compiled(asm, geo, eff, model.gravity)
    base = load_matrix(cases)
    loads = (eff.load_scale[:, :, None] * base[None]).reshape(-1, 6)
    design = np.repeat(np.arange(40), len(cases))
    one = compiled_paper.solve(asm, geo, static, eff, loads, design)
    two = compiled_paper.solve(asm, geo, static, eff, loads, design, threads=2)
    for name in ("finished", "x", "e", "F", "M", "segments", "iterations", "max_residual", "unstable",
                 "extrapolated", "small_angle_exceeded"):
        assert np.array_equal(getattr(one, name), getattr(two, name)), name
    assert one.finished.all()


SOLVE = ("import sys, numpy as np\n"
         "from pms_analytic.statics.batch import solve_designs\n"
         "from pms_analytic.model.options import Options\n"
         "from pms_analytic.model.reader import read_model\n"
         "from pms_analytic.model.study import designs, parse_study\n"
         "m = read_model(sys.argv[1] if len(sys.argv) > 1 else 'models/shangguan2011.toml')\n"
         "st = parse_study('[study]\\nmethod = \"lhs\"\\nsamples = 3\\nseed = 1\\n[[parameter]]\\nname = \"k\"\\n"
         "target = \"engine.translational.w\"\\nscale = [0.8, 1.2]\\n', m)\n"
         "r = solve_designs(m, Options(engine='compiled'), st.parameters, designs(st))\n"
         "q = solve_designs(m, Options(), st.parameters, designs(st))\n"
         "print(float(np.max(np.abs(r.cg_mm - q.cg_mm))), bool(r.converged.all()))\n")


#: with no writable folder anywhere: every kernel of the package falls back to compiling in
#: memory (numba decides where to cache when a kernel is decorated: at import), and a kernel
#: so decorated compiles and runs (a small one: the batch kernel's own compilation in memory
#: is the same numba call, some 15 s of CPU); prints the kernels, those without a disk cache,
#: and the small kernel's answer
IN_MEMORY = ("import importlib\n"
             "from numba.core.caching import NullCache\n"
             "from numba.core.dispatcher import Dispatcher\n"
             "from pms_analytic.statics.compiled.driver import kernel\n"
             "ks = [v for m in ('driver', 'paper', 'exact', 'static')\n"
             "      for v in vars(importlib.import_module('pms_analytic.statics.compiled.' + m)).values()\n"
             "      if isinstance(v, Dispatcher)]\n"
             "from half_kernel import half\n"
             "ks.append(half)\n"
             "print(len(ks), sum(isinstance(k._cache, NullCache) for k in ks), half(1.0))\n")
HALF_KERNEL = "from pms_analytic.statics.compiled.driver import kernel\n\n\n@kernel\ndef half(x):\n    return 0.5 * x\n"


def _answer(proc: subprocess.CompletedProcess) -> tuple[float, bool]:
    assert proc.returncode == 0, proc.stderr
    diff, ok = proc.stdout.split()
    return float(diff), ok == "True"


def _as_user_without_rights() -> list[str]:
    """The command prefix that runs a subprocess where chmod a-w holds: nothing for an
    ordinary user, ``setpriv`` to 'nobody' for root (whom no permission bit stops)."""
    if os.geteuid() != 0:
        return []
    prefix = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"]
    try:
        ok = subprocess.run(prefix + [sys.executable, "-c", "import numba, numpy"], capture_output=True,
                            timeout=120).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        ok = False
    if not ok:
        pytest.skip("running as root and cannot run Python as an unprivileged user here")
    return prefix


def test_a_read_only_install_still_solves_and_a_first_run_says_it_compiles_once():
    """A copy of the package in a read-only folder: with NUMBA_CACHE_DIR the kernels are cached
    in that folder (the first run says it compiles, once; the next, from that cache, says
    nothing); without it numba falls back to its per-user cache folder (here the same
    folder, so that run is warm too and says nothing: it found the kernels there, not beside
    the read-only sources); the answer is right every time.  With no writable folder at all
    every kernel is set to compile in memory, and such a kernel runs (``IN_MEMORY``).  (The
    cold cache costs a compilation, some 15 s of CPU: once here.)"""
    prefix = _as_user_without_rights()
    with tempfile.TemporaryDirectory() as tmp:  # readable by that user (pytest's tmp_path is not)
        tmp = Path(tmp)
        os.chmod(tmp, 0o755)
        model = tmp / "shangguan2011.toml"  # a copy: the checkout may be in a folder that user cannot read
        shutil.copyfile(ROOT / "models" / "shangguan2011.toml", model)
        code = SOLVE.replace("sys.argv[1] if len(sys.argv) > 1 else 'models/shangguan2011.toml'", repr(str(model)))
        pkg, home = tmp / "site", tmp / "home"
        cache = home / ".cache" / "numba"  # numba's per-user cache folder (XDG_CACHE_HOME below)
        shutil.copytree(ROOT / "pms_analytic", pkg / "pms_analytic", ignore=shutil.ignore_patterns("__pycache__"))
        (pkg / "half_kernel.py").write_text(HALF_KERNEL)  # a small kernel, read-only beside the package
        for d in (home, home / ".cache", cache):
            d.mkdir()
            os.chmod(d, 0o777)
        subprocess.run(["chmod", "-R", "a-w,a+rX", str(pkg)], check=True)
        env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
        env.update(PYTHONPATH=str(pkg), HOME=str(home), XDG_CACHE_HOME=str(home / ".cache"))

        def run(extra: dict) -> subprocess.CompletedProcess:
            return subprocess.run(prefix + [sys.executable, "-c", code], capture_output=True, text=True,
                                  env=dict(env, **extra), cwd=tmp, timeout=600)

        for extra, said in (({"NUMBA_CACHE_DIR": str(cache)}, "compiling the batch kernel, first run only\n"),
                            ({"NUMBA_CACHE_DIR": str(cache)}, ""),  # the same cache again: warm
                            ({}, "")):  # the per-user folder, which holds them
            proc = run(extra)
            diff, ok = _answer(proc)
            assert ok and diff <= MM_TOL
            assert proc.stderr == said
        assert not list(pkg.rglob("*.nbi"))
        assert any(cache.rglob("*.nbi"))
        cached = sorted(home.rglob("*"))
        os.chmod(home, 0o555)  # nowhere to cache at all: every kernel set to compile in memory
        subprocess.run(["chmod", "-R", "a-w", str(home)], check=True)
        proc = subprocess.run(prefix + [sys.executable, "-c", IN_MEMORY], capture_output=True, text=True,
                              env=env, cwd=tmp, timeout=600)
        assert proc.returncode == 0, proc.stderr
        kernels, uncached, answer = proc.stdout.split()
        assert int(kernels) >= 20 and uncached == kernels and answer == "0.5"
        assert proc.stderr == ""
        assert not list(pkg.rglob("*.nbi")) and sorted(home.rglob("*")) == cached  # nothing written
        subprocess.run(["chmod", "-R", "u+w", str(tmp)], check=True)


def test_pms_solve_does_not_import_numba():
    code = ("from pms.cli.main import main; import contextlib, io, sys\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    main(['solve', 'models/shangguan2011.toml'])\n"
            "print(' '.join(sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True,
                         env=dict(os.environ, PYTHONPATH=str(ROOT))).stdout.split()
    assert "numba" not in {m.split(".")[0] for m in out}
