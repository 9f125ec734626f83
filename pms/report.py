"""The validation report: the paper's tables, the analytic solver and MuJoCo side by side.

``pms validate [--out validation/]`` solves every model in ``models/`` in every strut model
and rotational set, by the paper kinematics, the exact kinematics, MuJoCo settled and MuJoCo
Newton, and writes ``report.md`` with its figures.  The report holds no timings (those are
in ``benchmarks/``), so the same code and models give the same report.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Sequence

import numpy as np

from . import plots
from pms_analytic import tolerances as tol
from pms_analytic.analysis import analyse
from .crosscheck import CrossCheck, crosscheck
from .files import atomic_write
from pms_analytic.model import Model, connections
from pms_analytic.reader import read_model
from pms_analytic.reference import CASE as PAPER_CASE
from pms_analytic.reference import TABLE7, TABLE9
from pms_analytic.units import DEG, MM

PAPER_MODEL = "shangguan2011"
CONFIGS_STRUT = (("generic", "all"), ("generic", "strut-mount1"), ("generic", "none"), ("simplified", "none"))
CONFIGS_PLAIN = (("generic", "all"), ("simplified", "none"))
SET_NAMES = {"all": "set I (all)", "strut-mount1": "set II (strut mount 1)", "none": "set III (none)"}


@dataclass
class ModelRun:
    """Every configuration of one model, cross-checked.

    Attributes:
        stem: file name without .toml.
        path: the model file.
        model: the model.
        header: the comment block at the top of the file (its documentation).
        checks: (strut, rotational) -> the cross-check (with the exact and paper results).
    """

    stem: str
    path: Path
    model: Model
    header: str
    checks: dict[tuple[str, str], CrossCheck]


def config_label(strut: str, rotational: str) -> str:
    """'generic, set I (all)' or 'simplified'."""
    return "simplified" if strut == "simplified" else f"generic, {SET_NAMES[rotational]}"


def _header(path: Path) -> str:
    lines = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        lines.append(line[1:].strip())
    return " ".join(lines)


def run_model(path: Path) -> ModelRun:
    """Solve and cross-check one model file in every configuration it has."""
    model = read_model(path)
    configs = CONFIGS_STRUT if model.struts else CONFIGS_PLAIN
    checks = {cfg: crosscheck(model, strut=cfg[0], rotational=cfg[1]) for cfg in configs}
    return ModelRun(path.stem, path, model, _header(path), checks)


def run_models(models_dir: Path) -> list[ModelRun]:
    """Every model in ``models_dir``, the paper's first, then by name."""
    paths = sorted(Path(models_dir).glob("*.toml"), key=lambda p: (p.stem != PAPER_MODEL, p.stem))
    return [run_model(p) for p in paths]


# -- formatting ---------------------------------------------------------------------------

def f3(v: float) -> str:
    """Fixed, 3 decimals (mm, deg, N in tables); no '-0.000'."""
    text = f"{float(v):.3f}"
    return "0.000" if text == "-0.000" else text


def f2(v: float) -> str:
    """Fixed, 2 decimals; no '-0.00'."""
    text = f"{float(v):.2f}"
    return "0.00" if text == "-0.00" else text


def sci(v: float) -> str:
    """Scientific, 2 digits (deviations, residuals)."""
    return f"{v:.1e}"


def table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """A Markdown table."""
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out + [""]


# -- the paper's example --------------------------------------------------------------------

def _published_section(run: ModelRun) -> list[str]:
    cc = run.checks[("generic", "all")]
    paper, exact = cc.paper.case(PAPER_CASE), cc.exact.case(PAPER_CASE)
    mj = next(c for c in cc.cases if c.name == PAPER_CASE)
    lines = ["#### Table 7: CG displacement, typical1 (3 g lateral), generic strut model", ""]
    ref = TABLE7["generic"]
    rows = [["published (paper)", *map(f2, ref)],
            ["pms, paper kinematics", *map(f3, (*paper.cg_translation_mm, *paper.cg_rotation_deg))],
            ["deviation from published", *map(f3, np.subtract((*paper.cg_translation_mm, *paper.cg_rotation_deg), ref))],
            ["pms, exact kinematics", *map(f3, (*exact.cg_translation_mm, *exact.cg_rotation_deg))],
            ["MuJoCo, settled", *map(f3, (*mj.settle_cg[0], *mj.settle_cg[1]))]]
    lines += table(["", "xp (mm)", "yp (mm)", "zp (mm)", "alpha (deg)", "beta (deg)", "gamma (deg)"], rows)
    dev_t = np.abs(np.subtract(paper.cg_translation_mm, ref[:3])).max()
    dev_r = np.abs(np.subtract(paper.cg_rotation_deg, ref[3:])).max()
    lines += [f"Largest deviation of the paper kinematics from the published CG: {f3(dev_t)} mm and "
              f"{f3(dev_r)} deg (required: {tol.PAPER_CG_MM} mm, {tol.PAPER_CG_DEG} deg). The exact kinematics and "
              "MuJoCo (which agree with each other to the cross-check tolerance) differ from the paper's "
              "small-angle answer by tenths of a millimetre: that is the kinematics, not an error (see the findings below).", ""]
    lines += ["#### Table 9: mount deflections (LCS, total) and reactions (PCS), typical1, generic", ""]
    rows = []
    worst_d = worst_f = 0.0
    for name, (defl, force) in TABLE9["generic"].items():
        mp, me = paper.mount(name), exact.mount(name)
        dd = np.subtract(mp.deflection_mm, defl)
        df = np.subtract(mp.force_N, force)
        worst_d, worst_f = max(worst_d, np.abs(dd).max()), max(worst_f, np.abs(df).max())
        rows.append([name, "published", *map(f2, defl), *map(f2, force)])
        rows.append(["", "paper kinematics", *map(f3, mp.deflection_mm), *map(f2, mp.force_N)])
        rows.append(["", "deviation", *map(f3, dd), *map(f2, df)])
        rows.append(["", "exact kinematics", *map(f3, me.deflection_mm), *map(f2, me.force_N)])
    lines += table(["mount", "", "u (mm)", "v (mm)", "w (mm)", "Fx (N)", "Fy (N)", "Fz (N)"], rows)
    lines += [f"Largest deviation: {f3(worst_d)} mm in deflection (required {tol.PAPER_DEFLECTION_MM} mm) and "
              f"{f2(worst_f)} N in force (required {tol.PAPER_FORCE_N} N); the paper prints two decimals.", ""]
    return lines


def _simplified_section(run: ModelRun) -> list[str]:
    cc = run.checks[("simplified", "none")]
    c = cc.paper.case(PAPER_CASE)
    model = run.model
    cg = model.powertrain.cg
    pos = {m.name: m.position for m in model.mounts}
    pos.update({s.name: s.simplified.position for s in model.struts})
    printed = sum(np.cross(pos[n] - cg, f) for n, (_, f) in TABLE9["simplified"].items())
    ours = sum(np.cross(pos[m.name] - cg, m.force_N) for m in c.mounts)
    ref = TABLE7["simplified"]
    lines = ["#### The simplified (conventional) strut model, typical1", "",
             "The paper's simplified rows cannot be reproduced by any self-consistent model. Taking the "
             "printed reactions of Table 9 at their Table 2 positions, their moments about the CG sum to "
             f"({', '.join(f2(v) for v in printed)}) N m with no load moment: about Yp they leave "
             f"{f2(printed[1])} N m unbalanced, while the force sums balance. This solver's simplified answer "
             f"balances (its moments sum to {sci(np.abs(ours).max())} N m); its incremental part follows the "
             "model, but the dead-weight deflections built into the printed rows are not a rigid-body "
             "displacement field. The rows are shown with their deviation; nothing is tuned to hide it.", ""]
    rows = [["published (paper)", *map(f2, ref)],
            ["pms, paper kinematics", *map(f3, (*c.cg_translation_mm, *c.cg_rotation_deg))],
            ["deviation", *map(f3, np.subtract((*c.cg_translation_mm, *c.cg_rotation_deg), ref))]]
    lines += table(["CG", "xp (mm)", "yp (mm)", "zp (mm)", "alpha (deg)", "beta (deg)", "gamma (deg)"], rows)
    rows = []
    for name, (defl, force) in TABLE9["simplified"].items():
        m = c.mount(name)
        rows.append([name, "published", *map(f2, defl), *map(f2, force)])
        rows.append(["", "paper kinematics", *map(f3, m.deflection_mm), *map(f2, m.force_N)])
        rows.append(["", "deviation", *map(f3, np.subtract(m.deflection_mm, defl)), *map(f2, np.subtract(m.force_N, force))])
    lines += table(["mount", "", "u (mm)", "v (mm)", "w (mm)", "Fx (N)", "Fy (N)", "Fz (N)"], rows)
    return lines


def _first_order_finding(run: ModelRun) -> list[str]:
    """Paper vs exact at vanishing load, with and without the dead weight."""
    def rel(model, scale):
        small = replace(model, load_cases=tuple(replace(c, force=c.force * scale, moment=c.moment * scale)
                                                for c in model.load_cases))
        p, e = analyse(small), analyse(small, kinematics="exact")
        return [np.abs(np.subtract(a.cg_translation_mm, b.cg_translation_mm)).max() / np.abs(a.cg_translation_mm).max()
                for a, b in zip(p.cases, e.cases)]

    model = run.model
    weightless = replace(model, gravity=1e-9)
    rows = []
    for scale in (1e-2, 1e-3, 1e-4):
        with_w, without = rel(model, scale), rel(weightless, scale)
        rows.append([f"{scale:g}", sci(max(with_w)), sci(min(with_w)), sci(max(without)), sci(min(without))])
    return ["#### Paper kinematics vs exact kinematics", "",
            "With every load scaled down by a factor s, the relative difference between the paper and the exact "
            "CG displacement (largest |difference| / largest displacement, over the six cases) does not vanish "
            "with s when the dead weight is on; it does, linearly, when gravity is switched off. The paper "
            "kinematics keep the static reaction at its Table 2 arm (R x F0), so they miss the geometric "
            "stiffness of the dead-weight preload: the two kinematics agree only to zeroth order in the presence "
            "of a preload, and differ at first order by a constant fraction of the displacement (0.03-4 % here). "
            "At the paper's full loads the difference is a few tenths of a millimetre (figure below).", ""] + \
        table(["load scale s", "with weight: max", "with weight: min", "no weight: max", "no weight: min"], rows)


def _set_iii_section(run: ModelRun) -> list[str]:
    cc = run.checks[("generic", "none")]
    rows = []
    for c in cc.cases:
        n = c.newton_vs_exact
        rows.append([c.name, "yes" if c.ill_posed else "no", "yes" if c.exact_converged else "NO",
                     "yes" if c.newton.converged else "NO", sci(n.cg_translation_mm), f3(n.mount_rotation_deg)])
    return ["#### Set III (no rotational stiffness)", "",
            "With no rotational stiffness at the strut's mounts, the strut can spin about P1P2: a mechanism that "
            "carries no load. In the paper kinematics the equations stay consistent; this solver takes a "
            "minimum-norm step for that mode and warns on every result. In exact kinematics mount 1's frame "
            "turns with the strut, the roll is held only by second-order effects and the equilibrium is not "
            "unique: the cross-check marks these cases ill-posed and does not require agreement. The table shows "
            "how far MuJoCo's Newton answer lies from the analytic one (CG translation, and the largest mount "
            "rotation, which carries the strut roll):", ""] + \
        table(["case", "ill-posed", "exact converged", "MuJoCo Newton converged", "CG difference (mm)",
               "mount rotation difference (deg)"], rows) + \
        ["The powertrain lands in nearly the same place; the strut's roll does not: each solver picks one of "
         "many equilibria.", ""]


# -- every case, configuration and method -------------------------------------------------

def _cg_tables(run: ModelRun) -> list[str]:
    lines = []
    for (strut, rot), cc in run.checks.items():
        lines += [f"#### {config_label(strut, rot)}", ""]
        rows = []
        for c in cc.cases:
            p, e = cc.paper.case(c.name), cc.exact.case(c.name)
            note = " (ill-posed)" if c.ill_posed else ""
            for label, t, r, ok in (("paper", p.cg_translation_mm, p.cg_rotation_deg, p.converged),
                                    ("exact" + note, e.cg_translation_mm, e.cg_rotation_deg, e.converged),
                                    ("MuJoCo settled" + note, *c.settle_cg, c.settle.converged),
                                    ("MuJoCo Newton" + note, *c.newton_cg, c.newton.converged)):
                rows.append([c.name if label == "paper" else "", label, *map(f3, (*t, *r)), "yes" if ok else "NO"])
        lines += table(["case", "method", "xp (mm)", "yp (mm)", "zp (mm)", "alpha (deg)", "beta (deg)",
                        "gamma (deg)", "converged"], rows)
    return lines


def _mount_tables(run: ModelRun) -> list[str]:
    cc = run.checks[("generic", "all")]
    lines = ["Mount deflections (LCS, total) and reactions (PCS), generic strut model "
             "(simplified for a model without a strut is the same layout without rotational stiffness), "
             "rotational set I, paper and exact kinematics:", ""]
    for c in cc.cases:
        p, e = cc.paper.case(c.name), cc.exact.case(c.name)
        rows = []
        for mp, me in zip(p.mounts, e.mounts):
            rows.append([mp.name, "paper", *map(f3, mp.deflection_mm), *map(f2, mp.force_N),
                         " ".join(map(str, mp.range_translational))])
            rows.append(["", "exact", *map(f3, me.deflection_mm), *map(f2, me.force_N),
                         " ".join(map(str, me.range_translational))])
        desc = run.model.case(c.name).description
        lines += [f"#### {c.name}" + (f" ({desc})" if desc else ""), ""]
        lines += table(["mount", "kinematics", "u (mm)", "v (mm)", "w (mm)", "Fx (N)", "Fy (N)", "Fz (N)",
                        "ranges u v w"], rows)
    return lines


def _crosscheck_table(run: ModelRun) -> list[str]:
    rows = []
    for cfg, cc in run.checks.items():
        for c in cc.cases:
            s, n = c.settle_vs_exact, c.newton_vs_exact
            verdict = "ill-posed (not required)" if c.agree is None else ("agree" if c.agree else "**DISAGREE**")
            rows.append([config_label(*cfg), c.name,
                         sci(max(s.cg_translation_mm, s.mount_deflection_mm)), sci(max(s.cg_rotation_deg, s.mount_rotation_deg)),
                         sci(s.force_N), sci(max(n.cg_translation_mm, n.mount_deflection_mm)),
                         sci(max(n.cg_rotation_deg, n.mount_rotation_deg)), sci(n.force_N),
                         sci(c.inverse_residual_at_exact), verdict])
    return [f"Largest |difference| from the analytic exact answer (required: {tol.CROSSCHECK_MM:g} mm, "
            f"{tol.CROSSCHECK_DEG:g} deg, {tol.CROSSCHECK_N:g} N; MuJoCo's inverse-dynamics residual at the "
            f"analytic answer: {tol.INVERSE_RESIDUAL:g} N or N m):", ""] + \
        table(["configuration", "case", "settled: mm", "deg", "N", "Newton: mm", "deg", "N", "inverse residual",
               "verdict"], rows)


# -- figures ------------------------------------------------------------------------------

def figures(run: ModelRun) -> dict[str, bytes]:
    """The PNG figures of one model, by file name."""
    cc = run.checks[("generic", "all")]
    names = [c.name for c in cc.cases]
    label = run.model.name
    values = {
        "paper kinematics": np.array([[*cc.paper.case(n).cg_translation_mm, *cc.paper.case(n).cg_rotation_deg] for n in names]),
        "exact kinematics": np.array([[*cc.exact.case(n).cg_translation_mm, *cc.exact.case(n).cg_rotation_deg] for n in names]),
        "MuJoCo (settled)": np.array([[*c.settle_cg[0], *c.settle_cg[1]] for c in cc.cases]),
    }
    out = {f"{run.stem}_cg.png": plots.cg_bars(names, values, f"CG displacement from the static equilibrium by method: {label}")}
    conns = connections(run.model, "generic", "all")

    def si(m):
        return [*(np.array(m.deflection_mm) * MM), *(np.array(m.rotation_deg) * DEG)]

    static = np.array([si(m) for m in cc.paper.static.mounts])
    points = {n: np.array([si(m) for m in cc.paper.case(n).mounts]) for n in names}
    out[f"{run.stem}_curves.png"] = plots.mount_curves(
        conns, static, points, f"Mount curves with the static point and each case's operating point "
                               f"(paper kinematics, generic, set I): {label}")
    diffs = {}
    for cfg, check in run.checks.items():
        if cfg[1] == "none" and cfg[0] == "generic":
            continue  # ill-posed in exact kinematics
        diffs[config_label(*cfg)] = np.array([[c.paper_vs_exact.mount_deflection_mm, c.paper_vs_exact.cg_rotation_deg]
                                              for c in check.cases])
    out[f"{run.stem}_paper_vs_exact.png"] = plots.paper_vs_exact(names, diffs, f"Paper kinematics minus exact kinematics: {label}")
    devs = {}
    for cfg, check in run.checks.items():
        if cfg == ("generic", "none"):
            continue
        for which in ("settle", "newton"):
            d = [getattr(c, f"{which}_vs_exact") for c in check.cases]
            devs[f"{config_label(*cfg)}: MuJoCo {'settled' if which == 'settle' else 'Newton'}"] = np.array(
                [[max(x.cg_translation_mm, x.mount_deflection_mm), max(x.cg_rotation_deg, x.mount_rotation_deg), x.force_N]
                 for x in d])
    out[f"{run.stem}_crosscheck.png"] = plots.crosscheck_deviations(names, devs, f"MuJoCo vs the analytic exact answer: {label}")
    return out


FIGURE_TEXT = {
    "cg": "CG displacement of each load case by method (generic strut, set I)",
    "curves": "every mount's force-deflection curve in every direction with the static point (white square) and "
              "each case's operating point (paper kinematics, generic, set I); dotted lines: breakpoints",
    "paper_vs_exact": "the paper kinematics' difference from the exact kinematics per case",
    "crosscheck": "MuJoCo's deviation from the analytic exact answer, log scale, against the tolerance (dashed red)",
}


# -- the whole report ---------------------------------------------------------------------

def render(runs: Sequence[ModelRun], mujoco_version: str) -> str:
    """The report's Markdown."""
    lines = ["# Validation report", "",
             "Generated by `pms validate` from the models in `models/`; do not edit by hand. Every number below is "
             "recomputed by that command (a test checks that this file matches a fresh solve).", "",
             f"MuJoCo {mujoco_version}. Methods: **paper** kinematics (method.md section 5, the reading that "
             "reproduces the paper's tables), **exact** kinematics (finite rotations), **MuJoCo settled** "
             "(damped time-stepping to rest) and **MuJoCo Newton** (Newton on MuJoCo's inverse-dynamics "
             "residual). MuJoCo uses its own kinematics and Jacobians (the static preload too) and shares only "
             "the model data and the curve evaluation with the analytic solver.", "",
             "Displacements are from the static equilibrium under the weight; deflections are totals in each "
             "mount's frame; reactions are on the supported body in the powertrain frame.", ""]
    n = 1
    for run in runs:
        lines += [f"## {n}. {run.model.name}", "", f"`models/{run.path.name}`. {run.header}", ""]
        sec = 1
        if run.stem == PAPER_MODEL:
            lines += [f"### {n}.{sec} The published results (typical1) beside this package", ""]
            lines += _published_section(run) + _simplified_section(run)
            sec += 1
            lines += [f"### {n}.{sec} Findings", ""]
            lines += _first_order_finding(run) + _set_iii_section(run)
            lines += ["#### The paper's text and its tables", "",
                      "The text says the strut mounts' u axis lies along P1P2; the tables (Table 3) give every frame "
                      "parallel to the PCS, and only that reproduces the published numbers, so the model file "
                      "follows the tables. g = 9.8 m/s^2 as in the paper.", ""]
            sec += 1
        lines += [f"### {n}.{sec} CG displacement: every case, configuration and method", ""] + _cg_tables(run)
        sec += 1
        lines += [f"### {n}.{sec} Mounts, every case", ""] + _mount_tables(run)
        sec += 1
        lines += [f"### {n}.{sec} Cross-check against MuJoCo", ""] + _crosscheck_table(run)
        sec += 1
        lines += [f"### {n}.{sec} Figures", ""]
        for key, text in FIGURE_TEXT.items():
            fname = f"{run.stem}_{key}.png"
            lines += [f"![{text}]({fname})", "", f"*{fname}: {text}.*", ""]
        n += 1
    return "\n".join(lines).rstrip() + "\n"


def generate(models_dir: Path, out_dir: Path) -> list[Path]:
    """Solve every model, write ``report.md`` and the figures into ``out_dir``; returns the
    files written (each written whole or not at all)."""
    import mujoco

    runs = run_models(models_dir)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for run in runs:
        for name, png in figures(run).items():
            atomic_write(out_dir / name, png)
            written.append(out_dir / name)
    atomic_write(out_dir / "report.md", render(runs, mujoco.__version__))
    written.append(out_dir / "report.md")
    return written
