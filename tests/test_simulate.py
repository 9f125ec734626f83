"""``pms simulate`` as a user runs it: each problem a new user hit, as a regression test
(exit status, which stream, one line, no traceback), and what the run reports."""

from __future__ import annotations

import io
import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from pms_analytic.model import tolerances as tol
from pms_analytic.model.reader import read_model
from pms_mujoco import dynamics
from pms_mujoco.mjcf import generate
from pms_mujoco.statics import NEWTON_RESIDUAL_TOL, newton_static
from pms_mujoco.system import build_system

from .conftest import PAPER_MODEL, PmsRun, run_pms

PMS = Path(sys.executable).with_name("pms")
MODEL = str(PAPER_MODEL)


def run(*args: str, cwd: Path, timeout: float = 120) -> PmsRun:
    """``pms ARGS`` in ``cwd``, as a user runs it (in the test process: ``run_pms`` of
    tests/conftest.py), failing after ``timeout`` s."""
    return run_pms(*args, cwd=cwd, timeout=timeout)


def console(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    """The installed ``pms`` command (the console script), as from a shell."""
    return subprocess.run([str(PMS), *args], cwd=cwd, capture_output=True, text=True, timeout=120)


def one_error_line(proc: subprocess.CompletedProcess | PmsRun) -> str:
    """The single stderr line of a refused run (nothing on stdout, no traceback)."""
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: ")
    return lines[0]


def read_csv(path: Path) -> tuple[list[str], np.ndarray, dict[str, str]]:
    """(header, rows, trailing '# key,value' comments) of a simulate CSV."""
    lines = path.read_text().splitlines()
    comments = dict(line[2:].split(",", 1) for line in lines if line.startswith("# "))
    rows = np.array([[float(x) for x in line.split(",")] for line in lines[1:] if not line.startswith("#")])
    return lines[0].split(","), rows, comments


@pytest.fixture(scope="module")
def paper():
    model = read_model(PAPER_MODEL)
    return model, build_system(model), generate(model)


# --- refused before the run: long runs, a ramp that does not end ------------------------------


def test_a_huge_duration_is_refused_at_once_with_the_step_count(tmp_path):
    proc = run("simulate", MODEL, "--case", "large_torque", "--duration", "1e9", cwd=tmp_path, timeout=60)
    assert proc.returncode == 2
    line = one_error_line(proc)
    steps = int(line.split(" steps")[0].split()[-1])
    assert steps > 1e13  # 1e9 s at about 4.4e-5 s a step
    assert f"limit of {dynamics.MAX_STEPS}" in line and f"--max-steps {steps}" in line
    assert list(tmp_path.iterdir()) == []


def test_max_steps_sets_the_limit(tmp_path, paper):
    _, _, gen = paper
    steps = dynamics.step_count(0.01, gen.timestep)
    proc = run("simulate", MODEL, "--case", "typical1", "--ramp", "0", "--duration", "0.01",
               "--max-steps", str(steps - 1), cwd=tmp_path)
    assert proc.returncode == 2 and f"{steps} steps" in one_error_line(proc)
    proc = run("simulate", MODEL, "--case", "typical1", "--ramp", "0", "--duration", "0.01",
               "--max-steps", str(steps), "-o", "t.csv", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert f"{steps} steps of" in proc.stderr


def test_a_ramp_longer_than_the_run_is_refused(tmp_path):
    proc = run("simulate", MODEL, "--case", "large_torque", "--ramp", "2", "--duration", "1", cwd=tmp_path)
    assert proc.returncode == 2
    line = one_error_line(proc)
    assert "--ramp 2 s is longer than --duration 1 s" in line and "50 % of the load" in line
    assert list(tmp_path.iterdir()) == []


def test_help_is_honest_about_case_ramp_and_exit_status(tmp_path):
    mjcf = console("mjcf", "--help", cwd=tmp_path)  # the console script itself, once
    assert mjcf.returncode == 0 and "--case" not in mjcf.stdout and mjcf.stderr == ""
    refused = run("mjcf", MODEL, "--case", "typical1", "-o", "m.xml", cwd=tmp_path)
    assert refused.returncode == 2 and "--case" in one_error_line(refused)
    sim = run("simulate", "--help", cwd=tmp_path)
    text = " ".join(sim.stdout.split())
    assert "--case NAME the load case to simulate (exactly one; required)" in text
    assert "repeatable" not in text and "default: all" not in text
    assert "must not exceed --duration" in text and "3 the simulation went unstable" in text
    assert "5.7-14 %" in text  # the modal damping of the default damping
    assert "# key,value" in text and "NAME:u/v/w_mm" in text
    missing = run("simulate", MODEL, cwd=tmp_path)
    assert missing.returncode == 2 and "--case" in one_error_line(missing)
    twice = run("simulate", MODEL, "--case", "typical1", "--case", "lateral", cwd=tmp_path)
    assert twice.returncode == 2 and "given twice" in one_error_line(twice)


# --- the time step ------------------------------------------------------------------------------


def test_a_dt_above_the_stable_step_is_warned_about(tmp_path, paper, capsys):
    from pms.cli.main import main

    _, _, gen = paper
    common = ["simulate", MODEL, "--case", "typical1", "--ramp", "0", "--duration", "0.005", "-o",
              str(tmp_path / "t.csv")]

    def warnings_for(*dt: str) -> list[str]:
        assert main(common + list(dt)) == 0
        out = capsys.readouterr()
        assert out.out == "" and "Traceback" not in out.err
        return [line for line in out.err.splitlines() if line.startswith("warning: ")]

    assert warnings_for() == []
    assert warnings_for("--dt", repr(gen.timestep)) == []  # the stable step itself
    above = warnings_for("--dt", repr(1.01 * gen.timestep))
    assert len(above) == 1 and "above the stable step" in above[0]
    beyond = warnings_for("--dt", repr(1.01 * gen.largest_stable_step))
    assert len(beyond) == 1 and "above the largest stable step" in beyond[0]


def test_an_unstable_run_exits_3_with_one_line(tmp_path, paper):
    _, _, gen = paper
    proc = run("simulate", MODEL, "--case", "large_torque", "--ramp", "0", "--duration", "0.05",
               "--dt", repr(10 * gen.largest_stable_step), "-o", "u.csv", cwd=tmp_path)
    assert proc.returncode == 3
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert lines[0].startswith("warning: ") and "largest stable step" in lines[0]
    assert len(lines) == 2 and lines[1].startswith("error: simulate: unstable by t = ")
    assert not (tmp_path / "u.csv").exists() and not (tmp_path / "u.png").exists()


# --- what a finished run reports ----------------------------------------------------------------


def test_a_short_run_of_the_paper_model_is_reported_not_settled(tmp_path, paper):
    model, system, _ = paper
    proc = run("simulate", MODEL, "--case", "large_torque", "--duration", "0.4", "-o", "lt.csv", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    assert "settled: false: final state" in proc.stderr
    head, rows, notes = read_csv(tmp_path / "lt.csv")
    assert notes["settled"] == "false" and notes["static_converged"] == "true"
    assert float(notes["static_residual"]) < NEWTON_RESIDUAL_TOL
    distance = float(notes["final_vs_static_mm"])
    assert distance > tol.CROSSCHECK_MM  # the slow modes still ring after 0.4 s (and after the old default 1 s)
    assert float(notes["tolerance_mm"]) == tol.CROSSCHECK_MM
    assert f"{distance:.3g} mm" in proc.stderr
    # the reported distance bounds the CG's own difference from MuJoCo's static answer
    static = newton_static(system, "large_torque")
    assert static.converged
    cg = rows[-1, head.index("cg_x_mm"):head.index("cg_z_mm") + 1]
    assert np.abs(cg - static.cg_translation_mm).max() <= distance
    text = (tmp_path / "lt.csv").read_text()
    assert "True" not in text and "False" not in text
    assert (tmp_path / "lt.png").read_bytes()[:4] == b"\x89PNG"


def test_the_default_duration_settles(tmp_path):
    """The simplified model (no strut: a large stable step) with the default duration: the
    run lasts the ramp plus the slowest mode's decay to 1e-4, and ends settled."""
    model = read_model(PAPER_MODEL)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        system = build_system(model, strut="simplified")
    rate = dynamics.modes(system).slowest_decay
    expected = 0.2 + math.log(1e4) / rate
    proc = run("simulate", MODEL, "--case", "lateral", "--strut", "simplified", "-o", "s.csv", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "settled: true: final state" in proc.stderr
    head, rows, notes = read_csv(tmp_path / "s.csv")
    assert rows[-1, 0] == pytest.approx(expected, abs=system.model.opt.timestep)
    assert notes["settled"] == "true"
    assert float(notes["final_vs_static_mm"]) <= tol.CROSSCHECK_MM
    assert float(notes["final_vs_static_deg"]) <= tol.CROSSCHECK_DEG


def test_the_csv_has_the_mount_deflections_in_the_lcs(tmp_path, paper):
    model, system, _ = paper
    assert run("simulate", MODEL, "--case", "vertical", "--ramp", "0.01", "--duration", "0.02", "-o", "v.csv",
               cwd=tmp_path).returncode == 0
    head, rows, _ = read_csv(tmp_path / "v.csv")
    for c in system.connections:
        cols = [head.index(f"{c.name}:{k}") for k in ("u_mm", "v_mm", "w_mm", "ru_deg", "rv_deg", "rw_deg")]
        # at rest at the reference: the static preload written in the MJCF (mm, deg)
        np.testing.assert_allclose(rows[0, cols[:3]], np.array(c.preload[:3]) * 1e3, rtol=0, atol=1e-12)
        np.testing.assert_allclose(rows[0, cols[3:]], np.degrees(c.preload[3:]), rtol=0, atol=1e-12)
    # under load, for a mount on the ground (its LCS fixed): the reaction on the powertrain is
    # -A^T f(e), the curves evaluated at the deflection columns, mm -> m
    for c in system.connections:
        if c.body_b >= 0:
            continue
        e = rows[-1, [head.index(f"{c.name}:{k}_mm") for k in "uvw"]] * 1e-3
        f = np.array([curve.force(x) for curve, x in zip(c.translational, e)])
        reaction = rows[-1, [head.index(f"{c.name}:F{k}_N") for k in "xyz"]]
        np.testing.assert_allclose(reaction, -c.lcs.T @ f, rtol=1e-9, atol=1e-9)
        assert np.abs(e - np.array(c.preload[:3])).max() > 1e-4  # the load did move it (> 0.1 mm)


def test_progress_on_a_terminal_only(tmp_path, monkeypatch):
    from pms.cli.main import main

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    args = ["simulate", MODEL, "--case", "typical1", "--ramp", "0", "--duration", "0.01", "-o",
            str(tmp_path / "p.csv")]
    tty = Tty()
    monkeypatch.setattr(sys, "stderr", tty)
    assert main(args) == 0
    shown = tty.getvalue()
    assert "\rsimulate: " in shown and "100.0 %" in shown
    pipe = io.StringIO()
    monkeypatch.setattr(sys, "stderr", pipe)
    assert main(args) == 0
    assert "\r" not in pipe.getvalue()


def test_the_legends_do_not_cover_the_curves(monkeypatch, paper):
    from matplotlib.figure import Figure

    from pms.plots import history_png

    _, system, _ = paper
    hist = dynamics.simulate(system, "large_torque", ramp_s=0.01, duration_s=0.03)
    figures = []
    save = Figure.savefig

    def keep(self, *args, **kw):
        figures.append(self)
        return save(self, *args, **kw)

    monkeypatch.setattr(Figure, "savefig", keep)
    assert history_png(hist, "t")[:4] == b"\x89PNG"
    (fig,) = figures
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(fig).get_renderer()
    for ax in fig.axes:
        legend = ax.get_legend()
        assert legend is not None
        box, frame = legend.get_window_extent(renderer), ax.get_window_extent(renderer)
        assert box.x0 >= frame.x1  # wholly to the right of the axes
