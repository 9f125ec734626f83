"""The validation report's frequency-dependent mounts (``pms validate``), for a model with
dynamic stiffness tables, hydraulic or Maxwell mounts (docs/vibration.md section 8).

Per frequency-dependent mount direction (generic strut model, rotational set I, paper
kinematics, the dead weight's equilibrium, as the vibration section):

- its dynamic stiffness K*(f) = K'(f) (1 + i tan delta(f)): the storage stiffness K' and the
  loss angle delta against log f; for a table its points and its PCHIP interpolation (in
  log f, the band only) and a Maxwell series of BRANCHES branches fitted to its points
  (``pms_analytic.model.dynamic.fit_maxwell``, the fit of ``pms fit-dynamic``) with the
  fit's error against the interpolation per third of the band (log f) and at the points;
  for a hydraulic mount the lumped formula (tangent + K_h(w)) with its notch and peak: the
  undamped sqrt(k2 / m_f) and sqrt((k1 + k2) / m_f) (where the fluid path's stiffness
  vanishes and is infinite) and, with the model's damping, where the formula's fluid path
  is least and largest and where the whole mount's |K*| is (``notch_and_peak``);
- the frequency response to a vertical force at the CG with those laws (``pms frf``'s
  default, the vibration section's run) beside the constant-factor one (tangent x
  dynamic_factor and the model's damping in those directions): every mount's transmitted
  force per newton;
- MuJoCo in the time domain (``pms_mujoco.harmonic``): ``pms frf --crosscheck`` of the
  vertical force (``pms.checks.frf.frf_crosscheck``, the hydraulic and Maxwell laws stepped
  as they are: a fluid body per hydraulic direction) at the hydraulic notch and peak and
  above them, with the hydraulic direction read off the same runs as a rig reads one mount
  (``harmonic.read_mount``) against the formula; and per table "table vs fit vs MuJoCo": the
  model with the table replaced by its fitted ``[mount.maxwell]``, run at TABLE_CHECKS
  frequencies of the table's band (its branch states advanced each step), the direction's
  K* read off the run against the fit's and the table's.

Cost: the MuJoCo runs are the check frequencies (three for the hydraulic check, three per
table), each a harmonic run to a settled steady state (the section prints the simulated
time); seconds of wall time on one core for the example model.

``dynamic_mounts_section(run)`` gives the Markdown lines (its own subsection headings and
figure links; nothing for a model without such laws), ``figures(run)`` the PNGs by file name
(``FIGURE_TEXT``), ``failures(run)`` the failing verdicts.  All compute once per run
(``dynamic_run``, kept while the run lives).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import minimize_scalar

from pms_analytic.linear.frf import VariableSpring, linearise
from pms_analytic.linear.frf_run import FrfRun, run_frf, transmissibility
from pms_analytic.model import tolerances as tol
from pms_analytic.model.design import map_mount
from pms_analytic.model.dynamic import DIRECTIONS, HYDRAULIC, TABLE, DynamicTable, Hydraulic, MaxwellFit, fit_maxwell
from pms_analytic.model.model import GROUND, POWERTRAIN, Model
from pms_analytic.model.units import N_PER_MM
from pms_mujoco.harmonic import HarmonicResponse, harmonic_response, operating_tangent, read_mount
from pms_mujoco.system import MjSystem, build_system

from pms import plots
from pms.checks.frf import FrfCrosscheck, frf_crosscheck
from pms.report import vibration as report_vibration
from pms.report.markdown import table

CONFIG = ("generic", "all")  #: the configuration the section shows (the vibration section's)
BRANCHES = 3  #: Maxwell branches fitted to a table (3: within about 1 % of the example's table)
F_LOW, F_HIGH, POINTS = 0.5, 400.0, 400  #: Hz, Hz, log-spaced points of the curves
TABLE_CHECKS = 3  #: MuJoCo frequencies per table: its band's ends and its geometric middle
VERTICAL = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])  #: the load: a vertical force at the CG

FIGURE_TEXT = {
    "dynamic_stiffness": "dynamic stiffness of every frequency-dependent mount direction: storage stiffness K' "
                         "(N/mm) and loss angle (deg) against frequency; a table's points (circles), its PCHIP "
                         "interpolation (solid, its band) and the Maxwell series fitted to it (dashed) with the "
                         "fit's error; a hydraulic mount's lumped formula with its undamped notch and peak "
                         "(dotted) and the damped ones (dash-dot); MuJoCo's time-domain runs read as a rig "
                         "(crosses)",
    "frf_laws": "transmitted force |F| per newton of a vertical force at the CG, every mount: with the "
                "frequency-dependent laws (pms frf's default, solid) and with tangent x dynamic_factor instead "
                "(dashed); the hydraulic notch and peak dotted",
}


@dataclass(frozen=True)
class NotchPeak:
    """Where a hydraulic law's stiffness dips and rises (``notch_and_peak``), Hz and N/m.

    Attributes:
        notch_Hz, peak_Hz: the undamped sqrt(k2 / m_f) / 2 pi and sqrt((k1 + k2) / m_f) / 2 pi.
        path_notch_Hz, path_peak_Hz: the least and the largest |k1 D / (D + k1)| (the fluid
            path) with the law's damping.
        mount_notch_Hz, mount_peak_Hz: the least and the largest |K*| of the whole mount
            (tangent + K_h) with the law's damping.
        mount_notch, mount_peak: |K*| there, N/m.
    """

    notch_Hz: float
    peak_Hz: float
    path_notch_Hz: float
    path_peak_Hz: float
    mount_notch_Hz: float
    mount_peak_Hz: float
    mount_notch: float
    mount_peak: float


def _extremum(fun, lo_hz: float, hi_hz: float, largest: bool) -> float:
    """The frequency (Hz) of the least (or largest) of ``fun(f_hz)`` in [lo_hz, hi_hz]: the
    best of a log-spaced grid, refined in log f between its neighbours (to 1e-10 in log f)."""
    grid = np.geomspace(lo_hz, hi_hz, 2001)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.array(fun(grid), dtype=float)
    v = np.where(np.isfinite(v), v, np.inf if largest else -np.inf) * (-1.0 if largest else 1.0)
    k = int(np.argmin(v))
    a, b = math.log(grid[max(k - 1, 0)]), math.log(grid[min(k + 1, grid.size - 1)])
    sign = -1.0 if largest else 1.0

    def g(x: float) -> float:
        with np.errstate(divide="ignore", invalid="ignore"):
            y = float(np.asarray(fun(np.array([math.exp(x)])), dtype=float)[0])
        return sign * y if math.isfinite(y) else (-math.inf if largest else math.inf)

    r = minimize_scalar(g, bounds=(a, b), method="bounded", options={"xatol": 1e-10})
    return float(math.exp(r.x))


def notch_and_peak(law: Hydraulic, tangent: float) -> NotchPeak:
    """The notch and the peak of ``law`` on the static tangent ``tangent`` (N/m): undamped
    (closed form) and as the formula gives with the law's damping (searched from a tenth of
    the undamped notch to ten times the undamped peak)."""
    lo, hi = 0.1 * law.notch_Hz, 10.0 * law.peak_Hz
    kf = law.k1 * law.k2 / (law.k1 + law.k2)

    def path(f: np.ndarray) -> np.ndarray:
        w = 2.0 * math.pi * f
        return np.abs(law.element(w) + kf - 1j * w * law.rubber_damping)

    def mount(f: np.ndarray) -> np.ndarray:
        return np.abs(law.value(2.0 * math.pi * f, tangent).stiffness)

    fn, fp = _extremum(mount, lo, hi, False), _extremum(mount, lo, hi, True)
    return NotchPeak(law.notch_Hz, law.peak_Hz, _extremum(path, lo, hi, False), _extremum(path, lo, hi, True),
                     fn, fp, float(mount(np.array([fn]))[0]), float(mount(np.array([fp]))[0]))


@dataclass(frozen=True)
class TableFit:
    """A table direction with its fitted Maxwell series.

    Attributes:
        spring: the direction (its law the table).
        fit: the fit at the table's points (``fit_maxwell``).
        ranges: ((lo Hz, hi Hz, largest |K*_fit - K*_table| / |K*_table| between the points
            on the PCHIP interpolation), ...): the band's thirds in log f.
    """

    spring: VariableSpring
    fit: MaxwellFit
    ranges: tuple[tuple[float, float, float], ...]


def table_points(law: DynamicTable) -> tuple[np.ndarray, np.ndarray]:
    """(frequencies Hz, K* complex SI) of a table at its measured frequencies inside its band
    (the curve the model uses; between two amplitudes, the interpolated values there)."""
    lo, hi = law.band_Hz
    f = np.unique(np.concatenate([c.frequency_Hz for c in law.curves]))
    f = f[(f >= lo) & (f <= hi)]
    return f, law.value(2.0 * math.pi * f).stiffness


def fit_table(spring: VariableSpring, branches: int = BRANCHES) -> TableFit:
    """The Maxwell series of ``branches`` fitted to the table of ``spring`` at its points, and
    its error against the table's interpolation per third of the band."""
    law = spring.law
    assert isinstance(law, DynamicTable)
    f, K = table_points(law)
    fit = fit_maxwell(f, K, branches)
    lo, hi = law.band_Hz
    edges = np.geomspace(lo, hi, 4)
    ranges = []
    for a, b in zip(edges[:-1], edges[1:]):
        g = np.geomspace(a, b, 200)
        w = 2.0 * math.pi * g
        want = law.value(w).stiffness
        ranges.append((float(a), float(b), float(np.max(np.abs(fit.law.value(w).stiffness - want) / np.abs(want)))))
    return TableFit(spring, fit, tuple(ranges))


@dataclass(frozen=True)
class RigRow:
    """One frequency of a mount direction read off MuJoCo's run (``read_mount``).

    Attributes:
        frequency_Hz: Hz.   role: why this frequency.
        mujoco: K* read off the run, complex (N/m: the force on the powertrain's side per
            deflection, the law's K*).
        law: the law's K* there (at MuJoCo's own tangent), complex.
        table: the table's K* there (complex; None for a hydraulic direction).
        run: the run.
    """

    frequency_Hz: float
    role: str
    mujoco: complex
    law: complex
    table: complex | None
    run: HarmonicResponse

    @property
    def difference(self) -> float:
        """|K*_MuJoCo - K*_law| / |K*_law|."""
        return abs(self.mujoco - self.law) / abs(self.law)

    @property
    def agree(self) -> bool:
        """Within tolerances.FRF_REL and settled."""
        return self.run.settled and self.difference <= tol.FRF_REL


@dataclass(frozen=True)
class DynamicRun:
    """The frequency-dependent mounts of one model for the report.

    Attributes:
        springs: every frequency-dependent direction of the configuration.
        frequencies_Hz: the curves' frequencies.
        marks: per hydraulic direction (its label) its notch and peak.
        fits: per table direction its fit.
        laws, constant: the frequency response to the vertical force with the laws and with
            tangent x dynamic_factor.
        check: ``pms frf --crosscheck`` of the vertical force (None without a hydraulic or
            Maxwell law).
        hydraulic_rig: per hydraulic direction its K* read off the check's runs.
        maxwell_rig: per table direction its fitted series' K* read off MuJoCo's runs.
        missing: why there is nothing ('' when there is).
    """

    springs: tuple[VariableSpring, ...] = ()
    frequencies_Hz: np.ndarray | None = None
    marks: dict[str, NotchPeak] | None = None
    fits: dict[str, TableFit] | None = None
    laws: FrfRun | None = None
    constant: FrfRun | None = None
    check: FrfCrosscheck | None = None
    hydraulic_rig: dict[str, list[RigRow]] | None = None
    maxwell_rig: dict[str, list[RigRow]] | None = None
    missing: str = ""


def has_laws(model: Model) -> bool:
    """True when some mount of ``model`` has a table, hydraulic or Maxwell law."""
    mounts = list(model.mounts) + [getattr(s, p) for s in model.struts for p in ("mount1", "mount2")]
    return any(law is not None for m in mounts for law in m.frequency_dependent)


def _connection(mj: MjSystem, name: str) -> int:
    return [c.name for c in mj.connections].index(name)


def _hydraulic_rig(check: FrfCrosscheck, mj: MjSystem, springs: list[VariableSpring]) -> dict[str, list[RigRow]]:
    out: dict[str, list[RigRow]] = {}
    for v in springs:
        law = v.law
        assert isinstance(law, Hydraulic)
        c = _connection(mj, v.name)
        kt = operating_tangent(mj, c, v.direction)
        rows = []
        for r in check.rows:
            w = 2.0 * math.pi * r.frequency_Hz
            got = read_mount(mj, r.mujoco, c, v.direction).drive
            rows.append(RigRow(r.frequency_Hz, r.role, got, complex(law.value(np.array([w]), kt).stiffness[0]), None,
                               r.mujoco))
        out[v.label] = rows
    return out


def maxwell_model(model: Model, fits: dict[str, TableFit]) -> Model:
    """``model`` with every fitted table direction replaced by its fitted Maxwell series
    (the ``[mount.maxwell]`` lines ``pms fit-dynamic`` prints)."""
    for tf in fits.values():
        v = tf.spring

        def edit(m, v=v, law=tf.fit.law):
            laws = list(m.frequency_dependent)
            laws[v.direction] = law
            return replace(m, frequency_dependent=tuple(laws))

        model = map_mount(model, v.name, edit)
    return model


def _maxwell_rig(model: Model, fits: dict[str, TableFit]) -> dict[str, list[RigRow]]:
    """Per table direction: MuJoCo's run of the model with the fitted series (its slope at k0
    about the operating point, as ``pms frf --crosscheck``), read as a rig, at the band's
    ends and middle."""
    mj = build_system(maxwell_model(model, fits), time_domain_mounts=True)
    out: dict[str, list[RigRow]] = {}
    for label, tf in fits.items():
        v = tf.spring
        law, table_law = tf.fit.law, v.law
        assert isinstance(table_law, DynamicTable) and law.k0 is not None
        c = _connection(mj, v.name)
        factors = np.ones((len(mj.connections), 6))
        factors[c, v.direction] = law.k0 / operating_tangent(mj, c, v.direction)
        lo, hi = table_law.band_Hz
        rows = []
        for f, role in ((lo, "lowest of the table"), (math.sqrt(lo * hi), "middle of the table (log f)"),
                        (hi, "highest of the table"))[:TABLE_CHECKS]:
            h = harmonic_response(mj, f, VERTICAL, slope_factors=factors)
            w = np.array([2.0 * math.pi * f])
            rows.append(RigRow(f, role, read_mount(mj, h, c, v.direction).stiffness,
                               complex(law.value(w).stiffness[0]), complex(table_law.value(w).stiffness[0]), h))
        out[label] = rows
    return out


_RUNS: dict[int, tuple[object, DynamicRun]] = {}


def dynamic_run(run) -> DynamicRun:
    """The frequency-dependent mounts of a ``pms.report.validation.ModelRun`` (computed once
    per run object)."""
    key = id(run)
    if key in _RUNS and _RUNS[key][0] is run:
        return _RUNS[key][1]
    model = run.model
    if not has_laws(model):
        out = DynamicRun(missing="no mount has a table, hydraulic or Maxwell law")
    elif model.powertrain.inertia is None:
        out = DynamicRun(missing="the model gives no powertrain.inertia")
    else:
        out = _compute(run)
    _RUNS[key] = (run, out)
    return out


def _compute(run) -> DynamicRun:
    cc = run.checks[CONFIG]
    springs = linearise(cc.paper, None).variable
    f = np.geomspace(F_LOW, F_HIGH, POINTS)
    conns = cc.paper.assembly.conns
    # MuJoCo reads a mount as a rig where it joins the powertrain to the ground (read_mount)
    rig = {v.label for v in springs if conns[v.connection].body_a == POWERTRAIN and conns[v.connection].body_b == GROUND}
    hydraulic = [v for v in springs if v.law.kind == HYDRAULIC]
    tables = [v for v in springs if v.law.kind == TABLE]
    marks = {}
    for v in hydraulic:
        assert isinstance(v.law, Hydraulic)
        marks[v.label] = notch_and_peak(v.law, v.tangent)
    fits = {v.label: fit_table(v) for v in tables}
    laws = report_vibration.vibration_run(run).force
    assert laws is not None  # there is an inertia
    constant = run_frf(cc.paper, None, laws.excitation, frequency_dependent=False)
    check = None
    hydraulic_rig: dict[str, list[RigRow]] = {}
    if hydraulic or any(v.law.kind not in (HYDRAULIC, TABLE) for v in springs):
        chosen: list[tuple[float, str]] = []
        for label, m in marks.items():
            chosen += [(m.notch_Hz, f"{label}: undamped notch"), (m.peak_Hz, f"{label}: undamped peak"),
                       (3.0 * m.peak_Hz, f"{label}: 3 x the peak")]
        check = frf_crosscheck(run.model, cc.exact.options, VERTICAL, frequencies=chosen or None, dynamic=True)
        if hydraulic:
            mj = build_system(run.model, strut=cc.exact.options.strut, rotational=cc.exact.options.rotational,
                              strut_mass=cc.exact.options.strut_mass, time_domain_mounts=True)
            hydraulic_rig = _hydraulic_rig(check, mj, [v for v in hydraulic if v.label in rig])
    read = {label: tf for label, tf in fits.items() if label in rig}
    maxwell_rig = _maxwell_rig(run.model, read) if read else {}
    return DynamicRun(tuple(springs), f, marks, fits, laws, constant, check, hydraulic_rig, maxwell_rig)


def failures(run) -> list[str]:
    """What the section of a ``pms.report.validation.ModelRun`` reports as failing (a
    DISAGREE verdict of a MuJoCo check), one phrase each; empty when all agree."""
    dr = dynamic_run(run)
    out = []
    if dr.check is not None:
        out += [f"{run.stem}: frequency-dependent mounts, pms frf --crosscheck at {r.frequency_Hz:.4g} Hz: MuJoCo and "
                "the analytic answer disagree" for r in dr.check.rows if not r.agree]
    for rigs in (dr.hydraulic_rig or {}, dr.maxwell_rig or {}):
        out += [f"{run.stem}: {label} at {r.frequency_Hz:.4g} Hz: MuJoCo's K* and the law's disagree"
                for label, rows in rigs.items() for r in rows if not r.agree]
    return out


# -- the Markdown -------------------------------------------------------------------------

def _unit(v: VariableSpring) -> tuple[float, str]:
    """(SI per shown unit, its name): N/mm or N m/deg."""
    return (N_PER_MM, "N/mm") if v.direction < 3 else (180.0 / math.pi, "N m/deg")


def _k(z: complex, scale: float) -> str:
    return f"{z.real / scale:.4g}"


def _delta(z: complex) -> str:
    return f"{math.degrees(math.atan2(z.imag, z.real)):.3f}"


def _pct(x: float) -> str:
    return f"{100 * x:.3g} %"


def _laws_lines(dr: DynamicRun) -> list[str]:
    rows = []
    for v in dr.springs:
        scale, unit = _unit(v)
        rows.append([v.name, DIRECTIONS[v.direction], v.law.kind, v.law.describe(), f"{v.tangent / scale:.4g} {unit}"])
    return table(["mount", "direction", "law", "in words", "static tangent"], rows)


def _hydraulic_lines(dr: DynamicRun) -> list[str]:
    lines: list[str] = []
    for v in dr.springs:
        if v.law.kind != HYDRAULIC:
            continue
        law = v.law
        assert isinstance(law, Hydraulic)
        m = (dr.marks or {})[v.label]
        lines += [f"{v.label}: k1 {law.k1 / N_PER_MM:g} N/mm, k2 {law.k2 / N_PER_MM:g} N/mm, m_f {law.fluid_mass:g} "
                  f"kg, c_f {law.fluid_damping / N_PER_MM:g} N s/mm, c_r {law.rubber_damping / N_PER_MM:g} N s/mm on "
                  f"the static tangent {v.tangent / N_PER_MM:.4g} N/mm: K*(w) = tangent + k1 D / (D + k1) - "
                  "k1 k2 / (k1 + k2) + i w c_r with D = k2 + i w c_f - w^2 m_f. The notch and the peak:", ""]
        lines += table(["", "notch (Hz)", "peak (Hz)"], [
            ["undamped: sqrt(k2 / m_f), sqrt((k1 + k2) / m_f) (the fluid path's zero and pole)",
             f"{m.notch_Hz:.4f}", f"{m.peak_Hz:.4f}"],
            ["the fluid path k1 D / (D + k1), least and largest magnitude, with c_f", f"{m.path_notch_Hz:.4f}",
             f"{m.path_peak_Hz:.4f}"],
            [f"the whole mount's K*, least magnitude ({m.mount_notch / N_PER_MM:.4g} N/mm) and largest "
             f"({m.mount_peak / N_PER_MM:.4g} N/mm), with c_f and c_r", f"{m.mount_notch_Hz:.4f}",
             f"{m.mount_peak_Hz:.4f}"]])
        lines += ["The whole mount's least magnitude of K* lies above the fluid path's notch: there the fluid path's negative "
                  "stiffness (above sqrt(k2 / m_f)) cancels part of the main rubber's.", ""]
    return lines


def _fit_lines(dr: DynamicRun) -> list[str]:
    lines: list[str] = []
    for label, tf in (dr.fits or {}).items():
        v = tf.spring
        scale, unit = _unit(v)
        fit = tf.fit
        law = fit.law
        k0 = float(law.k0 or 0.0)
        lines += [f"{label}: the Maxwell series of {BRANCHES} branches fitted to the table's "
                  f"{fit.frequency_Hz.size} points (`pms fit-dynamic FILE --branches {BRANCHES}`, k_i >= 0), "
                  f"k0 = {k0 / scale:.6g} {unit}, branches (k_i {unit}, tau_i s): "
                  + ", ".join(f"({k / scale:.6g}, {tau:.4g})" for k, tau in law.branches) + ". At the points:", ""]
        rows = [[f"{fi:g}", _k(a, scale), _delta(a), _k(b, scale), _delta(b), _pct(e)]
                for fi, a, b, e in zip(fit.frequency_Hz, fit.measured, fit.fitted, fit.relative_error)]
        lines += table(["f (Hz)", f"K' table ({unit})", "loss angle table (deg)", f"K' fit ({unit})",
                        "loss angle fit (deg)", "relative error of K*"], rows)
        lines += ["Between the points (the fit against the table's PCHIP interpolation, 200 frequencies per third "
                  "of the band in log f), the largest relative error: "
                  + "; ".join(f"{a:.4g}-{b:.4g} Hz: {_pct(e)}" for a, b, e in tf.ranges) + ".", ""]
    return lines


def _frf_lines(dr: DynamicRun) -> list[str]:
    assert dr.laws is not None and dr.constant is not None
    f = dr.laws.response.frequencies_Hz
    A = np.linalg.norm(transmissibility(dr.laws), axis=2)
    B = np.linalg.norm(transmissibility(dr.constant), axis=2)
    rows = []
    for c, name in enumerate(dr.laws.lin.names):
        ka, kb = int(np.nanargmax(A[:, c])), int(np.nanargmax(B[:, c]))
        ratio = A[1:, c] / B[1:, c]
        k = 1 + int(np.nanargmax(np.abs(np.log(ratio))))
        rows.append([name, f"{A[ka, c]:.4g} at {f[ka]:.3g} Hz", f"{B[kb, c]:.4g} at {f[kb]:.3g} Hz",
                     f"{A[k, c] / B[k, c]:.3g} at {f[k]:.3g} Hz", f"{A[-1, c]:.3g}", f"{B[-1, c]:.3g}"])
    hi = f[-1]
    lines = ["The frequency response to a vertical force at the CG (the vibration section's run, "
             f"{f.size} frequencies up to {hi:g} Hz) with the laws, beside the one with tangent x dynamic_factor and "
             "the model's damping in those directions instead (`pms frf --constant-factor`): |F| per newton, "
             "each curve's peak, where the two differ most (their ratio) and at the highest frequency:", ""]
    lines += table(["mount", "peak, laws", "peak, constant factor", "largest ratio laws / constant",
                    f"{hi:g} Hz, laws", f"{hi:g} Hz, constant"], rows)
    return lines


def _check_lines(dr: DynamicRun) -> list[str]:
    lines: list[str] = []
    c = dr.check
    if c is not None:
        rows = []
        for row in c.rows:
            q, d = row.worst
            h = row.mujoco
            rows.append([row.role, f"{row.frequency_Hz:.4f}", f"{d:.1e}", q, f"{row.phase_deg:.3f}",
                         str(h.steps_per_period), f"{h.duration_s:.2f}", f"{h.transient:.0e}",
                         "agree" if row.agree else "**DISAGREE**"])
        lines += ["MuJoCo in the time domain, `pms frf --crosscheck` of the vertical force (`pms.checks.frf`): "
                  "the MJCF with a fluid body on a slide joint per hydraulic direction (k1 to the powertrain's mount "
                  "point, k2 and c_f to the ground), forced harmonically, stepped with RK4 to a steady state, against "
                  "the frequency response with the laws in exact kinematics, the struts of MuJoCo's mass "
                  f"{c.strut_mass:.4g} kg on both sides"
                  + ("; the tables as tangent x dynamic_factor on both sides (a table has no time-domain form: "
                     "its fitted series is checked below)" if c.constant_factor else "")
                  + f". Required: {tol.FRF_REL:g} relative, every amplitude of every quantity:", ""]
        lines += table(["where", "f (Hz)", "largest difference", "in", "phase (deg)", "steps/period", "simulated (s)",
                        "transient", "verdict"], rows)
    for label, rig in (dr.hydraulic_rig or {}).items():
        lines += [f"{label} read off the same runs as a rig reads one mount (`pms_mujoco.harmonic.read_mount`: the "
                  "deflection from the CG's motion, the force on the powertrain's side from the fluid body's own "
                  "displacement) against the formula at MuJoCo's own static tangent:", ""]
        lines += table(["f (Hz)", "K' MuJoCo (N/mm)", "loss angle MuJoCo (deg)", "K' formula (N/mm)",
                        "loss angle formula (deg)", "relative difference of K*", "verdict"],
                       [[f"{r.frequency_Hz:.4f}", _k(r.mujoco, N_PER_MM), _delta(r.mujoco), _k(r.law, N_PER_MM),
                         _delta(r.law), f"{r.difference:.1e}", "agree" if r.agree else "**DISAGREE**"] for r in rig])
    for label, rig in (dr.maxwell_rig or {}).items():
        tf = (dr.fits or {})[label]
        scale, unit = _unit(tf.spring)
        lines += [f"Table vs fit vs MuJoCo, {label}: the model with the table replaced by its fitted "
                  "`[mount.maxwell]` (every other mount as it is, the hydraulic one with its fluid body), in MuJoCo "
                  "with the branch states advanced each step (exact exponential update) and the static slope at k0 "
                  "about the operating point, forced by a vertical force at the CG, the direction read as a rig "
                  f"(the force on the ground per deflection). Required of MuJoCo against the fit: {tol.FRF_REL:g} "
                  "relative; the table's difference is the fit's error:", ""]
        rows = []
        for r in rig:
            assert r.table is not None
            h = r.run
            rows.append([f"{r.frequency_Hz:.4g}", _k(r.table, scale), _delta(r.table), _k(r.law, scale), _delta(r.law),
                         _k(r.mujoco, scale), _delta(r.mujoco), _pct(abs(r.law - r.table) / abs(r.table)),
                         f"{r.difference:.1e}", _pct(abs(r.mujoco - r.table) / abs(r.table)),
                         f"{h.duration_s:.2f}", "agree" if r.agree else "**DISAGREE**"])
        lines += table(["f (Hz)", f"K' table ({unit})", "delta table (deg)", f"K' fit ({unit})", "delta fit (deg)",
                        f"K' MuJoCo ({unit})", "delta MuJoCo (deg)", "fit vs table", "MuJoCo vs fit",
                        "MuJoCo vs table", "simulated (s)", "verdict"], rows)
    runs = len(dr.check.rows) if dr.check is not None else 0
    runs += sum(len(r) for r in (dr.maxwell_rig or {}).values())
    simulated = sum(r.mujoco.duration_s for r in dr.check.rows) if dr.check is not None else 0.0
    simulated += sum(r.run.duration_s for rig in (dr.maxwell_rig or {}).values() for r in rig)
    lines += [f"Cost: {runs} MuJoCo harmonic runs, {simulated:.1f} s simulated in all.", ""]
    return lines


def dynamic_mounts_section(run, heading: str = "####") -> list[str]:
    """The Markdown lines of the section of one ``pms.report.validation.ModelRun`` (its
    subsections headed by ``heading``, its figures linked); [] for a model without
    frequency-dependent laws."""
    dr = dynamic_run(run)
    if dr.missing:
        return [] if not has_laws(run.model) else [f"No frequency-dependent mounts section: {dr.missing}.", ""]
    lines = [f"{heading} Frequency-dependent mounts", "",
             "Generic strut model, rotational set I, paper kinematics, the dead weight's equilibrium. Every direction "
             "with a law (it replaces tangent x dynamic_factor and the damping there in `pms modes` and `pms frf`):",
             ""]
    lines += _laws_lines(dr) + _hydraulic_lines(dr) + _fit_lines(dr) + _frf_lines(dr)
    lines += [f"{heading} Frequency-dependent mounts in MuJoCo's time domain", ""] + _check_lines(dr)
    for key, text in FIGURE_TEXT.items():
        fname = f"{run.stem}_{key}.png"
        lines += [f"![{text}]({fname})", "", f"*{fname}: {text}.*", ""]
    return lines


# -- the figures --------------------------------------------------------------------------

def _panel(dr: DynamicRun, v: VariableSpring) -> plots.StiffnessPanel:
    assert dr.frequencies_Hz is not None
    f = dr.frequencies_Hz
    w = 2.0 * math.pi * f
    scale, unit = _unit(v)

    def curve(label: str, style: str, fs: np.ndarray, K: np.ndarray) -> plots.StiffnessSeries:
        K = np.asarray(K, dtype=complex)
        return plots.StiffnessSeries(label, style, np.asarray(fs, float), K.real / scale,
                                     np.degrees(np.arctan2(K.imag, K.real)))

    series = []
    marks: list[tuple[float, str, str]] = []
    error = None
    if isinstance(v.law, DynamicTable):
        tf = (dr.fits or {})[v.label]
        lo, hi = v.law.band_Hz
        inside = f[(f >= lo) & (f <= hi)]
        series += [curve("table (PCHIP in log f)", "line", inside, v.law.value(2 * math.pi * inside).stiffness),
                   curve("table points", "points", tf.fit.frequency_Hz, tf.fit.measured),
                   curve(f"Maxwell fit, {BRANCHES} branches", "dashed", f, tf.fit.law.value(w).stiffness)]
        g = np.geomspace(lo, hi, 300)
        want = v.law.value(2 * math.pi * g).stiffness
        error = (g, 100.0 * np.abs(tf.fit.law.value(2 * math.pi * g).stiffness - want) / np.abs(want))
        rig = (dr.maxwell_rig or {}).get(v.label, [])
    else:
        series.append(curve("formula" if v.law.kind == HYDRAULIC else v.law.kind, "line", f, v.value(w).stiffness))
        m = (dr.marks or {}).get(v.label)
        if m is not None:
            marks += [(m.notch_Hz, "undamped notch", ":"), (m.peak_Hz, "undamped peak", ":"),
                      (m.mount_notch_Hz, "|K*| least", "-."), (m.mount_peak_Hz, "|K*| largest", "-.")]
        rig = (dr.hydraulic_rig or {}).get(v.label, [])
    if rig:
        series.append(curve("MuJoCo, time domain", "mujoco", np.array([r.frequency_Hz for r in rig]),
                            np.array([r.mujoco for r in rig])))
    return plots.StiffnessPanel(f"{v.label} ({v.law.kind})", unit, tuple(series), tuple(marks), error)


def figures(run) -> dict[str, bytes]:
    """The figures of one ``pms.report.validation.ModelRun`` by file name (keys of
    FIGURE_TEXT); none for a model without frequency-dependent laws."""
    dr = dynamic_run(run)
    if dr.missing:
        return {}
    assert dr.laws is not None and dr.constant is not None
    label = run.model.name
    out = {f"{run.stem}_dynamic_stiffness.png": plots.dynamic_stiffness(
        [_panel(dr, v) for v in dr.springs], f"Dynamic stiffness of the frequency-dependent mounts: {label}")}
    marks = [x for m in (dr.marks or {}).values() for x in ((m.notch_Hz, "notch"), (m.peak_Hz, "peak"))]
    out[f"{run.stem}_frf_laws.png"] = plots.response_pair(
        dr.laws.response.frequencies_Hz, np.linalg.norm(transmissibility(dr.laws), axis=2),
        np.linalg.norm(transmissibility(dr.constant), axis=2), list(dr.laws.lin.names),
        ("with the laws", "tangent x dynamic_factor"), marks, "|F| / excitation (N/N)",
        f"Transmitted force per newton of a vertical force at the CG, with the frequency-dependent laws and with "
        f"constant factors: {label}")
    return out

