"""The validation report's figures (matplotlib, Agg), written as PNG bytes.

Every function takes the data it draws and returns PNG bytes; nothing here solves anything.
PNGs are written without a timestamp or software tag, so the same data give the same file.
"""

from __future__ import annotations

import io
import textwrap
from typing import Sequence

import numpy as np

from pms_analytic import tolerances as tol
from pms_analytic.model import Connection
from pms_analytic.units import DEG, MM, deg, mm

METHOD_COLOURS = {"paper kinematics": "#1f77b4", "exact kinematics": "#ff7f0e", "MuJoCo (settled)": "#2ca02c",
                  "published (paper)": "#7f7f7f"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 9, "axes.titlesize": 10, "axes.grid": True, "grid.alpha": 0.3})
    return plt


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None}, bbox_inches="tight")
    _pyplot().close(fig)
    return buf.getvalue()


def cg_bars(cases: Sequence[str], values: dict[str, np.ndarray], title: str) -> bytes:
    """Grouped bars of the CG displacement: one panel per component (x y z mm, alpha beta
    gamma deg), groups = load cases, bars = methods; values[method] is (ncases, 6)."""
    plt = _pyplot()
    labels = ["xp (mm)", "yp (mm)", "zp (mm)", "alpha (deg)", "beta (deg)", "gamma (deg)"]
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5))
    x = np.arange(len(cases))
    width = 0.8 / max(len(values), 1)
    for k, ax in enumerate(axes.flat):
        for i, (method, v) in enumerate(values.items()):
            ax.bar(x + (i - (len(values) - 1) / 2) * width, v[:, k], width, label=method,
                   color=METHOD_COLOURS.get(method))
        ax.set_xticks(x, cases, rotation=35, ha="right")
        ax.set_ylabel(labels[k])
        ax.axhline(0.0, color="black", lw=0.6)
    axes.flat[0].legend(loc="best", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return _png(fig)


def mount_curves(conns: Sequence[Connection], static: np.ndarray, points: dict[str, np.ndarray], title: str) -> bytes:
    """Force-deflection curves of every mount and direction (rows: mounts; columns: u v w
    translational, then u v w rotational where the mount has any), with the static point and
    each load case's operating point.  A curve made from measured points shows them (grey
    dots: the points as read, a loop's both strokes and a rig's zero offset included) under
    the law used (black), over the operating region; a five-range curve shows its tuning
    points (dotted lines) and the whole of its ranges.
    static: (nc, 6) SI deflections; points[case]: (nc, 6)."""
    plt = _pyplot()
    has_rot = any(not c.is_zero for conn in conns for c in conn.mount.rotational)
    ncol = 6 if has_rot else 3
    fig, axes = plt.subplots(len(conns), ncol, figsize=(3.0 * ncol, 2.5 * len(conns)), squeeze=False)
    markers = "ov^sDP*Xhd<>p"
    for i, conn in enumerate(conns):
        curves = (*conn.mount.translational, *conn.mount.rotational)
        for j in range(ncol):
            ax = axes[i, j]
            curve = curves[j]
            rot = j >= 3
            to_x, unit_x = (deg, "deg") if rot else (mm, "mm")
            unit_f = "N m" if rot else "N"
            ax.set_title(f"{conn.name} {'rotational' if rot else 'translational'} {'uvw'[j % 3]}", fontsize=8)
            if curve.is_zero:
                ax.text(0.5, 0.5, "no stiffness", ha="center", va="center", transform=ax.transAxes, color="grey")
                ax.set_xticks([])
                ax.set_yticks([])
                continue
            measured = np.array(curve.measured, dtype=float).reshape(-1, 2)
            ops = [0.0, static[i, j]] + [p[i, j] for p in points.values()]
            if measured.size:  # the operating region, with the measured points in it
                pad = max(0.3 * (max(ops) - min(ops)), 1.0 * (DEG if rot else MM))
                grid = np.linspace(min(ops) - pad, max(ops) + pad, 400)
                near = measured[(measured[:, 0] >= grid[0]) & (measured[:, 0] <= grid[-1])]
                ax.plot(to_x(near[:, 0]), near[:, 1], ".", color="0.55", ms=3, label="measured points", zorder=1)
            else:
                span = max(abs(min(ops)), abs(max(ops)), *(abs(k) for k in curve.knots), 2.0 * (DEG if rot else MM))
                grid = np.linspace(-1.15 * span, 1.15 * span, 400)
                for b in curve.knots:
                    ax.axvline(to_x(b), color="grey", lw=0.5, ls=":")
            ax.plot(to_x(grid), [curve.force(g) for g in grid], color="black", lw=1.2, zorder=2)
            for k, (case, p) in enumerate(points.items()):
                ax.plot(to_x(p[i, j]), curve.force(p[i, j]), markers[k % len(markers)], ms=5, label=case, zorder=4)
            ax.plot(to_x(static[i, j]), curve.force(static[i, j]), "ks", ms=6, mfc="white", label="static", zorder=5)
            ax.set_xlabel(f"deflection ({unit_x})")
            ax.set_ylabel(f"moment ({unit_f})" if rot else f"force ({unit_f})")
    legend: dict[str, object] = {}
    for ax in axes.flat:  # every label once, whichever panel has it
        for h, lab in zip(*ax.get_legend_handles_labels()):
            legend.setdefault(lab, h)
    fig.legend(list(legend.values()), list(legend), loc="upper center", ncol=min(len(legend), 8),
               bbox_to_anchor=(0.5, 1.0))
    fig.suptitle(title, y=1.03)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    return _png(fig)


def curve_fit(x: np.ndarray, f: np.ndarray, fitted, title: str, x_unit: str = "mm", f_unit: str = "N") -> bytes:
    """Measured points beside a fitted curve: the points (x, f in the file's units) and the
    fitted law's force above, the force error (fit minus data) below."""
    plt = _pyplot()
    fig, (top, low) = plt.subplots(2, 1, figsize=(7.5, 6.5), sharex=True, gridspec_kw={"height_ratios": [3, 1.3]})
    x, f = np.asarray(x, float), np.asarray(f, float)
    grid = np.linspace(x.min() - 0.1 * np.ptp(x), x.max() + 0.1 * np.ptp(x), 600)
    top.plot(x, f, ".", color="0.45", ms=4, label="measured points")
    top.plot(grid, [fitted.force(g) for g in grid], color="black", lw=1.3, label="five-range fit")
    for b in fitted.knots:
        top.axvline(b, color="grey", lw=0.6, ls=":")
        low.axvline(b, color="grey", lw=0.6, ls=":")
    top.set_ylabel(f"force ({f_unit})")
    top.legend(loc="best", fontsize=8)
    low.plot(x, [fitted.force(v) for v in x] - f, ".", color="#d62728", ms=3)
    low.axhline(0.0, color="black", lw=0.6)
    low.set_xlabel(f"deflection ({x_unit})")
    low.set_ylabel(f"fit - data ({f_unit})")
    fig.suptitle(textwrap.fill(title, 90))
    fig.tight_layout()
    return _png(fig)


def paper_vs_exact(cases: Sequence[str], diffs: dict[str, np.ndarray], title: str) -> bytes:
    """Bars of the paper kinematics' difference from exact per case: diffs[config] is
    (ncases, 2): the largest mount-deflection difference (mm) and CG-rotation difference (deg)."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.2))
    x = np.arange(len(cases))
    width = 0.8 / max(len(diffs), 1)
    for k, (ax, label) in enumerate(zip(axes, ["largest mount deflection difference (mm)",
                                               "CG rotation difference (deg)"])):
        for i, (config, v) in enumerate(diffs.items()):
            ax.bar(x + (i - (len(diffs) - 1) / 2) * width, v[:, k], width, label=config)
        ax.set_xticks(x, cases, rotation=35, ha="right")
        ax.set_ylabel(label)
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return _png(fig)


def crosscheck_deviations(cases: Sequence[str], devs: dict[str, np.ndarray], title: str) -> bytes:
    """Cross-check deviations on a log scale against the tolerance: three panels (mm, deg,
    N), groups = cases, bars = comparison; devs[label] is (ncases, 3).  A zero is drawn at
    1e-16 (the floor of the axis)."""
    plt = _pyplot()
    floor = 1e-16
    tols = [tol.CROSSCHECK_MM, tol.CROSSCHECK_DEG, tol.CROSSCHECK_N]
    labels = ["translation / deflection (mm)", "rotation (deg)", "force (N)"]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.4))
    x = np.arange(len(cases))
    width = 0.8 / max(len(devs), 1)
    for k, ax in enumerate(axes):
        for i, (label, v) in enumerate(devs.items()):
            ax.bar(x + (i - (len(devs) - 1) / 2) * width, np.maximum(v[:, k], floor), width, label=label,
                   bottom=0)
        ax.axhline(tols[k], color="red", lw=1.2, ls="--", label="tolerance")
        ax.set_yscale("log")
        ax.set_ylim(floor, 10 * tols[k])
        ax.set_xticks(x, cases, rotation=35, ha="right")
        ax.set_ylabel(f"largest |difference|, {labels[k]}")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8, bbox_to_anchor=(0.5, 0.0))
    return _png(fig)


def history_png(hist, title: str = "") -> bytes:
    """A three-panel PNG (CG translation mm, CG rotation vector deg, |mount reaction| N) against
    time of a ``pms_mujoco.dynamics.TimeHistory``.  Each legend sits outside its panel, to the
    right, so that it never covers the transient."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 9), dpi=100)
    ax = fig.subplots(3, 1, sharex=True)
    for k, a in enumerate("xyz"):
        ax[0].plot(hist.t, hist.cg_mm[:, k], label=a)
        ax[1].plot(hist.t, hist.cg_deg[:, k], label=a)
    for c, n in enumerate(hist.names):
        ax[2].plot(hist.t, np.linalg.norm(hist.force_N[:, c], axis=1), label=n)
    ax[0].set_ylabel("CG translation (mm)")
    ax[1].set_ylabel("CG rotation vector (deg)")
    ax[2].set_ylabel("|mount reaction| (N)")
    ax[2].set_xlabel("time (s)")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    if title:
        fig.suptitle(textwrap.fill(title, 80), fontsize=11)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None}, bbox_inches="tight")
    return buf.getvalue()


def sweep_figure(parameters: Sequence[str], values: np.ndarray, outputs: Sequence[str], metrics: np.ndarray,
                 title: str, max_outputs: int = 8, max_parameters: int = 8, max_points: int = 20000) -> bytes:
    """The summary figure of a sweep: one row per output (a per-design number, e.g. the
    largest CG translation, a requirement's value), its histogram over the designs, then its
    scatter against each parameter.  values: (N, P) the designs' parameters; metrics:
    (N, M) the outputs (NaN: not computed; an output without a finite value is left out).
    At most ``max_outputs`` rows, ``max_parameters`` scatter columns and ``max_points``
    points per scatter (every k-th design)."""
    plt = _pyplot()
    metrics = np.asarray(metrics, dtype=float).reshape(len(values), -1)
    keep = [i for i in range(metrics.shape[1]) if np.isfinite(metrics[:, i]).any()][:max_outputs]
    P = min(len(parameters), max_parameters)
    rows, cols = max(len(keep), 1), 1 + P
    fig, axes = plt.subplots(rows, cols, figsize=(2.6 * cols, 2.0 * rows + 0.6), squeeze=False)
    step = max(1, len(values) // max_points)
    for r, i in enumerate(keep):
        y = metrics[:, i]
        ok = np.isfinite(y)
        axes[r, 0].hist(y[ok], bins=40, color="#1f77b4")
        axes[r, 0].set_ylabel(textwrap.fill(outputs[i], 24), fontsize=7)
        axes[r, 0].set_title("designs" if r == 0 else "", fontsize=8)
        for j in range(P):
            ax = axes[r, 1 + j]
            ax.plot(values[::step, j], y[::step], ".", ms=1.5, alpha=0.5, color="#ff7f0e")
            if r == len(keep) - 1:
                ax.set_xlabel(parameters[j], fontsize=8)
            ax.tick_params(labelsize=7)
    if not keep:
        axes[0, 0].text(0.5, 0.5, "no output to show", ha="center", va="center", transform=axes[0, 0].transAxes)
    fig.suptitle(title)
    fig.tight_layout()
    return _png(fig)


def convergence_figure(history: Sequence[float], title: str, ylabel: str) -> bytes:
    """The optimiser's convergence history: the best objective after each generation."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    ax.plot(np.arange(1, len(history) + 1), history, "o-", ms=3)
    ax.set_xlabel("generation")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    fig.tight_layout()
    return _png(fig)
