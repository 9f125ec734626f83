"""The cross-check: every analytic exact-kinematics answer against MuJoCo, per load case.

Three answers to the same statics: the analytic solver (exact kinematics), MuJoCo settled by
damped time-stepping, and a Newton solve on MuJoCo's inverse-dynamics residual; plus the
inverse-dynamics residual of MuJoCo evaluated at the analytic answer.  The paper
kinematics' difference from exact is reported beside them as a finding, not a check.

Exact kinematics with a strut that no rotational stiffness holds is ill-posed (its roll is
held only by second-order effects, equilibria are not unique): such cases are reported,
marked, and not required to agree.

Each case also says whether MuJoCo's own answer (its settled and its Newton deflections)
lies beyond a curve's data (``Curve.beyond_data``): the extrapolation as MuJoCo sees it,
beside the analytic result's own flag.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from collections.abc import Sequence

import numpy as np

from pms_analytic.model import tolerances as tol
from pms_analytic.statics.analysis import analyse
from pms_analytic.model.model import Model
from pms_analytic.model.options import Options, RotationalSet, StrutModel
from pms_analytic.model.results import ModelResult
from pms_analytic.model.units import DEG, MM
from pms_mujoco.series import MjSeries

DEVIATION_KEYS = ("cg_translation_mm", "cg_rotation_deg", "mount_deflection_mm", "mount_rotation_deg", "force_N")


@dataclass(frozen=True)
class Deviation:
    """Largest absolute differences between two answers of one case.

    Attributes:
        cg_translation_mm: CG translation, mm.
        cg_rotation_deg: powertrain rotation (vector), deg.
        mount_deflection_mm: any mount, any direction u v w, mm.
        mount_rotation_deg: any mount, any direction, deg.
        force_N: any mount's reaction, any component, N.
    """

    cg_translation_mm: float
    cg_rotation_deg: float
    mount_deflection_mm: float
    mount_rotation_deg: float
    force_N: float

    def within_tolerance(self) -> bool:
        """True when within the cross-check tolerances (mm, deg, N) of ``tolerances``."""
        return (max(self.cg_translation_mm, self.mount_deflection_mm) <= tol.CROSSCHECK_MM
                and max(self.cg_rotation_deg, self.mount_rotation_deg) <= tol.CROSSCHECK_DEG
                and self.force_N <= tol.CROSSCHECK_N)

    def distinct(self) -> bool:
        """True when the two answers are distinct equilibria apart (``tolerances``
        DISTINCT_EQUILIBRIA_MM or _DEG, in the CG or any mount), not one within round-off."""
        return (max(self.cg_translation_mm, self.mount_deflection_mm) >= tol.DISTINCT_EQUILIBRIA_MM
                or max(self.cg_rotation_deg, self.mount_rotation_deg) >= tol.DISTINCT_EQUILIBRIA_DEG)

    def as_dict(self) -> dict[str, float]:
        """The JSON form."""
        return {k: getattr(self, k) for k in DEVIATION_KEYS}


def deviation(a, b) -> Deviation:
    """Deviation between two answers that report ``cg_translation_mm``, ``cg_rotation_deg``
    and ``mounts`` (each with name, deflection_mm, rotation_deg, force_N), mounts by name."""
    mb = {m.name: m for m in b.mounts}

    def worst(attr):
        return max(float(np.abs(np.subtract(getattr(m, attr), getattr(mb[m.name], attr))).max()) for m in a.mounts)

    return Deviation(
        float(np.abs(np.subtract(a.cg_translation_mm, b.cg_translation_mm)).max()),
        float(np.abs(np.subtract(a.cg_rotation_deg, b.cg_rotation_deg)).max()),
        worst("deflection_mm"), worst("rotation_deg"), worst("force_N"))


@dataclass(frozen=True)
class Largest:
    """The largest difference between two answers of one case, and what it is in.

    Attributes:
        mm: the largest translation difference (CG translation or a mount deflection), mm.
        mm_where: its quantity in words ('CG zp', 'rear_strut/mount2 u').
        deg: the largest rotation difference (CG rotation or a mount rotation), deg.
        deg_where: its quantity in words ('CG beta', 'engine rv').
    """

    mm: float
    mm_where: str
    deg: float
    deg_where: str

    def exceeds(self, mm: float, deg: float) -> bool:
        """True when either difference is above its limit (mm, deg)."""
        return self.mm > mm or self.deg > deg


def largest(a, b) -> Largest:
    """``Largest`` between two answers (as ``deviation``: CG and ``mounts`` by name)."""
    mb = {m.name: m for m in b.mounts}
    lin = [(abs(float(x - y)), f"CG {n}") for x, y, n in zip(a.cg_translation_mm, b.cg_translation_mm, ("xp", "yp", "zp"))]
    rot = [(abs(float(x - y)), f"CG {n}") for x, y, n in zip(a.cg_rotation_deg, b.cg_rotation_deg,
                                                            ("alpha", "beta", "gamma"))]
    for m in a.mounts:
        o = mb[m.name]
        lin += [(abs(float(x - y)), f"{m.name} {d}") for x, y, d in zip(m.deflection_mm, o.deflection_mm, "uvw")]
        rot += [(abs(float(x - y)), f"{m.name} r{d}") for x, y, d in zip(m.rotation_deg, o.rotation_deg, "uvw")]
    (mm, mw), (dg, dw) = max(lin), max(rot)
    return Largest(mm, mw, dg, dw)


@dataclass(frozen=True)
class SolveInfo:
    """How one MuJoCo answer was reached.

    Attributes:
        converged: its own stopping rule was met.
        steps: time steps (settle) or Newton iterations.
        wall_s: wall time, s.
        max_residual: MuJoCo's inverse-dynamics residual at its answer, N and N m.
        message: what stopped it.
    """

    converged: bool
    steps: int
    wall_s: float
    max_residual: float
    message: str


@dataclass(frozen=True)
class CaseCheck:
    """The cross-check of one load case.

    Attributes:
        name: load case.
        ill_posed: exact kinematics is ill-posed here (no agreement required).
        exact_converged: the analytic exact solve converged.
        settle: MuJoCo time-stepping to rest.
        newton: MuJoCo Newton on the inverse-dynamics residual.
        inverse_residual_at_exact: max |qfrc_inverse| at the analytic answer, N and N m.
        settle_vs_exact, newton_vs_exact: the required agreements.
        paper_vs_exact: the paper kinematics' difference from exact (a finding).
        agree: every required agreement holds; None for an ill-posed case.  At an unstable
            equilibrium (the analytic answer flagged so) the settle is not required: the
            dynamics leave such a point, and MuJoCo's Newton is the check.
        unstable: the analytic exact answer is an unstable equilibrium.
        exact_residual_at_settle, exact_residual_at_newton: the analytic exact equations'
            largest residual (N, N m) at MuJoCo's settled and Newton answers (NaN where that
            answer is not finite): each side's answer checked in the other's equations.
        several_equilibria: the answers differ beyond the tolerances, as distinct equilibria
            (``Deviation.distinct``: 1 mm or 1 deg apart at least), yet each is an
            equilibrium of both sides' equations (MuJoCo's residual at the analytic answer and
            the analytic residual at the differing MuJoCo answer below INVERSE_RESIDUAL, both
            solves converged): the model has several equilibria for this load, and the
            answer printed by ``pms solve`` is one of them.  Not a disagreement of the
            solvers (``agree`` None: not required), reported as its own verdict.
        settle_cg, newton_cg: MuJoCo's CG translation (mm) and rotation vector (deg).
        extrapolated: a deflection of MuJoCo's settled or Newton answer lies beyond its
            curve's data (the answer rests on no data there).
        extrapolation: which: one line per mount direction (see ``beyond_data_lines``).
    """

    name: str
    ill_posed: bool
    exact_converged: bool
    settle: SolveInfo
    newton: SolveInfo
    inverse_residual_at_exact: float
    settle_vs_exact: Deviation
    newton_vs_exact: Deviation
    paper_vs_exact: Deviation
    agree: bool | None
    settle_cg: tuple[tuple[float, ...], tuple[float, ...]] = ((), ())
    newton_cg: tuple[tuple[float, ...], tuple[float, ...]] = ((), ())
    extrapolated: bool = False
    extrapolation: tuple[str, ...] = ()
    unstable: bool = False
    exact_residual_at_settle: float = float("nan")
    exact_residual_at_newton: float = float("nan")
    several_equilibria: bool = False


@dataclass(frozen=True)
class CrossCheck:
    """A model's cross-check.

    Attributes:
        model: model name.
        mujoco_version: the MuJoCo that ran.
        options: the options of the check (strut model, rotational set, strut mass kg).
        cases: one CaseCheck per load case.
        exact, paper: the analytic results that were compared.
    """

    model: str
    mujoco_version: str
    options: Options
    cases: tuple[CaseCheck, ...]
    exact: ModelResult | None = None
    paper: ModelResult | None = None

    @property
    def all_agree(self) -> bool:
        """True when every case that must agree does."""
        return all(c.agree is not False for c in self.cases)

    @property
    def exact_result(self) -> ModelResult:
        """``exact`` (a check made by ``crosscheck`` has it); ValueError when it is None."""
        if self.exact is None:
            raise ValueError(f"{self.model}: the cross-check holds no exact-kinematics result")
        return self.exact

    @property
    def paper_result(self) -> ModelResult:
        """``paper`` (a check made by ``crosscheck`` has it); ValueError when it is None."""
        if self.paper is None:
            raise ValueError(f"{self.model}: the cross-check holds no paper-kinematics result")
        return self.paper


def _info(s) -> SolveInfo:
    return SolveInfo(bool(s.converged), int(s.iterations), float(s.wall_s), float(s.max_residual), s.message)


def beyond_data_lines(system, answer) -> list[str]:
    """One line per mount direction whose deflection in MuJoCo's ``answer`` (an ``MjStatic``
    of ``system``; deflections mm and deg) lies beyond its curve's data, naming the mount,
    the direction, the value and the data's end (mm or deg)."""
    out = []
    for conn, m in zip(system.connections, answer.mounts):
        curves = tuple(cv.mount if isinstance(cv, MjSeries) else cv for cv in (*conn.translational, *conn.rotational))
        values = (*m.deflection_mm, *m.rotation_deg)  # the mount's own (an attachment's apart)
        for k, (curve, v) in enumerate(zip(curves, values)):
            unit, factor = ("mm", MM) if k < 3 else ("deg", DEG)
            if curve.beyond_data(v * factor):
                lo, hi = curve.data_range
                end, which = (hi, "last") if v * factor > hi else (lo, "first")
                out.append(f"mount '{m.name}' {'translational' if k < 3 else 'rotational'}.{'uvw'[k % 3]}: "
                           f"deflection {v:.4g} {unit} lies beyond the curve's data (its {which} point is at "
                           f"{end / factor:.4g} {unit}): extrapolated")
    return out


def crosscheck(model: Model, cases: Sequence[str] | None = None, *, options: Options | None = None,
               strut: StrutModel | None = None, rotational: RotationalSet | None = None,
               strut_mass: float | None = None) -> CrossCheck:
    """Cross-check the load cases of ``model`` (all, or those named) against MuJoCo.

    Args:
        model: the system.
        cases: load case names (None: all).
        options: the strut model, rotational set and MuJoCo strut mass (its kinematics and
            method are not used: the analytic side is solved in both kinematics by Newton);
            or give strut, rotational and strut_mass one by one (see ``Options``).
    """
    import mujoco

    from pms_mujoco.statics import inverse_residual, newton_static, settle
    from pms_mujoco.system import build_system

    options = Options.resolve(options, strut=strut, rotational=rotational, strut_mass=strut_mass)
    exact = analyse(model, cases, options=options.with_(kinematics="exact", method="newton"))
    paper = analyse(model, cases, options=options.with_(kinematics="paper", method="newton"))
    with warnings.catch_warnings():  # what they say (ill-posed, placeholder inertia) is reported per case
        warnings.simplefilter("ignore")
        system = build_system(model, options)
    out = []
    for row, (ce, cp) in enumerate(zip(exact.cases, paper.cases)):
        lc = model.case(ce.name)
        load = (lc.force, lc.moment)
        s = settle(system, load)
        n = newton_static(system, load)
        poses = np.array([[*(np.array(b.translation_mm) * MM), *(np.array(b.rotation_deg) * DEG)] for b in ce.bodies])
        inv = float(inverse_residual(system, poses, load))
        ill = ce.ill_posed
        ds, dn = deviation(s, ce), deviation(n, ce)
        # a dynamic settle leaves an unstable equilibrium: there only MuJoCo's Newton (on the
        # same equations) and the inverse residual are required to agree
        settle_ok = ce.unstable or (s.converged and ds.within_tolerance())
        agree = None if ill else bool(
            ce.converged and settle_ok and n.converged and dn.within_tolerance() and inv <= tol.INVERSE_RESIDUAL)
        # each MuJoCo answer in the analytic equations: a differing answer that satisfies both
        # sides' equations is another equilibrium, not an error of either solver
        rs, rn = (_exact_residual(exact, row, a) for a in (s, n))
        elsewhere = [(d, r) for a, d, r in ((s, ds, rs), (n, dn, rn)) if a.converged and not d.within_tolerance()]
        several = bool(agree is False and ce.converged and inv <= tol.INVERSE_RESIDUAL and elsewhere
                       and all(r <= tol.INVERSE_RESIDUAL and d.distinct() for d, r in elsewhere)
                       and (s.converged or ce.unstable) and n.converged)
        if several:
            agree = None
        beyond = tuple(dict.fromkeys(beyond_data_lines(system, s) + beyond_data_lines(system, n)))
        out.append(CaseCheck(ce.name, ill, ce.converged, _info(s), _info(n), inv, ds, dn, deviation(cp, ce), agree,
                             (s.cg_translation_mm, s.cg_rotation_deg), (n.cg_translation_mm, n.cg_rotation_deg),
                             bool(beyond), beyond, ce.unstable, rs, rn, several))
    return CrossCheck(model.name, mujoco.__version__, options, tuple(out), exact, paper)


def _exact_residual(exact, row: int, answer) -> float:
    """The largest residual (N, N m) of the analytic exact equations of case ``row`` of
    ``exact`` (a SolvedSystem) at MuJoCo's ``answer`` (its poses are the exact kinematics'
    unknowns: per body translation m and rotation vector rad); NaN if not finite."""
    x = np.asarray(answer.poses, dtype=float).reshape(1, -1)
    if not np.all(np.isfinite(x)) or x.shape[1] != exact.assembly.n:
        return float("nan")
    r = exact.kinematics.residual(x, np.array([row]), jacobian=False)[0]
    return float(np.max(np.abs(r)))


def crosscheck_dict(cc: CrossCheck) -> dict:
    """The JSON form of a cross-check (``pms crosscheck --format json``)."""
    return {
        "model": cc.model,
        "mujoco_version": cc.mujoco_version,
        "options": {k: v for k, v in cc.options.as_dict().items() if k in ("strut", "rotational", "strut_mass")},
        "summary": verdict_line(cc),
        "tolerances": {"mm": tol.CROSSCHECK_MM, "deg": tol.CROSSCHECK_DEG, "N": tol.CROSSCHECK_N,
                       "inverse_residual": tol.INVERSE_RESIDUAL},
        "all_agree": cc.all_agree,
        "cases": [{
            "name": c.name,
            "ill_posed": c.ill_posed,
            "unstable": c.unstable,
            "several_equilibria": c.several_equilibria,
            "agree": c.agree,
            "exact_converged": c.exact_converged,
            "settle": {"converged": c.settle.converged, "steps": c.settle.steps, "wall_s": c.settle.wall_s,
                       "max_residual": c.settle.max_residual, "message": c.settle.message},
            "newton": {"converged": c.newton.converged, "iterations": c.newton.steps, "wall_s": c.newton.wall_s,
                       "max_residual": c.newton.max_residual, "message": c.newton.message},
            "inverse_residual_at_exact": c.inverse_residual_at_exact,
            "exact_residual_at_settle": c.exact_residual_at_settle,
            "exact_residual_at_newton": c.exact_residual_at_newton,
            "extrapolated": c.extrapolated,
            "extrapolation": list(c.extrapolation),
            "diff": {"settle_vs_exact": c.settle_vs_exact.as_dict(), "newton_vs_exact": c.newton_vs_exact.as_dict(),
                     "paper_vs_exact": c.paper_vs_exact.as_dict()},
        } for c in cc.cases],
    }


def _pose(t, r) -> str:
    """A CG pose in words: translation mm and rotation vector deg."""
    return "(" + ", ".join(f"{float(v):.1f}" for v in t) + ") mm, (" + ", ".join(f"{float(v):.1f}" for v in r) + ") deg"


def verdict_line(cc: CrossCheck) -> str:
    """How many cases were compared, how many agree, and how many could not be compared."""
    compared = [c for c in cc.cases if c.agree is not None]
    agree = sum(1 for c in compared if c.agree)
    skipped = len(cc.cases) - len(compared)
    several = sum(1 for c in cc.cases if c.several_equilibria)
    head = f"{len(cc.cases)} cases: {len(compared)} compared, {agree} agree"
    if skipped - several:
        head += f", {skipped - several} not comparable (ill-posed: the equilibrium is not unique)"
    if several:
        head += (f", {several} with several equilibria (the analytic and a MuJoCo answer differ, "
                 "both residual-clean in both sides' equations)")
    if not cc.cases:
        return head + ": nothing to compare (no load case)"
    if not compared:
        return head + ": NOTHING WAS CHECKED"
    return head + (": all compared cases agree" if agree == len(compared) else ": SOME CASES DISAGREE")


def crosscheck_text(cc: CrossCheck) -> str:
    """A table of a cross-check: one row per case."""
    o = cc.options
    lines = [f"Cross-check of {cc.model} against MuJoCo {cc.mujoco_version} (strut {o.strut}, "
             f"rotational {o.rotational}); required: <= {tol.CROSSCHECK_MM:g} mm, <= {tol.CROSSCHECK_DEG:g} deg, "
             f"<= {tol.CROSSCHECK_N:g} N, inverse residual <= {tol.INVERSE_RESIDUAL:g}", ""]
    head = ["case", "settle steps", "settle ms", "newton it", "newton ms", "inverse at exact N, N m",
            "settle-exact mm/deg/N", "newton-exact mm/deg/N", "paper-exact mm (where) / deg (where)", "verdict"]
    rows = []
    for c in cc.cases:
        def d3(d):
            return f"{max(d.cg_translation_mm, d.mount_deflection_mm):.1e} / {max(d.cg_rotation_deg, d.mount_rotation_deg):.1e} / {d.force_N:.1e}"
        verdict = "several equilibria" if c.several_equilibria else "ill-posed (not required)" if c.agree is None else ("DISAGREE" if not c.agree else
                                                                       "agree (unstable: Newton)" if c.unstable else "agree")
        verdict += " (extrapolated)" if c.extrapolated else ""
        p = largest(cc.paper.case(c.name), cc.exact.case(c.name)) if cc.paper is not None and cc.exact is not None else None
        rows.append([c.name, str(c.settle.steps), f"{c.settle.wall_s * 1e3:.0f}", str(c.newton.steps),
                     f"{c.newton.wall_s * 1e3:.1f}", f"{c.inverse_residual_at_exact:.1e}", d3(c.settle_vs_exact),
                     d3(c.newton_vs_exact), f"{p.mm:.3f} ({p.mm_where}) / {p.deg:.3f} ({p.deg_where})"
                     if p is not None else "", verdict])
    widths = [max(len(r[i]) for r in [head] + rows) for i in range(len(head))]
    for r in [head, ["-" * w for w in widths]] + rows:
        lines.append("  ".join(x.ljust(w) if i in (0, 9) else x.rjust(w) for i, (x, w) in enumerate(zip(r, widths))).rstrip())
    lines.append("")
    lines.append("inverse at exact: MuJoCo's largest inverse-dynamics residual (N, N m) at the analytic answer; "
                 "paper-exact: the paper kinematics' largest difference from exact, translations (mm) and rotations "
                 "(deg), each with the quantity it is in (a finding, not a check)")
    lines.append(verdict_line(cc))
    for c in cc.cases:
        if c.several_equilibria:
            e = cc.exact.case(c.name) if cc.exact is not None else None
            lines.append(f"{c.name}: several equilibria: analytic CG {_pose(e.cg_translation_mm, e.cg_rotation_deg) if e else '?'}"
                         f"{' (unstable)' if c.unstable else ''}; MuJoCo settle {_pose(*c.settle_cg)}, Newton "
                         f"{_pose(*c.newton_cg)}; residuals: MuJoCo's at the analytic answer "
                         f"{c.inverse_residual_at_exact:.1e}, the analytic at MuJoCo's {c.exact_residual_at_settle:.1e} "
                         f"(settle), {c.exact_residual_at_newton:.1e} (Newton) N or N m")
        lines += [f"{c.name}: MuJoCo: {w}" for w in c.extrapolation]
    return "\n".join(lines) + "\n"
