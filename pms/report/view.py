"""The whole analysis of a model on one self-contained HTML page (``pms view``): plotly,
with its JavaScript embedded, so the file works offline and with no server.

Sections: the 3-D layout (one trace per mount, its local frame, the struts, TRA and eTRA);
every load case's displaced shape (a menu for the case, a slider for the scale); every mode
at the dead weight animated (one group of frames per mode, a slider to pick the mode); the
mount curves with the static and every case's operating point; the frequency response (the
force each mount transmits per unit harmonic force along Zp and, with a crank axis, per unit
moment about it); and the tables (preloads, load cases, modes with KED, requirements).

The page ends with a small script that lists, in ``<pre id="pms-check">``, what the browser
drew (per figure its traces and frames) and any JavaScript error the page met: what the
browser test reads.
"""

from __future__ import annotations

import html
import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pms import plots
from pms.report.layout import roll_axes, strut_lines
from pms_analytic.linear.modes import COORDINATES, Modes, operating_modes
from pms_analytic.model.model import Connection, connections
from pms_analytic.model.output import PRELOAD_COLUMNS, preload_rows
from pms_analytic.model.units import DEG, MM
from pms_analytic.statics.analysis import STATIC, SolvedSystem

SCALES = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0)  #: the load cases' scale slider: x the true displacement
PHASES = 16  #: frames per mode (one period)
MODE_FRACTION = 0.10  #: a mode's largest point displacement is drawn as this fraction of the layout's size
FRF_HZ = np.geomspace(1.0, 100.0, 200)  #: the frequency response's band, Hz
AXIS = ("#d62728", "#2ca02c", "#1f77b4")


@dataclass(frozen=True)
class ViewPage:
    """The page and what it holds (for the command's summary line and the tests).

    Attributes:
        html: the self-contained HTML text.
        mounts: the mount names (one layout trace each).
        cases: the load cases drawn displaced (the converged ones).
        modes: the number of modes animated (0 without powertrain.inertia).
        frames_per_mode: the animation frames of each mode.
    """

    html: str
    mounts: tuple[str, ...]
    cases: tuple[str, ...]
    modes: int
    frames_per_mode: int


def _lines(segments: Sequence[np.ndarray]) -> tuple[list, list, list]:
    """x, y, z lists (mm) of line segments (each (k, 3) m), None between them."""
    xs: list = []
    ys: list = []
    zs: list = []
    for s in segments:
        p = np.asarray(s, float) / MM
        xs += [*p[:, 0].tolist(), None]
        ys += [*p[:, 1].tolist(), None]
        zs += [*p[:, 2].tolist(), None]
    return xs, ys, zs


def _box(conns: Sequence[Connection]) -> tuple[np.ndarray, list[tuple[int, int]]]:
    half = plots.outline_half_extents(np.array([c.position for c in conns if c.body_a == 0], float))
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    edges = [(a, b) for a in range(8) for b in range(a + 1, 8) if np.sum(corners[a] != corners[b]) == 1]
    return corners, edges


def _scene(size_m: float) -> dict[str, Any]:
    r = 1.2 * size_m / MM
    ax = {"range": [-r, r], "zeroline": False}
    return {"xaxis": {**ax, "title": "Xp (mm)"}, "yaxis": {**ax, "title": "Yp (mm)"},
            "zaxis": {**ax, "title": "Zp (mm)"}, "aspectmode": "cube",
            "camera": {"eye": {"x": -1.5, "y": -1.3, "z": 0.9}}}


def _moved_geometry(conns, struts, corners, edges, poses: np.ndarray | None, scale: float,
                    strut_rigid: bool) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """The displaced drawing: box edges, mount points, strut segments (m) for ``poses``
    (nbodies, 6) x ``scale`` (None: at rest).  ``strut_rigid``: each strut moves with its
    own pose row; else from the powertrain's moved P1 to its fixed P2."""
    def move(points, k, origin):
        if poses is None or k >= len(poses):
            return np.asarray(points, float)
        return plots.rigid_motion(np.asarray(points, float) - origin, scale * poses[k]) + origin

    box = move(corners, 0, np.zeros(3))
    segs = [box[[a, b]] for a, b in edges]
    pts = np.array([move(np.asarray(c.position, float)[None], c.body_a if strut_rigid or c.body_a == 0 else 99,
                         _origin(c.body_a, struts))[0] for c in conns]).reshape(-1, 3)
    for j, (_, p1, p2) in enumerate(struts):
        ends = np.array([p1, p2], float)
        if strut_rigid:
            segs.append(move(ends, j + 1, ends.mean(axis=0)))
        else:
            segs.append(np.array([move(ends[:1], 0, np.zeros(3))[0], ends[1]]))
    return segs, pts, move(np.zeros((1, 3)), 0, np.zeros(3))[0]


def _origin(body: int, struts) -> np.ndarray:
    if body == 0 or body > len(struts):
        return np.zeros(3)
    _, p1, p2 = struts[body - 1]
    return 0.5 * (np.asarray(p1, float) + np.asarray(p2, float))


def _layout_traces(go, conns, struts, tra, etra, size: float, grey: bool = False) -> list:
    """The layout at rest: box, PCS axes, CG, one trace per mount (meta 'mount'), the mount
    frames, every strut, TRA and eTRA."""
    corners, edges = _box(conns)
    col = "#bbbbbb" if grey else "#555555"
    out = [go.Scatter3d(**dict(zip("xyz", _lines([corners[[a, b]] for a, b in edges]))), mode="lines",
                        line={"color": col, "width": 3}, name="powertrain box (schematic)", meta="box")]
    if grey:
        return out
    for k, lab in enumerate(("Xp", "Yp", "Zp")):
        e = np.eye(3)[k] * 0.35 * size
        out.append(go.Scatter3d(**dict(zip("xyz", _lines([np.array([np.zeros(3), e])]))), mode="lines+text",
                                text=["", lab, ""], line={"color": AXIS[k], "width": 6}, name=f"PCS {lab}",
                                meta="axis", textfont={"color": AXIS[k], "size": 14}))
    out.append(go.Scatter3d(x=[0.0], y=[0.0], z=[0.0], mode="markers+text", text=["CG"], name="CG", meta="cg",
                            marker={"size": 6, "color": "black"}))
    frame_len = 0.12 * size
    for c in conns:
        p = np.asarray(c.position, float)
        out.append(go.Scatter3d(x=[p[0] / MM], y=[p[1] / MM], z=[p[2] / MM], mode="markers+text", text=[c.name],
                                textposition="top center", name=c.name, meta="mount",
                                marker={"size": 5, "symbol": "square", "color": "black"},
                                hovertext=f"{c.name}: {p[0] / MM:.1f}, {p[1] / MM:.1f}, {p[2] / MM:.1f} mm from the CG",
                                hoverinfo="text"))
    for k, lab in enumerate("uvw"):
        segs = [np.array([c.position, np.asarray(c.position) + np.asarray(c.mount.orientation)[k] * frame_len])
                for c in conns]
        out.append(go.Scatter3d(**dict(zip("xyz", _lines(segs))), mode="lines", line={"color": AXIS[k], "width": 4},
                                name=f"mount axes {lab}", meta="frame"))
    for name, p1, p2 in struts:
        out.append(go.Scatter3d(**dict(zip("xyz", _lines([np.array([p1, p2])]))), mode="lines",
                                line={"color": "#8c564b", "width": 10}, name=f"strut {name}", meta="strut"))
    for v, lab, colour, dash in ((tra, "TRA", "#9467bd", "solid"), (etra, "eTRA", "#ff7f0e", "dash")):
        if v is not None:
            d = np.asarray(v, float) / np.linalg.norm(v) * 0.95 * size
            out.append(go.Scatter3d(**dict(zip("xyz", _lines([np.array([-d, d])]))), mode="lines",
                                    line={"color": colour, "width": 5, "dash": dash}, name=lab, meta="axis"))
    return out


def _displaced_trace(go, segs, pts, cg, name: str, visible: bool = True):
    xs, ys, zs = _lines(segs)
    p = np.vstack([pts, cg[None]]) / MM
    return go.Scatter3d(x=xs + p[:, 0].tolist(), y=ys + p[:, 1].tolist(), z=zs + p[:, 2].tolist(),
                        mode="lines+markers", marker={"size": 3, "color": "#1f77b4"},
                        line={"color": "#1f77b4", "width": 4}, name=name, meta="displaced", visible=visible)


def layout_scene(go, system: SolvedSystem):
    """The 3-D layout (plotly figure)."""
    o = system.options
    conns = connections(system.model, o.strut, o.rotational or "all")
    struts = strut_lines(system.model, o.strut)
    tra, etra, note = roll_axes(system)
    size = plots.layout_size(conns, struts)
    fig = go.Figure(_layout_traces(go, conns, struts, tra, etra, size))
    fig.update_layout(scene=_scene(size), height=720, margin={"l": 0, "r": 0, "t": 40, "b": 0},
                      title=f"Layout in PCS (mm, origin at the CG){'; ' + note if note else ''}")
    return fig


def _at_rest(go, system: SolvedSystem):
    """What the animated figures draw the moving powertrain over: the connections, the strut
    lines, the powertrain's box (corners, edges), the drawing size and the grey layout traces."""
    o = system.options
    conns = connections(system.model, o.strut, o.rotational or "all")
    struts = strut_lines(system.model, o.strut)
    corners, edges = _box(conns)
    size = plots.layout_size(conns, struts)
    return conns, struts, corners, edges, size, _layout_traces(go, conns, struts, None, None, size, grey=True)


def cases_figure(go, system: SolvedSystem, cases: Sequence[str]):
    """Every load case's displaced shape over the layout at rest: a menu picks the case, a
    slider the scale (x the true displacement)."""
    o = system.options
    conns, struts, corners, edges, size, rest = _at_rest(go, system)
    segs0, pts0, cg0 = _moved_geometry(conns, struts, corners, edges, None, 1.0, True)
    rest.append(_displaced_trace(go, segs0, pts0, cg0, "at rest", True))
    rest[-1].update(marker={"color": "#aaaaaa"}, line={"color": "#aaaaaa"}, meta="rest")
    traces, geometry = [], {}
    poses = {c: system.solution(c).reshape(-1, 6) for c in cases}
    for k, c in enumerate(cases):
        for s in SCALES:
            geometry[(c, s)] = _moved_geometry(conns, struts, corners, edges, poses[c], s, o.strut == "generic")
        traces.append(_displaced_trace(go, *geometry[(c, SCALES[3])], f"displaced: {c}", k == 0))
    fig = go.Figure(rest + traces)
    first = len(rest)
    idx = list(range(first, first + len(cases)))
    buttons = [{"label": c, "method": "restyle",
                "args": [{"visible": [j == k for j in range(len(cases))]}, idx]} for k, c in enumerate(cases)]
    steps = []
    for s in SCALES:
        data = [_displaced_trace(go, *geometry[(c, s)], c) for c in cases]
        steps.append({"label": f"x{s:g}", "method": "restyle",
                      "args": [{"x": [d.x for d in data], "y": [d.y for d in data], "z": [d.z for d in data]}, idx]})
    fig.update_layout(scene=_scene(size), height=720, margin={"l": 0, "r": 0, "t": 60, "b": 0},
                      title="Load cases: the displaced powertrain (blue) over the static equilibrium (grey)",
                      updatemenus=[{"buttons": buttons, "direction": "down", "x": 0.0, "y": 1.0, "xanchor": "left",
                                    "showactive": True}],
                      sliders=[{"active": 3, "currentvalue": {"prefix": "displacements drawn "}, "steps": steps,
                                "pad": {"t": 10}}])
    return fig


def modes_figure(go, system: SolvedSystem, modes: Modes):
    """The six modes at the dead weight, animated: PHASES frames per mode (one period), a
    slider that plays the mode picked."""
    conns, struts, corners, edges, size, rest = _at_rest(go, system)
    shapes = np.array(modes.shapes, float)
    shapes[:, :3] *= MM  # largest component 1 in mm and deg: back to m and rad, the same shape
    shapes[:, 3:] *= DEG
    frames, steps = [], []
    for j in range(6):
        pose = np.zeros((1 + len(struts), 6))
        pose[0] = shapes[j]
        d = plots.layout_displacements(conns, struts, pose[:1])
        amp = MODE_FRACTION * size / d if d > 0 else 1.0
        names = []
        for k in range(PHASES):
            segs, pts, cg = _moved_geometry(conns, struts, corners, edges, pose[:1],
                                            amp * np.sin(2 * np.pi * k / PHASES), False)
            name = f"mode {j + 1} ({modes.frequencies_Hz[j]:.2f} Hz) phase {k}"
            frames.append(go.Frame(name=name, data=[_displaced_trace(go, segs, pts, cg, f"mode {j + 1}")],
                                   traces=[len(rest)]))
            names.append(name)
        steps.append({"label": f"{j + 1}: {modes.frequencies_Hz[j]:.2f} Hz", "method": "animate",
                      "args": [names, {"frame": {"duration": 60, "redraw": True}, "mode": "immediate",
                                       "transition": {"duration": 0}}]})
    segs, pts, cg = _moved_geometry(conns, struts, corners, edges, None, 1.0, False)
    fig = go.Figure(rest + [_displaced_trace(go, segs, pts, cg, "mode shape")], frames=frames)
    fig.update_layout(scene=_scene(size), height=720, margin={"l": 0, "r": 0, "t": 60, "b": 0},
                      title="Modes at the dead weight: pick a mode to play one period (largest displacement drawn "
                            f"as {100 * MODE_FRACTION:.0f} % of the layout)",
                      sliders=[{"active": 0, "currentvalue": {"prefix": "mode "}, "steps": steps, "pad": {"t": 10}}])
    return fig


def curves_figure(go, make_subplots, system: SolvedSystem, cases: Sequence[str]):
    """Every mount's curves (rows: mounts; columns u v w, then about u v w where any mount
    has rotational stiffness) with the static and each case's operating point."""
    o = system.options
    conns = connections(system.model, o.strut, o.rotational or "all")
    rot = any(not cv.is_zero for c in conns for cv in c.mount.rotational)
    ncol = 6 if rot else 3
    titles = [f"{c.name} {'uvw'[j % 3]}{' rot' if j >= 3 else ''}" for c in conns for j in range(ncol)]
    fig = make_subplots(rows=len(conns), cols=ncol, subplot_titles=titles, vertical_spacing=0.6 / max(len(conns), 1)
                        / 4 + 0.02)
    pts = {STATIC: system.static.mounts, **{c: system.case(c).mounts for c in cases}}
    symbols = ["square-open", "circle", "diamond", "triangle-up", "x", "cross", "star", "triangle-down"]
    for i, c in enumerate(conns):
        laws = (*c.mount.translational, *c.mount.rotational)
        for j in range(ncol):
            unit = DEG if j >= 3 else MM
            law = laws[j]
            ops = [(n, (m[i].rotation_deg[j - 3] if j >= 3 else m[i].deflection_mm[j])) for n, m in pts.items()]
            span = max([abs(v) for _, v in ops] + [2.0]) * 1.4
            x = np.linspace(-span, span, 161)
            fig.add_trace(go.Scatter(x=x.tolist(), y=[0.0 if law.is_zero else law.force(v * unit) for v in x],
                                     mode="lines", line={"color": "black"}, name="curve", showlegend=False),
                          row=i + 1, col=j + 1)
            for k, (n, v) in enumerate(ops):
                fig.add_trace(go.Scatter(x=[v], y=[0.0 if law.is_zero else law.force(v * unit)], mode="markers",
                                         marker={"symbol": symbols[k % len(symbols)], "size": 9},
                                         marker_color=plots_colour(k), name=n, legendgroup=n,
                                         showlegend=(i == 0 and j == 0)), row=i + 1, col=j + 1)
            fig.update_xaxes(title_text="deg" if j >= 3 else "mm", row=i + 1, col=j + 1)
            fig.update_yaxes(title_text="N m" if j >= 3 else "N", row=i + 1, col=j + 1)
    fig.update_layout(height=260 * len(conns) + 80, title="Mount curves with the static point and each case's "
                                                          "operating point (the total deflection)")
    return fig


def plots_colour(k: int) -> str:
    """The k-th colour of the operating points (the static point black)."""
    cycle = ("#000000", "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf")
    return cycle[k % len(cycle)]


def frf_figure(go, make_subplots, system: SolvedSystem):
    """|transmitted force| per mount per unit harmonic force along Zp at the CG (and per unit
    moment about the crank axis when the model gives one), about the dead weight, log-log,
    with the modes' frequencies marked."""
    from pms_analytic.linear.frf import linearise, solve

    lin = linearise(system)
    loads = [("unit force along Zp (N/N)", np.array([0, 0, 1.0, 0, 0, 0]))]
    crank = system.model.powertrain.crank_axis
    if crank is not None:
        e = np.asarray(crank, float) / np.linalg.norm(crank)
        loads.append(("unit moment about the crank axis (N per N m)", np.concatenate([np.zeros(3), e])))
    fig = make_subplots(rows=1, cols=len(loads), subplot_titles=[t for t, _ in loads])
    hz = operating_modes(system, [STATIC])[0].frequencies_Hz
    dashes = ("solid", "dash", "dot", "dashdot", "longdash", "longdashdot")
    for col, (_, load) in enumerate(loads):
        r = solve(lin, FRF_HZ, load)
        amp = np.linalg.norm(np.abs(r.transmitted[:, :, :3]), axis=-1)
        for c, name in enumerate(lin.names):
            fig.add_trace(go.Scatter(x=FRF_HZ.tolist(), y=amp[:, c].tolist(), mode="lines", name=name,
                                     legendgroup=name, showlegend=col == 0, line={"dash": dashes[c % len(dashes)]},
                                     marker_color=plots_colour(c + 1)), row=1, col=col + 1)
        for f in hz:
            fig.add_vline(x=f, line={"color": "#999999", "dash": "dot", "width": 1}, row=1, col=col + 1)
        fig.update_xaxes(type="log", title_text="frequency (Hz)", row=1, col=col + 1)
        fig.update_yaxes(type="log", title_text="|F| transmitted per unit load", row=1, col=col + 1)
    fig.update_layout(height=520, title="Frequency response about the dead weight: the force each mount transmits "
                                        "(dotted: the modes)")
    return fig


def _table(head: Sequence[str], rows: Sequence[Sequence[Any]], table_id: str) -> str:
    def cell(v: Any) -> str:
        if isinstance(v, bool):
            return "yes" if v else "no"
        if isinstance(v, float):
            return f"{v:.4g}" if abs(v) < 1e4 else f"{v:.1f}"
        return html.escape("" if v is None else str(v))

    body = "".join("<tr>" + "".join(f"<td>{cell(v)}</td>" for v in r) + "</tr>" for r in rows)
    return (f'<table id="{table_id}"><thead><tr>' + "".join(f"<th>{html.escape(h)}</th>" for h in head)
            + f"</tr></thead><tbody>{body}</tbody></table>")


_CHECK = """<script>
window.pmsErrors = window.pmsErrors || [];
function pmsReport() {
  var out = {errors: window.pmsErrors, figures: {}};
  document.querySelectorAll('.js-plotly-plot').forEach(function (gd) {
    var frames = (gd._transitionData && gd._transitionData._frames) || [];
    out.figures[gd.id] = {traces: gd.data.map(function (t) { return {name: t.name, meta: t.meta || ''}; }),
                          frames: frames.map(function (f) { return f.name; }),
                          gl: !!gd.querySelector('canvas')};
  });
  document.getElementById('pms-check').textContent = JSON.stringify(out);
}
window.addEventListener('load', function () { setTimeout(pmsReport, 500); });
</script>"""

_ERRORS = """<script>
window.pmsErrors = [];
window.addEventListener('error', function (e) { window.pmsErrors.push(String(e.message)); });
window.addEventListener('unhandledrejection', function (e) { window.pmsErrors.push(String(e.reason)); });
</script>"""

_STYLE = """<style>
body { font-family: sans-serif; margin: 1em 2em; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 13px; }
td, th { border: 1px solid #ccc; padding: 2px 6px; text-align: right; }
td:first-child, th:first-child { text-align: left; }
h2 { border-bottom: 1px solid #ddd; margin-top: 1.5em; }
#pms-check { display: none; }
</style>"""


def view_page(system: SolvedSystem, requirements: Sequence[dict[str, Any]] | None = None) -> ViewPage:
    """The page of a solved system (its converged cases drawn; ``requirements``: the rows of
    ``pms.report.requirements.check_rows``, or None)."""
    import plotly.graph_objects as go
    import plotly.io as pio
    from plotly.offline import get_plotlyjs
    from plotly.subplots import make_subplots

    model = system.model
    o = system.options
    cases = tuple(c.name for c in system.cases if c.converged)
    has_modes = model.powertrain.inertia is not None
    figs: list[tuple[str, str, Any]] = [("pms-layout", "Layout", layout_scene(go, system))]
    if cases:
        figs.append(("pms-cases", "Load cases, displaced", cases_figure(go, system, cases)))
    modes = operating_modes(system, [STATIC, *cases], dynamic=False) if has_modes else []
    if modes:
        figs.append(("pms-modes", "Modes at the dead weight, animated", modes_figure(go, system, modes[0])))
    figs.append(("pms-curves", "Mount curves and operating points", curves_figure(go, make_subplots, system, cases)))
    if has_modes:
        figs.append(("pms-frf", "Frequency response", frf_figure(go, make_subplots, system)))
    parts = [f"<h1>{html.escape(model.name)}</h1>",
             (f"<p>{html.escape(model.source)}: kinematics {o.kinematics}, strut {o.strut}, rotational "
              f"{o.rotational}; {len(cases)} load case(s) drawn"
              f"{'' if has_modes else '; no powertrain.inertia: no modes or FRF'}. Drag to rotate, scroll to zoom.</p>")]
    for div_id, title, fig in figs:
        parts.append(f"<h2>{html.escape(title)}</h2>")
        parts.append(pio.to_html(fig, include_plotlyjs=False, full_html=False, div_id=div_id, auto_play=False))
    parts.append("<h2>Tables</h2><h3>Static (1 g) preloads</h3>")
    parts.append(_table(PRELOAD_COLUMNS, preload_rows(system), "pms-preloads"))
    parts.append("<h3>Load cases (at the CG, PCS)</h3>")
    parts.append(_table(["case", "description", "Fx (N)", "Fy (N)", "Fz (N)", "Mx (N m)", "My (N m)", "Mz (N m)"],
                        [(c.name, c.description, *map(float, c.force), *map(float, c.moment))
                         for c in model.load_cases], "pms-load-cases"))
    if modes:
        parts.append("<h3>Modes with their kinetic energy distribution (%)</h3>")
        parts.append(_table(["operating point", "mode", "frequency (Hz)", "dominant", "decoupling (%)",
                             *(f"KED {c}" for c in COORDINATES)],
                            [(m.name, j + 1, m.frequencies_Hz[j], m.dominant[j], m.decoupling_percent[j],
                              *(float(m.ked_percent[i, j]) for i in range(6))) for m in modes for j in range(6)],
                            "pms-modes-table"))
    if requirements:
        parts.append("<h3>Requirements</h3>")
        parts.append(_table(["requirement", "case", "value", "min", "max", "unit", "margin", "result"],
                            [(r["requirement"], r["case"] or "(modes)", r["value"], r["min"], r["max"], r["unit"],
                              r["margin"], "pass" if r["satisfied"] else "FAIL") for r in requirements],
                            "pms-requirements"))
    conns = connections(model, o.strut, o.rotational or "all")
    body = "\n".join(parts)
    page = (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>pms view: "
            f"{html.escape(model.name)}</title>{_STYLE}{_ERRORS}<script type=\"text/javascript\">{get_plotlyjs()}"
            f"</script></head><body>\n{body}\n<pre id=\"pms-check\"></pre>{_CHECK}\n"
            f"<script type=\"application/json\" id=\"pms-expected\">"
            f"{json.dumps({'mounts': [c.name for c in conns], 'modes': 6 if modes else 0, 'phases': PHASES})}"
            f"</script></body></html>\n")
    return ViewPage(page, tuple(c.name for c in conns), cases, 6 if modes else 0, PHASES)
