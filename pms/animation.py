"""The frames of ``pms animate``: the powertrain, its mounts and struts moving in a mode
(``mode_frames``: one period at the dead-weight equilibrium, each strut body moving with its
own unknowns, recovered from the condensation x_s = -K_ss^+ K_sp x_p) or through MuJoCo's
load-ramp history (``history_frames``: the powertrain's recorded pose; a strut drawn from its
mount 1 point on the powertrain to its mount 2 point on the body), drawn by matplotlib
(``frames_png``) into an animated GIF written by Pillow (``gif_bytes``).  Displacements are
scaled so that the largest is drawn as DRAWN_FRACTION of the layout's size (``display_scale``);
the scale is printed in every frame."""

from __future__ import annotations

import io
import math
import textwrap
from collections.abc import Sequence

import numpy as np

from pms_analytic.model import units
from pms_analytic.model.model import GROUND, POWERTRAIN, Model, connections
from pms_analytic.model.options import Options
from pms_analytic.model.tolerances import STRUT_PINV_RCOND

DRAWN_FRACTION = 0.10  #: the largest displacement is drawn as this fraction of the layout's size
STILL_M = 1e-9  #: m: a largest displacement below this is drawn unscaled (nothing moves)
FRAME_MS = 70  #: ms per frame
FIGSIZE = (8.0, 7.0)  #: inches: 880 x 770 px at DPI (a GIF at least 800 px wide)
DPI = 110
TITLE_PT, TEXT_PT, LABEL_PT = 13, 12, 11  #: font sizes, pt (at DPI: 20, 18, 17 px high)


class Layout:
    """The drawing's geometry in PCS (m, origin at the CG).

    Attributes:
        box: (8, 3) the schematic powertrain box's corners.
        powertrain: (k, 3) the powertrain's mount points (side A of its connections).
        powertrain_names: (k,) their connections' names.
        ground: (g, 3) the body-side mount points (fixed).
        ground_names: (g,) their connections' names, '' where the same mount is named on
            the powertrain already (side A the powertrain).
        struts: per strut (P1, P2) (2, 3) and its centre (3,).
        size: the layout's size, m (the largest distance from the CG).
    """

    def __init__(self, model: Model, strut: str, rotational: str):
        from pms.plots import outline_half_extents

        conns = connections(model, strut, rotational)
        self.powertrain = np.array([c.position for c in conns if c.body_a == POWERTRAIN], float).reshape(-1, 3)
        self.powertrain_names = [c.name for c in conns if c.body_a == POWERTRAIN]
        self.ground = np.array([c.position for c in conns if c.body_b == GROUND], float).reshape(-1, 3)
        self.ground_names = [c.name if c.body_a != POWERTRAIN else "" for c in conns if c.body_b == GROUND]
        half = outline_half_extents(np.array([c.position for c in conns if c.body_a == POWERTRAIN and c.body_b == GROUND]))
        self.box = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float) * half
        cg = model.powertrain.cg
        self.struts = [(np.array([s.mount1.position - cg, s.mount2.position - cg]), s.centre - cg)
                       for s in model.struts] if strut == "generic" else []
        pts = np.vstack([self.box, self.powertrain, self.ground, np.zeros((1, 3))]
                        + [p for p, _ in self.struts])
        self.size = float(np.max(np.linalg.norm(pts, axis=1))) or 0.3

    def powertrain_points(self) -> np.ndarray:
        """(8 + k + 1, 3): box corners, mount points, CG (the points that move with the powertrain)."""
        return np.vstack([self.box, self.powertrain, np.zeros((1, 3))])


def _edges() -> list[tuple[int, int]]:
    corners = [(sx, sy, sz) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    return [(a, b) for a in range(8) for b in range(a + 1, 8)
            if sum(x != y for x, y in zip(corners[a], corners[b])) == 1]


def small_motion(points: np.ndarray, pose: np.ndarray, origin: np.ndarray | None = None) -> np.ndarray:
    """Displacements (k, 3) of points (k, 3) moved by a small pose (6,) (translation m,
    rotation rad) about ``origin`` (default the CG): t + theta x (p - origin)."""
    o = np.zeros(3) if origin is None else np.asarray(origin, float)
    pose = np.asarray(pose, float)
    return pose[:3] + np.cross(pose[3:], np.asarray(points, float) - o)


def frames_png(layout: Layout, moved: Sequence[tuple[np.ndarray, list[np.ndarray]]], texts: Sequence[str],
               title: str) -> list[bytes]:
    """One PNG per frame: ``moved`` per frame (powertrain points as ``Layout.powertrain_points``,
    per strut its two drawn end points (2, 3)); ``texts`` per frame (the scale and the time or
    phase), all drawn displaced already."""
    from pms.plots import _pyplot

    plt = _pyplot()
    rest = layout.powertrain_points()
    allpts = np.vstack([rest, layout.ground] + [p for p, _ in layout.struts])
    lo, hi = allpts.min(axis=0), allpts.max(axis=0)
    c, r = 0.5 * (lo + hi), 0.55 * float(np.max(hi - lo)) + 0.12 * layout.size
    edges = _edges()
    nb, nk = 8, len(layout.powertrain)
    out = []
    fig = plt.figure(figsize=FIGSIZE, dpi=DPI)
    for (pts, struts), text in zip(moved, texts):
        fig.clf()
        ax = fig.add_subplot(projection="3d")
        for a, b in edges:
            ax.plot(*np.array([rest[a], rest[b]]).T, color="0.8", lw=0.6)
            ax.plot(*np.array([pts[a], pts[b]]).T, color="#1f77b4", lw=1.4)
        for q in pts[nb:nb + nk]:  # the powertrain's frame: the CG joined to its mount points
            ax.plot(*np.array([pts[-1], q]).T, color="#1f77b4", lw=0.6)
        ax.scatter(*pts[nb:nb + nk].T, color="#d62728", s=14)
        ax.scatter(*pts[-1:].T, color="black", s=22)
        if len(layout.ground):
            ax.scatter(*layout.ground.T, color="0.3", s=16, marker="s")
        for ends in struts:
            ax.plot(*ends.T, color="#8c564b", lw=3.0, solid_capstyle="round")
        for q, name in zip(pts[nb:nb + nk], layout.powertrain_names):  # every mount named where it is drawn
            ax.text(*q, f" {name}", fontsize=LABEL_PT, color="#8b1a1a")
        for q, name in zip(layout.ground, layout.ground_names):
            if name:
                ax.text(*q, f" {name}", fontsize=LABEL_PT, color="0.25")
        ax.text(*pts[-1], " CG", fontsize=LABEL_PT)
        ax.set_xlim(c[0] - r, c[0] + r)
        ax.set_ylim(c[1] - r, c[1] + r)
        ax.set_zlim(c[2] - r, c[2] + r)
        ax.set_box_aspect((1, 1, 1))
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_zticks([])
        ax.set_xlabel("Xp", labelpad=-10, fontsize=TEXT_PT)
        ax.set_ylabel("Yp", labelpad=-10, fontsize=TEXT_PT)
        ax.set_zlabel("Zp", labelpad=-10, fontsize=TEXT_PT)
        fig.text(0.02, 0.98, textwrap.fill(title, 75), fontsize=TITLE_PT, va="top")
        fig.text(0.02, 0.03, text, fontsize=TEXT_PT, va="bottom")
        fig.text(0.02, 0.075, "red: mounts on the powertrain; grey squares: their body side; brown: struts; "
                 "grey box: at rest", fontsize=LABEL_PT - 1, va="bottom", color="0.3")
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None})
        out.append(buf.getvalue())
    plt.close(fig)
    return out


def gif_bytes(pngs: Sequence[bytes], frame_ms: int = FRAME_MS) -> bytes:
    """An animated GIF (looping) of PNG frames, written by Pillow."""
    from PIL import Image

    images = [Image.open(io.BytesIO(p)).convert("RGB").convert("P", palette=Image.Palette.ADAPTIVE, colors=64)
              for p in pngs]
    buf = io.BytesIO()
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:], duration=frame_ms, loop=0,
                   optimize=False)
    return buf.getvalue()


def display_scale(layout: Layout, largest: float) -> float:
    """The factor on the displacements: the largest (``largest``, m) drawn as DRAWN_FRACTION
    of the layout's size; 1 when it is below STILL_M (nothing visibly moves)."""
    return DRAWN_FRACTION * layout.size / largest if largest > STILL_M else 1.0


def mode_frames(model: Model, options: Options, mode: int, frames: int) -> tuple[Layout, list, list[str], str]:
    """The frames of mode ``mode`` (1-6) at the dead-weight equilibrium: (layout, moved
    points per frame, texts, title)."""
    from pms_analytic.linear.modes import NP, operating_modes
    from pms_analytic.model.model import ModelError
    from pms_analytic.statics.analysis import analyse

    if model.powertrain.inertia is None:
        raise ModelError(f"{model.source}: powertrain.inertia: not given; modes need the powertrain's inertia")
    system = analyse(model, [], options=options)
    m = operating_modes(system, [None])[0]
    shape = np.concatenate([m.shapes[mode - 1, :3] * units.MM, m.shapes[mode - 1, 3:] * units.DEG])
    K = system.tangent_stiffness(None, dynamic=True)
    x = np.zeros(system.assembly.n)
    x[:NP] = shape
    if x.size > NP:
        x[NP:] = -np.linalg.pinv(K[NP:, NP:], rcond=STRUT_PINV_RCOND) @ K[NP:, :NP] @ shape
    layout = Layout(model, options.strut, options.rotational_set)
    rest = layout.powertrain_points()
    d_pt = small_motion(rest, shape)
    d_struts = [small_motion(p, x[NP * (j + 1):NP * (j + 2)], centre) for j, (p, centre) in enumerate(layout.struts)]
    largest = max([float(np.linalg.norm(d_pt, axis=1).max())] + [float(np.linalg.norm(d, axis=1).max()) for d in d_struts])
    scale = display_scale(layout, largest)
    moved, texts = [], []
    for k in range(frames):
        s = scale * math.sin(2 * math.pi * k / frames)
        moved.append((rest + s * d_pt, [p + s * d for (p, _), d in zip(layout.struts, d_struts)]))
        texts.append(f"displacements x {scale:.3g}; phase {360 * k / frames:.0f} deg")
    title = f"{model.name}: mode {mode}, {m.frequencies_Hz[mode - 1]:.3f} Hz ({m.dominant[mode - 1]})"
    return layout, moved, texts, title


def history_frames(model: Model, options: Options, case: str, duration: float | None,
                   frames: int) -> tuple[Layout, list, list[str], str]:
    """The frames of the MuJoCo load-ramp history of ``case``: (layout, moved points per
    frame, texts, title)."""
    from pms_mujoco.dynamics import simulate
    from pms_mujoco.system import build_system

    mj = build_system(model, strut=options.strut, rotational=options.rotational, strut_mass=options.strut_mass)
    hist = simulate(mj, case, duration_s=duration)
    layout = Layout(model, options.strut, options.rotational_set)
    rest = layout.powertrain_points()
    idx = np.unique(np.round(np.linspace(0, len(hist.t) - 1, frames)).astype(int))
    poses = np.concatenate([hist.cg_mm * units.MM, hist.cg_deg * units.DEG], axis=1)
    p1 = [p[0] for p, _ in layout.struts]
    disp = [small_motion(np.vstack([rest] + [q[None] for q in p1]), poses[i]) for i in idx]
    largest = max(float(np.linalg.norm(d, axis=1).max()) for d in disp)
    scale = display_scale(layout, largest)
    moved, texts = [], []
    n = len(rest)
    for i, d in zip(idx, disp):
        pts = rest + scale * d[:n]
        ends = [np.array([p[0] + scale * d[n + j], p[1]]) for j, (p, _) in enumerate(layout.struts)]
        moved.append((pts, ends))
        texts.append(f"displacements x {scale:.3g}; t = {hist.t[i]:.3f} s, load {100 * hist.load_scale[i]:.0f} %")
    title = f"{model.name}: load case '{case}' (MuJoCo, load ramped over {hist.ramp_s:g} s)"
    return layout, moved, texts, title
