"""The validation report's figures (matplotlib, Agg), written as PNG bytes.

Every function takes the data it draws and returns PNG bytes; nothing here solves anything.
PNGs are written without a timestamp or software tag, so the same data give the same file.
"""

from __future__ import annotations

import io
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pms_analytic.model import tolerances as tol
from pms_analytic.model.model import Connection
from pms_analytic.model.units import DEG, MM, deg, mm

METHOD_COLOURS = {"paper kinematics": "#1f77b4", "exact kinematics": "#ff7f0e", "MuJoCo (settled)": "#2ca02c",
                  "published (paper)": "#7f7f7f"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 9, "axes.titlesize": 10, "axes.grid": True, "grid.alpha": 0.3})
    return plt


def _png(fig) -> bytes:
    """The figure as PNG bytes, as laid out (by ``tight_layout`` or ``_margins``): one draw
    (``bbox_inches="tight"`` would add a whole draw to find what to crop)."""
    fig.set_layout_engine(None)  # ``tight_layout`` leaves a placeholder engine, for which savefig draws once more
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    _pyplot().close(fig)
    return buf.getvalue()


def _top_title(fig, text: str, **kwargs) -> float:
    """The figure's title, its first line 0.1 in below the top edge; returns the inches its
    lines take (0.2 each) with that space, for ``_margins``."""
    fig.suptitle(text, y=1.0 - 0.1 / fig.get_figheight(), va="top", **kwargs)
    return 0.1 + 0.2 * (text.count("\n") + 1)


def _margins(fig, shape: tuple[int, int], left: float, right: float, bottom: float, top: float,
             gap_w: float, gap_h: float) -> None:
    """Place a grid of ``shape`` (rows, columns) panels by margins and gaps between panels in
    inches: what ``tight_layout`` finds, without its two passes over every tick label of
    a figure of many panels."""
    width, height = fig.get_figwidth(), fig.get_figheight()
    rows, cols = shape
    panel_w = (width - left - right - gap_w * (cols - 1)) / cols
    panel_h = (height - bottom - top - gap_h * (rows - 1)) / rows
    fig.subplots_adjust(left=left / width, right=1.0 - right / width, bottom=bottom / height,
                        top=1.0 - top / height, wspace=gap_w / panel_w, hspace=gap_h / panel_h)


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
    # the title, then the legend above the panels, inside the figure
    title_in = _top_title(fig, title) + 0.05
    legend_in = 0.1 + 0.22 * -(-len(legend) // 8)
    fig.legend(list(legend.values()), list(legend), loc="upper center", ncol=min(len(legend), 8),
               bbox_to_anchor=(0.5, 1.0 - title_in / fig.get_figheight()))
    # between panels: tick labels and a label (across), a label and a title (down)
    _margins(fig, axes.shape, 0.95, 0.15, 0.5, title_in + legend_in + 0.25, 0.95, 0.85)
    return _png(fig)


def curve_fit(x: np.ndarray, f: np.ndarray, fitted, title: str, x_unit: str = "mm", f_unit: str = "N",
              branches: dict[str, np.ndarray] | None = None, label: str = "measured points") -> bytes:
    """Measured points beside a fitted curve: the points (x, f in the file's units, named
    ``label``) and the fitted law's force above, the force error (fit minus data) below;
    ``branches`` (name -> (n, 2) points) are drawn too (a loop's two branches beside their
    mean)."""
    plt = _pyplot()
    fig, (top, low) = plt.subplots(2, 1, figsize=(7.5, 6.5), sharex=True, gridspec_kw={"height_ratios": [3, 1.3]})
    x, f = np.asarray(x, float), np.asarray(f, float)
    grid = np.linspace(x.min() - 0.1 * np.ptp(x), x.max() + 0.1 * np.ptp(x), 600)
    for (name, pts), colour in zip((branches or {}).items(), ("#1f77b4", "#ff7f0e")):
        top.plot(pts[:, 0], pts[:, 1], "-", color=colour, lw=0.9, alpha=0.8, label=name)
    top.plot(x, f, ".", color="0.45", ms=4, label=label)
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


# -- modes ------------------------------------------------------------------------------------

MODE_COORDINATES = ("x", "y", "z", "rx", "ry", "rz")  #: the KED rows (the CG coordinates, PCS)


def ked_heatmaps(points: Sequence[str], ked: np.ndarray, frequencies: np.ndarray, title: str) -> bytes:
    """One KED heat map per operating point (rows x y z rx ry rz, columns the modes with
    their frequencies), the value printed in each cell.  ked: (npoints, 6, 6) %;
    frequencies: (npoints, 6) Hz."""
    plt = _pyplot()
    n = max(len(points), 1)
    ncol = min(n, 4)
    nrow = -(-n // ncol)
    wrapped = textwrap.fill(title + " (columns: mode, frequency Hz; entries of 5 % and more printed)", 100)
    lines = wrapped.count("\n") + 1
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.4 * ncol, 3.0 * nrow + 0.2 + 0.2 * lines), squeeze=False)
    title_in = _top_title(fig, wrapped)
    # between panels: the rows' labels (across), two lines of tick labels and a title (down)
    _margins(fig, axes.shape, 0.45, 0.1, 0.55, title_in + 0.4, 0.45, 0.85)
    image = None
    for k, ax in enumerate(axes.flat):
        if k >= len(points):
            ax.axis("off")
            continue
        image = ax.imshow(np.asarray(ked[k]), cmap="viridis", vmin=0.0, vmax=100.0)
        for i in range(6):
            for j in range(6):
                v = float(ked[k][i, j])
                if v >= 5.0:  # the entries that matter, printed (fewer texts: faster drawing)
                    ax.text(j, i, f"{v:.0f}", ha="center", va="center", fontsize=7,
                            color="black" if v > 60 else "white")
        ax.set_xticks(range(6), [f"{j + 1}\n{f:.2f}" for j, f in enumerate(frequencies[k])], fontsize=7)
        ax.set_yticks(range(6), MODE_COORDINATES)
        ax.grid(False)
        ax.set_title(points[k], fontsize=9)
    if image is not None:
        fig.colorbar(image, ax=axes.ravel().tolist(), shrink=0.6, label="kinetic energy (%)")
    return _png(fig)


def frequency_shifts(points: Sequence[str], frequencies: np.ndarray, title: str) -> bytes:
    """How the six frequencies move from the static point (first) to each load case: above
    the frequencies (Hz) with each mode's static value as a dotted line, below their change
    from the static point (%); frequencies (npoints, 6), the dead weight first.  The points
    are not a sequence: markers only, offset a little per mode."""
    plt = _pyplot()
    f = np.asarray(frequencies, float).reshape(len(points), 6)
    fig, (top, low) = plt.subplots(2, 1, figsize=(max(7.0, 0.8 * len(points) + 3), 7.0), sharex=True)
    x = np.arange(len(points))
    for j in range(6):
        dx = (j - 2.5) * 0.06
        line = top.plot(x + dx, f[:, j], "o", ms=5, label=f"mode {j + 1}")[0]
        top.axhline(f[0, j], color=line.get_color(), lw=0.7, ls=":")
        low.plot(x + dx, 100.0 * (f[:, j] / f[0, j] - 1.0), "o", ms=5, color=line.get_color())
    top.set_ylabel("frequency (Hz)")
    top.legend(fontsize=8, ncol=3, loc="best")
    low.axhline(0.0, color="black", lw=0.6)
    low.set_ylabel("change from the static point (%)")
    low.set_xticks(x, points, rotation=35, ha="right")
    fig.suptitle(textwrap.fill(title, 100))
    fig.tight_layout()
    return _png(fig)


def outline_half_extents(points: np.ndarray) -> np.ndarray:
    """Half-extents (3,) of the schematic powertrain box about the CG: 0.4 of the farthest
    mount point along each axis (at least 0.05 m), as the MJCF's look-only box."""
    p = np.asarray(points, float).reshape(-1, 3)
    return np.maximum(0.4 * np.max(np.abs(p), axis=0), 0.05) if p.size else np.full(3, 0.05)


def _equal_3d(ax, pts: np.ndarray) -> None:
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    c, r = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) or 0.1
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))


def point_displacements(points: np.ndarray, shape: np.ndarray) -> np.ndarray:
    """Small displacements (k, 3) of points (k, 3) of the powertrain (PCS, m from the CG)
    for a mode shape (6,) at the CG (translation m, rotation rad): t + r x p."""
    shape = np.asarray(shape, float)
    return shape[:3] + np.cross(shape[3:], np.asarray(points, float))


def rigid_motion(points: np.ndarray, shape: np.ndarray) -> np.ndarray:
    """Points (k, 3) (PCS, m, from the CG) moved rigidly by shape (6,): translation m, then
    the rotation vector (rad) as a finite rotation about the CG (Rodrigues)."""
    shape = np.asarray(shape, float)
    r = shape[3:]
    angle = float(np.linalg.norm(r))
    R = np.eye(3)
    if angle > 0:
        k = r / angle
        kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
        R = np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx
    return np.asarray(points, float) @ R.T + shape[:3]


def mode_shapes(labels: Sequence[str], mounts: np.ndarray, shapes: np.ndarray, frequencies: np.ndarray,
                title: str, *, names: Sequence[str] = (),
                struts: Sequence[tuple[str, np.ndarray, np.ndarray]] = ()) -> bytes:
    """The mode shapes of one or more operating points: a row of six 3-D panels per point,
    each the powertrain's schematic box, CG and mount points (labels, mounts (k, 3) PCS, m,
    from the CG) at rest (grey) and displaced by the mode (coloured), scaled so that the
    largest point displacement of each mode is drawn as 25 % of the layout's size (printed;
    the scaled shape is drawn as a rigid motion, ``rigid_motion``).
    shapes: (npoints, 6, 6) per point, per mode the shape at the CG (translation m, rotation
    rad, any scale); frequencies: (npoints, 6) Hz; labels: one per point.
    Each panel has its axes Xp Yp Zp labelled and a triad at the CG (red, green, blue);
    ``names`` (one per mount) are written at the mounts and ``struts`` ((name, P1, P2), PCS
    m) drawn from P1, moving with the powertrain, to P2 on the body (brown)."""
    plt = _pyplot()
    mounts = np.asarray(mounts, float).reshape(-1, 3)
    p1 = [np.asarray(a, float) for _, a, _ in struts]
    shapes = np.asarray(shapes, float).reshape(-1, 6, 6)
    half = outline_half_extents(mounts)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    rest = np.vstack([np.zeros((1, 3)), mounts, corners])
    size = float(np.max(np.linalg.norm(rest, axis=1))) or 0.3
    drawn = 0.25 * size
    fig = plt.figure(figsize=(17, 3.3 * len(shapes) + 0.6))
    for r, point in enumerate(labels):
        for j in range(6):
            ax = fig.add_subplot(len(shapes), 6, 6 * r + j + 1, projection="3d")
            d = point_displacements(rest, shapes[r, j])
            scale = drawn / max(float(np.max(np.linalg.norm(d, axis=1))), 1e-300)
            moved = rigid_motion(rest, scale * shapes[r, j])  # drawn as a rigid motion: the box stays a box
            for base, col, lw in ((rest, "0.7", 0.7), (moved, "#1f77b4", 1.2)):
                box = base[1 + len(mounts):]
                for a in range(8):
                    for b in range(a + 1, 8):
                        if np.sum(corners[a] != corners[b]) == 1:
                            ax.plot(*np.array([box[a], box[b]]).T, color=col, lw=lw)
            ax.scatter(*rest[:1 + len(mounts)].T, color="0.6", s=10)
            ax.scatter(*moved[:1].T, color="black", s=25)
            ax.scatter(*moved[1:1 + len(mounts)].T, color="#d62728", s=14)
            for k, name in enumerate(names):
                ax.text(*moved[1 + k], name, fontsize=6)
            for (_, _, m2), m1 in zip(struts, p1):
                ends = np.array([rigid_motion(m1[None], scale * shapes[r, j])[0], np.asarray(m2, float)])
                ax.plot(*ends.T, color="#8c564b", lw=2.5)
            for k, col in enumerate(AXIS_COLOURS):  # the triad at the CG
                tip = np.eye(3)[k] * 0.3 * size
                ax.plot(*np.array([np.zeros(3), tip]).T, color=col, lw=1.5)
                ax.text(*(1.1 * tip), ("Xp", "Yp", "Zp")[k], color=col, fontsize=7)
            _equal_3d(ax, np.vstack([rest, moved] + [np.array([b]) for _, _, b in struts]))
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_zticks([])
            ax.set_xlabel("Xp", fontsize=7, labelpad=-12)
            ax.set_ylabel("Yp", fontsize=7, labelpad=-12)
            ax.set_zlabel("Zp", fontsize=7, labelpad=-12)
            ax.set_title(f"{point}: mode {j + 1}, {frequencies[r][j]:.3f} Hz", fontsize=8)
    fig.suptitle(textwrap.fill(f"{title}. Grey: at rest; blue box, black CG, red mounts: displaced by the mode, "
                               f"scaled so that each mode's largest point displacement is drawn as about "
                               f"{drawn * 1e3:.0f} mm (axes Xp, Yp, Zp: red, green, blue; box schematic; struts brown)", 150),
                 fontsize=10)
    fig.tight_layout()
    return _png(fig)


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


def transmissibility(frequencies: np.ndarray, ratios: np.ndarray, names: Sequence[str], modes_hz: Sequence[float],
                     unit: str, title: str, *, speeds_rpm: np.ndarray | None = None,
                     order: float | None = None, per_unit: bool = True) -> bytes:
    """Log-log transmissibility: per mount (one line each) the amplitude of the transmitted
    force along Xp, Yp, Zp (three panels) and of the whole vector, per unit excitation
    amplitude, against frequency; the mode frequencies as dotted vertical lines.
    frequencies (nf,) Hz (zero ones are left out); ratios (nf, nmounts, 3) in ``unit``.
    With ``speeds_rpm`` (nf,) and ``order`` (an order track): against engine speed (rpm,
    linear axis), the modes at 60 f / order rpm; ``per_unit`` False: ``ratios`` are the
    forces themselves (``unit`` N), not per unit excitation.  Each mount has its own line
    style and markers, so that curves that coincide (the two mounts of a massless strut)
    both show."""
    plt = _pyplot()
    f = np.asarray(frequencies, float)
    T = np.asarray(ratios, float)
    rpm = speeds_rpm is not None and order is not None
    x = np.asarray(speeds_rpm, float) if rpm else f
    keep = f > 0
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), sharex=True)
    panels = [("Fx", T[..., 0]), ("Fy", T[..., 1]), ("Fz", T[..., 2]), ("|F|", np.linalg.norm(T, axis=-1))]
    from matplotlib.ticker import FuncFormatter, NullFormatter, NullLocator

    styles = ("-", "--", "-.", (0, (1, 1)))
    markers = ("o", "s", "^", "D", "v", "P")
    every = max(1, int(keep.sum()) // 12)
    lo, hi = (float(x[keep].min()), float(x[keep].max())) if keep.any() else (0.0, 1.0)
    for ax, (label, v) in zip(axes.flat, panels):
        for c, name in enumerate(names):
            y = v[keep, c]
            ok = np.isfinite(y) & (y > 0)
            ax.plot(x[keep][ok], y[ok], lw=1.3, ls=styles[c % len(styles)], label=name,
                    marker=markers[c % len(markers)], ms=4, mfc="none",
                    markevery=(c * every // max(len(names), 1), every))
        ax.set_yscale("log")
        if not rpm:
            ax.set_xscale("log")
        for k, fm in enumerate(m for m in modes_hz if m > 0):
            xm = 60.0 * fm / order if rpm and order else fm
            if not rpm or lo <= xm <= hi:
                ax.axvline(xm, color="0.5", lw=0.7, ls=":", label=("modes (rpm = 60 f / order)" if rpm else "modes")
                           if k == 0 else None)
        ax.set_ylabel(f"{label} / excitation ({unit})" if per_unit else f"{label} ({unit})")
        ax.grid(True, which="major", alpha=0.3)
        if not rpm:
            ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))
            ax.xaxis.set_minor_formatter(NullFormatter())
        ax.yaxis.set_minor_locator(NullLocator())  # minor log ticks cost seconds in the layout, and add little
    for ax in axes[1]:
        ax.set_xlabel(f"engine speed (rpm), order {order:g}" if rpm and order else "frequency (Hz)")
    axes[0, 0].legend(fontsize=7, loc="best")
    title_in = _top_title(fig, textwrap.fill(title, 110), fontsize=10)
    _margins(fig, axes.shape, 0.85, 0.15, 0.55, title_in + 0.15, 0.85, 0.3)
    return _png(fig)


# -- frequency-dependent mounts ---------------------------------------------------------------

@dataclass(frozen=True)
class StiffnessSeries:
    """One curve (or set of points) of a dynamic stiffness panel.

    Attributes:
        label: the legend's text.
        style: 'line', 'dashed', 'points' (circles) or 'mujoco' (crosses).
        frequency_Hz: (n,) Hz.   storage: (n,) K' in the panel's unit.   loss_deg: (n,) deg.
    """

    label: str
    style: str
    frequency_Hz: np.ndarray
    storage: np.ndarray
    loss_deg: np.ndarray


@dataclass(frozen=True)
class StiffnessPanel:
    """One mount direction of ``dynamic_stiffness``.

    Attributes:
        title: the column's title.   unit: K's unit ('N/mm', 'N m/deg').
        series: the curves and points.
        marks: (Hz, label, line style) vertical lines.
        error: (frequencies Hz, error %) of a fit, or None.
    """

    title: str
    unit: str
    series: tuple[StiffnessSeries, ...]
    marks: tuple[tuple[float, str, str], ...] = ()
    error: tuple[np.ndarray, np.ndarray] | None = None


def dynamic_stiffness(panels: Sequence[StiffnessPanel], title: str) -> bytes:
    """Per panel (a column) the storage stiffness and the loss angle against log f, and a third
    row with the fit's error (%) where some panel has one."""
    plt = _pyplot()
    from matplotlib.ticker import FuncFormatter, NullFormatter

    n = max(len(panels), 1)
    rows = 3 if any(p.error is not None for p in panels) else 2
    fig, axes = plt.subplots(rows, n, figsize=(5.5 * n, 2.8 * rows + 0.6), squeeze=False, sharex="col")
    styles = {"line": {"ls": "-", "lw": 1.5}, "dashed": {"ls": "--", "lw": 1.3},
              "points": {"ls": "none", "marker": "o", "ms": 5, "mfc": "none"},
              "mujoco": {"ls": "none", "marker": "x", "ms": 8, "mew": 2}}
    for col, p in enumerate(panels):
        for row, key in enumerate(("storage", "loss_deg")):
            ax = axes[row, col]
            for s in p.series:
                ax.plot(s.frequency_Hz, getattr(s, key), label=s.label, **styles[s.style])
            for f, label, ls in p.marks:
                ax.axvline(f, color="0.4", lw=0.8, ls=ls, label=f"{label} {f:.3g} Hz" if row == 0 else None)
            ax.set_ylabel(f"K' ({p.unit})" if key == "storage" else "loss angle (deg)")
        axes[0, col].set_title(textwrap.fill(p.title, 60))
        axes[0, col].legend(fontsize=7, loc="best")
        if rows == 3:
            ax = axes[2, col]
            if p.error is not None:
                ax.plot(p.error[0], p.error[1], color="#d62728", lw=1.3)
                ax.set_ylabel("|K* fit - K* table| / |K* table| (%)")
            else:
                ax.set_axis_off()
        for ax in axes[:, col]:
            ax.set_xscale("log")
            ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))
            ax.xaxis.set_minor_formatter(NullFormatter())
        axes[rows - 1, col].set_xlabel("frequency (Hz)")
        axes[1, col].set_xlabel("frequency (Hz)")
    fig.suptitle(textwrap.fill(title, 110), fontsize=10)
    fig.tight_layout()
    return _png(fig)


def response_pair(frequencies: np.ndarray, a: np.ndarray, b: np.ndarray, names: Sequence[str],
                  labels: tuple[str, str], marks: Sequence[tuple[float, str]], ylabel: str, title: str) -> bytes:
    """Log-log, one panel per mount: two responses ``a`` and ``b`` (nf, nmounts) against
    frequency (Hz; zero ones left out), solid and dashed, with vertical ``marks`` (Hz, label)."""
    plt = _pyplot()
    from matplotlib.ticker import FuncFormatter, NullFormatter, NullLocator

    f = np.asarray(frequencies, float)
    keep = f > 0
    n = max(len(names), 1)
    cols = 2 if n > 1 else 1
    nrows = (n + cols - 1) // cols
    fig, axes = plt.subplots(nrows, cols, figsize=(5.5 * cols, 3.3 * nrows), squeeze=False, sharex=True)
    for c, name in enumerate(names):
        ax = axes.flat[c]
        ax.plot(f[keep], np.asarray(a)[keep, c], "-", lw=1.5, label=labels[0])
        ax.plot(f[keep], np.asarray(b)[keep, c], "--", lw=1.3, label=labels[1])
        for fm, label in marks:
            ax.axvline(fm, color="0.5", lw=0.7, ls=":", label=f"{label} {fm:.3g} Hz")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(name)
        ax.set_ylabel(ylabel)
        ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.yaxis.set_minor_locator(NullLocator())
    for ax in list(axes.flat)[n:]:
        ax.set_axis_off()
    for ax in axes[-1]:
        ax.set_xlabel("frequency (Hz)")
    axes.flat[0].legend(fontsize=7, loc="best")
    fig.suptitle(textwrap.fill(title, 110), fontsize=10)
    fig.tight_layout()
    return _png(fig)


# -- the layout in three views and an isometric one ------------------------------------------

#: the four views of ``layout_views``: title and the projection (2, 3) onto the drawing plane
#: (rows: the drawing's horizontal and vertical axis in PCS); the isometric one looks from
#: front-left-top (azimuth -60 deg, elevation 30 deg, as matplotlib's default 3-D view)
_AZ, _EL = np.radians(-60.0), np.radians(30.0)
LAYOUT_VIEWS: tuple[tuple[str, np.ndarray, tuple[str, str]], ...] = (
    ("top view (Xp-Yp)", np.array([[1.0, 0, 0], [0, 1.0, 0]]), ("Xp (mm)", "Yp (mm)")),
    ("side view (Xp-Zp)", np.array([[1.0, 0, 0], [0, 0, 1.0]]), ("Xp (mm)", "Zp (mm)")),
    ("front view (Yp-Zp)", np.array([[0, 1.0, 0], [0, 0, 1.0]]), ("Yp (mm)", "Zp (mm)")),
    ("isometric view", np.array([[-np.sin(_AZ), np.cos(_AZ), 0.0],
                                 [-np.cos(_AZ) * np.sin(_EL), -np.sin(_AZ) * np.sin(_EL), np.cos(_EL)]]),
     ("mm (projected)", "mm (projected)")),
)
AXIS_COLOURS = ("#d62728", "#2ca02c", "#1f77b4")  #: x y z (and a mount's u v w): red, green, blue
LAYOUT_DRAWN_FRACTION = 0.10  #: ``layout_scale``: the largest displacement is drawn as this fraction of the layout


def layout_size(conns: Sequence[Connection], struts: Sequence[tuple[str, np.ndarray, np.ndarray]]) -> float:
    """The layout's size, m: the largest distance of a mount point or strut end from the CG
    (0.3 m when there is none)."""
    pts = np.vstack([np.zeros((1, 3)), np.array([c.position for c in conns], float).reshape(-1, 3)]
                    + [np.array([p1, p2], float) for _, p1, p2 in struts])
    return float(np.max(np.linalg.norm(pts, axis=1))) or 0.3


def _moved(points: np.ndarray, pose: np.ndarray | None, origin: np.ndarray, scale: float) -> np.ndarray:
    """Points (k, 3) moved rigidly by ``scale`` x ``pose`` (6,: m, rad) about ``origin``."""
    if pose is None:
        return np.asarray(points, float)
    return rigid_motion(np.asarray(points, float) - origin, scale * np.asarray(pose, float)) + origin


def layout_displacements(conns: Sequence[Connection], struts: Sequence[tuple[str, np.ndarray, np.ndarray]],
                         poses: np.ndarray) -> float:
    """The largest displacement, m, of a drawn point (box corner, CG, mount point, strut end)
    under ``poses`` (nbodies, 6: each body's translation m and rotation rad from the static
    equilibrium; row 0 the powertrain about the CG, row j + 1 strut j about its centre)."""
    poses = np.asarray(poses, float).reshape(-1, 6)
    half = outline_half_extents(np.array([c.position for c in conns if c.body_a == 0], float))
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    pts = [np.vstack([corners, np.zeros((1, 3)), [c.position for c in conns if c.body_a == 0]])]
    out = [np.linalg.norm(_moved(pts[0], poses[0], np.zeros(3), 1.0) - pts[0], axis=1)]
    for j, (_, p1, p2) in enumerate(struts):
        if j + 1 < len(poses):
            ends = np.array([p1, p2], float)
            out.append(np.linalg.norm(_moved(ends, poses[j + 1], 0.5 * (ends[0] + ends[1]), 1.0) - ends, axis=1))
    return float(max(np.max(o) for o in out))


def layout_scale(conns: Sequence[Connection], struts: Sequence[tuple[str, np.ndarray, np.ndarray]],
                 poses: np.ndarray) -> float:
    """The factor by which ``layout_views`` draws a displaced layout: the largest point
    displacement (``layout_displacements``) drawn as ``LAYOUT_DRAWN_FRACTION`` of the
    layout's size (1 when nothing moves more than a nanometre)."""
    d = layout_displacements(conns, struts, poses)
    return LAYOUT_DRAWN_FRACTION * layout_size(conns, struts) / d if d > 1e-9 else 1.0


def layout_views(conns: Sequence[Connection], struts: Sequence[tuple[str, np.ndarray, np.ndarray]],
                 tra: np.ndarray | None, etra: np.ndarray | None, title: str, *, axes_note: str = "",
                 case: str | None = None, poses: np.ndarray | None = None, scale: float = 1.0,
                 fmt: str = "png") -> bytes:
    """The layout in PCS (origin at the CG), drawn in mm in a top, a side, a front and an
    isometric view, with a table of the mount points: the powertrain frame Xp Yp Zp at the CG
    (red, green, blue) and a schematic box (``outline_half_extents``), the CG, every mount
    point named with its local frame u v w (red, green, blue), every strut P1-P2 with its body
    (its centre), the torque roll axis (TRA, solid purple) and the elastic one (eTRA, dashed
    orange) through the CG.

    Args:
        conns: the connections (``pms_analytic.model.model.connections``), positions PCS m.
        struts: (name, P1, P2) per strut, PCS m.
        tra, etra: unit directions (PCS) or None (not drawn; ``axes_note`` says why, in the
            title).
        title: the figure's title.
        case, poses, scale: a load case drawn displaced over the layout at rest (grey):
            ``poses`` (nbodies, 6) each body's translation m and rotation rad from the static
            equilibrium (row 0 the powertrain about the CG, row j + 1 strut j about its
            centre), drawn ``scale`` times enlarged as a rigid motion (the scale printed in
            the title; ``layout_scale`` gives the usual one).
        fmt: 'png' or 'svg'.
    Returns:
        The image file's bytes.
    """
    plt = _pyplot()
    plt.rcParams["svg.fonttype"] = "none"  # an SVG keeps its text as text (searchable, editable)
    plt.rcParams["svg.hashsalt"] = "pms-layout"  # the same layout gives the same file
    cs = list(conns)
    size = layout_size(cs, struts)
    half = outline_half_extents(np.array([c.position for c in cs if c.body_a == 0], float))
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    edges = [(a, b) for a in range(8) for b in range(a + 1, 8) if np.sum(corners[a] != corners[b]) == 1]
    displaced = poses is not None
    P = np.zeros((1, 6)) if poses is None else np.asarray(poses, float).reshape(-1, 6)

    def strut_pose(j: int) -> np.ndarray | None:
        return P[j + 1] if displaced and j + 1 < len(P) else None

    def body_points(k: int, pts: np.ndarray) -> np.ndarray:  # points on moving body k, displaced
        if not displaced or k >= len(P):
            return pts
        if k == 0:
            return _moved(pts, P[0], np.zeros(3), scale)
        _, p1, p2 = struts[k - 1]
        return _moved(pts, P[k], 0.5 * (np.asarray(p1, float) + np.asarray(p2, float)), scale)

    fig = plt.figure(figsize=(16.0, 11.0))
    grid = fig.add_gridspec(2, 3, width_ratios=(1.0, 1.0, 0.62))
    slots = [grid[0, 0], grid[0, 1], grid[1, 0], grid[1, 1]]
    ext = 1.15 * size
    frame_len, axis_len = 0.30 * size, 0.13 * size
    for (name, proj, (xl, yl)), slot in zip(LAYOUT_VIEWS, slots):
        ax = fig.add_subplot(slot)

        def pr(p: np.ndarray, proj: np.ndarray = proj) -> np.ndarray:
            return (np.asarray(p, float).reshape(-1, 3) @ proj.T) / MM  # (k, 2) in mm

        rest_colour = "0.72" if displaced else "0.35"
        for a, b in edges:
            ax.plot(*pr(corners[[a, b]]).T, color=rest_colour, lw=0.9, zorder=1)
        arrows: list[tuple[np.ndarray, np.ndarray, str, float]] = []  # (from, to, colour, width), drawn at once
        for k, (lab, col) in enumerate(zip(("Xp", "Yp", "Zp"), AXIS_COLOURS)):
            tip = pr(np.eye(3)[k] * frame_len)[0]
            if np.hypot(*tip) > 0.2 * frame_len / MM:  # an axis seen end-on is not drawn
                arrows.append((np.zeros(2), tip, col, 0.006))
                ax.text(*(1.12 * tip), lab, color=col, fontsize=10, fontweight="bold", ha="center", va="center")
        for v, lab, col, ls in ((tra, "TRA", "#9467bd", "-"), (etra, "eTRA", "#ff7f0e", "--")):
            if v is not None:
                d = np.asarray(v, float) / np.linalg.norm(v) * 0.95 * size
                ax.plot(*pr(np.array([-d, d])).T, color=col, lw=1.8, ls=ls, label=lab, zorder=2)
        ax.plot(0, 0, "o", color="black", ms=8, mfc="white" if displaced else "black", label="CG", zorder=5)
        for j, (sname, p1, p2) in enumerate(struts):
            ends = np.array([p1, p2], float)
            ax.plot(*pr(ends).T, color="#c49c94" if displaced else "#8c564b", lw=5.0, solid_capstyle="round",
                    label="strut (P1-P2)" if j == 0 else None, zorder=3)
            ax.plot(*pr(ends.mean(axis=0)).T, "D", color="#8c564b", ms=6, mfc="white",
                    label="strut body (centre)" if j == 0 else None, zorder=4)
            ax.annotate(sname, pr(ends.mean(axis=0))[0], xytext=(0, -12), textcoords="offset points",
                        fontsize=8, color="#8c564b", ha="center")
        for c in cs:
            p = np.asarray(c.position, float)
            q = pr(p)[0]
            ax.plot(*q, "s", color="black", ms=6, zorder=6)
            for k, col in enumerate(AXIS_COLOURS):
                tip = pr(p + np.asarray(c.mount.orientation, float)[k] * axis_len)[0]
                if np.hypot(*(tip - q)) > 0.15 * axis_len / MM:
                    arrows.append((q, tip, col, 0.004))
                    if name.startswith("iso"):
                        ax.text(*(q + 1.3 * (tip - q)), "uvw"[k], color=col, fontsize=7.5, ha="center", va="center")
            ax.annotate(c.name, q, xytext=(6, 6), textcoords="offset points", fontsize=9, zorder=7)
        if displaced:
            moved = body_points(0, corners)
            for a, b in edges:
                ax.plot(*pr(moved[[a, b]]).T, color="#1f77b4", lw=1.4, zorder=8,
                        label=f"displaced x {scale:.3g}" if (a, b) == edges[0] else None)
            ax.plot(*pr(body_points(0, np.zeros((1, 3)))).T, "o", color="black", ms=7, zorder=9)
            for c in cs:
                ax.plot(*pr(body_points(c.body_a, np.asarray(c.position, float)[None])).T, "s", color="#1f77b4",
                        ms=5, zorder=9)
            for j, (_, p1, p2) in enumerate(struts):
                ends = body_points(j + 1, np.array([p1, p2], float)) if strut_pose(j) is not None else \
                    np.array([p1, p2], float)
                ax.plot(*pr(ends).T, color="#1f77b4", lw=2.5, zorder=8)
        if arrows:
            a0 = np.array([a[0] for a in arrows])
            dv = np.array([a[1] for a in arrows]) - a0
            ax.quiver(a0[:, 0], a0[:, 1], dv[:, 0], dv[:, 1], color=[a[2] for a in arrows], angles="xy",
                      scale_units="xy", scale=1.0, width=0.005, headwidth=4.0, headlength=5.0, zorder=7)
        ax.set_xlim(-ext / MM, ext / MM)
        ax.set_ylim(-ext / MM, ext / MM)
        ax.set_aspect("equal")
        ax.set_title(name, fontsize=11)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        if name.startswith("iso"):
            ax.set_xticks([])
            ax.set_yticks([])
            ax.grid(False)
            handles = ax.get_legend_handles_labels()
    tab = fig.add_subplot(grid[:, 2])
    tab.axis("off")
    rows = [[c.name, *(f"{v / MM:.1f}" for v in np.asarray(c.position, float))] for c in cs]
    rows += [[f"{sname} length", f"{np.linalg.norm(np.asarray(p2) - np.asarray(p1)) / MM:.1f}", "", ""]
             for sname, p1, p2 in struts]
    t = tab.table(cellText=rows or [["-", "", "", ""]], colLabels=["mount point", "xp (mm)", "yp (mm)", "zp (mm)"],
                  loc="upper center", cellLoc="right", colLoc="center")
    t.auto_set_font_size(False)
    t.set_fontsize(8.5)
    t.scale(1.0, 1.5)
    tab.set_title("Mount points from the CG, PCS (mm)", fontsize=10)
    tab.legend(*handles, loc="lower center", fontsize=9, title="legend")
    words = [title]
    if axes_note:
        words.append(axes_note)
    if displaced:
        words.append(f"load case {case}: the displaced powertrain (blue, displacements drawn {scale:.3g} times "
                     f"enlarged) over the static equilibrium (grey)")
    words.append("mount axes u v w and PCS axes Xp Yp Zp: red, green, blue")
    fig.suptitle(textwrap.fill("; ".join(words), 150), fontsize=12)
    fig.subplots_adjust(left=0.05, right=0.99, bottom=0.05, top=0.91, wspace=0.18, hspace=0.2)  # no tight_layout: a draw less
    buf = io.BytesIO()
    meta = {"Software": None} if fmt == "png" else {"Date": None, "Creator": None}
    fig.savefig(buf, format=fmt, dpi=110, metadata=meta)
    plt.close(fig)
    return buf.getvalue()
