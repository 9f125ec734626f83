"""MJCF generator: a pms model as a MuJoCo model whose ``<custom>`` data carry everything.

World frame: the PCS axes (Xp rear, Zp up) with the origin at the powertrain CG of the
reference (Table 2, dead-weight equilibrium) configuration; gravity (0, 0, -g).  Every body's
frame is parallel to the world at the reference pose (qpos0), so a pose is (translation of the
body's reference point, rotation vector) in world axes.

Bodies: ``powertrain`` (free joint, origin and centre of mass at the CG, inertia from the
model, ``fullinertia``), for the generic strut model ``strut<j>`` (free joint, origin at the
midpoint of P1 P2, a small mass, or the strut's own mass and inertia where the model gives
them, with ``gravcomp="1"`` so that the static answer is that of a weightless strut), and
``body<i>`` for each [[body]] (a subframe: free joint, origin and centre of mass at its CG,
its mass and inertia, its weight under gravity like the powertrain's).  Each connection i has two sites, ``c<i>_a`` on side A and ``c<i>_b`` on side
B (on the worldbody for the ground), at the elastic centre, whose frame axes are the LCS axes
u, v, w (site xmat columns).  Geoms are for looking only: contype = conaffinity = 0 and
``inertiafromgeom="false"``, so the explicit ``<inertial>`` is authoritative.

Custom data (``pms.*`` numerics and texts, SI, written with ``repr`` so they are exact):
format, model name and source, options, gravity, powertrain mass/CG/inertia, strut mass,
warnings; per connection name, bodies, position, LCS matrix, six curves, preload, damping;
per load case name, description and load.  ``load_system`` reads them back.
"""

from __future__ import annotations

import warnings as _warnings
from dataclasses import dataclass
from collections.abc import Sequence
from xml.sax.saxutils import quoteattr

import numpy as np

from pms_analytic.model.curves import SpringLaw, decode
from pms_analytic.model.model import (GROUND, Connection, LoadCase, Model, ModelError, body_names, body_origins, connections,
                                      strut_inertia)
# the default mount damping is model data, said once there (pms frf uses the same values)
from pms_analytic.model.model import STRUT_MASS_FRACTION, damping_rows
from pms_analytic.model.options import Options, RotationalSet, StrutModel

from pms_mujoco.rotations import quat_from_matrix

FORMAT = "pms-mjcf 2"
DRAFT_TIMESTEP = 2e-3  #: s: <option timestep> of the draft compiled for the preload (never written out)
PLACEHOLDER_RADIUS = 0.25  #: m; placeholder inertia when the model has none: m r^2 / 2.5 each


def fmt(x: float) -> str:
    """A float as exact text (repr of the double)."""
    return repr(float(x))


def fmts(values: Sequence[float] | np.ndarray) -> str:
    """Floats as exact space-separated text."""
    return " ".join(map(repr, np.asarray(values, float).ravel().tolist()))  # Python floats: repr exact


def encode_curve(c: SpringLaw) -> list[float]:
    """The spring law's own encoding (``SpringLaw.encode``), for the custom data."""
    return c.encode()


def decode_curve(v: Sequence[float]) -> SpringLaw:
    """Inverse of ``encode_curve``; ModelError when the numbers are malformed."""
    try:
        return decode(v)
    except ValueError as exc:
        raise ModelError(f"MJCF custom data: {exc}") from None


def powertrain_inertia(model: Model) -> tuple[np.ndarray, list[str]]:
    """The 3x3 inertia about the CG (PCS), kg m^2, and warnings (placeholder when none)."""
    pt = model.powertrain
    if pt.inertia is not None:
        return np.asarray(pt.inertia, float), []
    i = pt.mass * PLACEHOLDER_RADIUS ** 2 / 2.5
    return np.eye(3) * i, [
        f"{model.source or model.name}: powertrain.inertia not given: using a placeholder "
        f"{i:.4g} kg m^2 about each axis (statics do not depend on it; dynamics do)"]


def _fullinertia(i: np.ndarray) -> str:
    return fmts([i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]])


@dataclass
class _Layout:
    conns: list[Connection]
    origins: np.ndarray  # (nb, 3) reference points of the moving bodies, world (= PCS), m
    names: list[str]  # MuJoCo body names, powertrain first


def _layout(model: Model, strut: str, rotational: str) -> _Layout:
    conns = connections(model, strut, rotational)
    origins = body_origins(model, strut)
    ns = len(model.struts) if strut == "generic" else 0
    names = ["powertrain"] + [f"strut{j}" for j in range(ns)] + [f"body{i}" for i in range(len(model.bodies))]
    return _Layout(conns, origins, names)


def body_inertia(model: Model, i: int) -> tuple[np.ndarray, list[str]]:
    """The 3x3 inertia of [[body]] i about its CG (PCS), kg m^2, and warnings (a placeholder,
    as for the powertrain, when the model gives none)."""
    b = model.bodies[i]
    if b.inertia is not None:
        return np.asarray(b.inertia, float), []
    v = b.mass * PLACEHOLDER_RADIUS ** 2 / 2.5
    return np.eye(3) * v, [f"{model.source or model.name}: body '{b.name}' inertia not given: using a placeholder "
                           f"{v:.4g} kg m^2 about each axis (statics do not depend on it; dynamics do)"]


def strut_body(model: Model, j: int, strut_mass: float) -> tuple[float, np.ndarray]:
    """(mass kg, inertia 3x3 kg m^2 about its centre) of strut j's body: the model's where it
    gives a mass, else a rod of ``strut_mass``."""
    s = model.struts[j]
    if s.mass is not None and s.inertia_tensor is not None:
        return s.mass, s.inertia_tensor
    return strut_mass, strut_inertia(strut_mass, s.mount1.position, s.mount2.position)


def _site(name: str, pos: np.ndarray, lcs: np.ndarray, size: float, rgba: str) -> str:
    quat = quat_from_matrix(np.asarray(lcs, float).T.ravel().tolist())  # columns u, v, w
    return (f'<site name="{name}" pos="{fmts(pos)}" quat="{fmts(quat)}" size="{fmt(size)}" '
            f'rgba="{rgba}"/>')


def _custom(model: Model, strut: str, rotational: str, lay: _Layout, strut_mass: float,
            inertia: np.ndarray, preload: np.ndarray, damping: np.ndarray, warns: list[str]) -> list[str]:
    out: list[str] = []

    def num(name: str, values) -> None:
        out.append(f'<numeric name="{name}" data="{fmts(values)}"/>')

    def text(name: str, value: str) -> None:
        if value:  # MuJoCo does not keep empty texts
            out.append(f"<text name={quoteattr(name)} data={quoteattr(value)}/>")

    text("pms.format", FORMAT)
    text("pms.model", model.name)
    text("pms.source", model.source)
    text("pms.options", f"{strut} {rotational}")
    num("pms.gravity", [model.gravity])
    num("pms.powertrain", [model.powertrain.mass, *model.powertrain.cg])
    num("pms.inertia", inertia)
    num("pms.inertia_given", [0.0 if model.powertrain.inertia is None else 1.0])
    num("pms.strut_mass", [strut_mass])
    num("pms.counts", [len(lay.origins), len(lay.conns), len(model.load_cases)])
    for j, w in enumerate(warns):
        text(f"pms.warning{j}", w)
    labels = body_names(model, strut)
    for b, name in enumerate(lay.names):  # MuJoCo body name -> the model's name
        text(f"pms.body{b}", f"{name} {labels[b]}")
    for i, c in enumerate(lay.conns):
        mt = c.mount
        given = [float(mt.damping_translational is not None), float(mt.damping_rotational is not None)]
        p = f"pms.c{i}."
        text(p + "name", c.name)
        num(p + "bodies", [c.body_a, c.body_b, float(c.fixed_arm)])
        num(p + "position", c.position)
        num(p + "lcs", mt.orientation)
        for k, curve in enumerate(mt.translational):
            num(p + f"t{k}", encode_curve(curve))
        for k, curve in enumerate(mt.rotational):
            num(p + f"r{k}", encode_curve(curve))
        num(p + "preload", preload[i])
        num(p + "damping", damping[i])
        num(p + "damping_given", given)
    for j, case in enumerate(model.load_cases):
        text(f"pms.case{j}.name", case.name)
        text(f"pms.case{j}.description", case.description)
        num(f"pms.case{j}.load", [*case.force, *case.moment])
    return out


def _xml(model: Model, strut: str, rotational: str, lay: _Layout, strut_mass: float,
         inertia: np.ndarray, preload: np.ndarray | None, damping: np.ndarray, warns: list[str],
         timestep: float) -> str:
    """The MJCF text; ``preload`` None: the draft (no ``<custom>`` data)."""
    g = model.gravity
    pos = [c.position for c in lay.conns]
    extent = np.max(np.abs(np.array(pos)), axis=0) if pos else np.full(3, 0.2)
    half = np.maximum(0.4 * extent, 0.05)
    lines = [
        f"<mujoco model={quoteattr(model.name)}>",
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        f'  <option timestep="{fmt(timestep)}" gravity="0.0 0.0 {fmt(-g)}" integrator="Euler">',
        '    <flag contact="disable"/>',
        "  </option>",
        '  <default><geom contype="0" conaffinity="0" density="0"/></default>',
    ]
    if preload is not None:  # the draft (compiled for the preload) needs no custom data
        lines += ["  <custom>"]
        lines += ["    " + s for s in _custom(model, strut, rotational, lay, strut_mass, inertia, preload, damping, warns)]
        lines += ["  </custom>"]
    lines += ["  <worldbody>"]
    for i, c in enumerate(lay.conns):
        if c.body_b == GROUND:
            lines.append("    " + _site(f"c{i}_b", c.position, c.mount.orientation, 0.012, "0.2 0.2 0.9 1"))
    for b, name in enumerate(lay.names):
        origin = lay.origins[b]
        if b == 0:
            lines.append(f'    <body name="{name}" pos="{fmts(origin)}">')
            lines.append(f'      <freejoint name="{name}"/>')
            lines.append(f'      <inertial pos="0.0 0.0 0.0" mass="{fmt(model.powertrain.mass)}" '
                         f'fullinertia="{_fullinertia(inertia)}"/>')
            lines.append(f'      <geom name="powertrain_block" type="box" size="{fmts(half)}" '
                         'rgba="0.6 0.6 0.65 0.5"/>')
        elif name.startswith("body"):  # a [[body]]: a subframe with its own mass and weight
            i = int(name[4:])
            lines.append(f'    <body name="{name}" pos="{fmts(origin)}">')
            lines.append(f'      <freejoint name="{name}"/>')
            lines.append(f'      <inertial pos="0.0 0.0 0.0" mass="{fmt(model.bodies[i].mass)}" '
                         f'fullinertia="{_fullinertia(body_inertia(model, i)[0])}"/>')
            lines.append(f'      <geom name="{name}_frame" type="box" size="0.2 0.3 0.03" rgba="0.3 0.6 0.3 0.4"/>')
        else:
            j = int(name[5:])
            s = model.struts[j]
            p1, p2 = s.mount1.position - model.powertrain.cg - origin, s.mount2.position - model.powertrain.cg - origin
            sm, si = strut_body(model, j, strut_mass)
            lines.append(f'    <body name="{name}" pos="{fmts(origin)}" gravcomp="1">')
            lines.append(f'      <freejoint name="{name}"/>')
            lines.append(f'      <inertial pos="0.0 0.0 0.0" mass="{fmt(sm)}" fullinertia="{_fullinertia(si)}"/>')
            lines.append(f'      <geom name="{name}_rod" type="capsule" fromto="{fmts([*p1, *p2])}" '
                         'size="0.012" rgba="0.8 0.5 0.2 1"/>')
        for i, c in enumerate(lay.conns):
            rel = c.position - origin
            if c.body_a == b:
                lines.append("      " + _site(f"c{i}_a", rel, c.mount.orientation, 0.01, "0.9 0.2 0.2 1"))
            if c.body_b == b:
                lines.append("      " + _site(f"c{i}_b", rel, c.mount.orientation, 0.012, "0.2 0.2 0.9 1"))
        lines.append("    </body>")
    lines += ["  </worldbody>", "</mujoco>", ""]
    return "\n".join(lines)


@dataclass(frozen=True)
class GeneratedMjcf:
    """The MJCF of a model and what was computed on the way.

    Attributes:
        xml: the MJCF text.
        timestep: the ``<option timestep>`` written, s: STABILITY_SAFETY x
            ``largest_stable_step``.
        largest_stable_step: s: the largest step for which semi-implicit Euler with the
            explicit mount forces and damping is stable, linearised at the reference pose
            with every curve at its largest slope (``linear.largest_stable_step``).
        warnings: the warnings written into the MJCF (and emitted).
    """

    xml: str
    timestep: float
    largest_stable_step: float
    warnings: tuple[str, ...]


def generate(model: Model, options: Options | None = None, *, strut: StrutModel | None = None,
             rotational: RotationalSet | None = None, strut_mass: float | None = None) -> GeneratedMjcf:
    """``generate_mjcf`` with the timestep it wrote (arguments as there)."""
    o = Options.resolve(options, strut=strut, rotational=rotational, strut_mass=strut_mass)
    return _generate(model, o.strut, o.rotational_set, o.strut_mass, 3)


def generate_mjcf(model: Model, options: Options | None = None, *, strut: StrutModel | None = None,
                  rotational: RotationalSet | None = None, strut_mass: float | None = None) -> str:
    """The MJCF text of ``model`` under the analysis options (see the module docstring).

    Args:
        model: the system (SI).
        options: the strut model, the rotational set and the strut bodies' mass (kg; None:
            STRUT_MASS_FRACTION x the powertrain mass); its kinematics and method do not
            matter here (MuJoCo's kinematics are exact).  Or give strut, rotational and
            strut_mass one by one (see ``pms_analytic.model.options.Options``), not both.

    One draft (zero preload) is compiled; from its site Jacobians and mass matrix come the
    static preload (``preload``), written into the custom data, and the
    ``<option timestep>``: STABILITY_SAFETY (0.5) x the largest stable step of semi-implicit
    Euler with the explicit mount forces and the mount damping, linearised at the reference
    pose with every curve at its largest slope, so that a plain ``mj_step`` loop inside
    ``mount_forces(system, damping=True)`` is stable.  (``settle`` and ``simulate`` choose
    their own step and leave the model's as written.)  Warnings (placeholder inertia,
    ill-posed strut roll, a static step on the curves that does not converge) are emitted with
    ``warnings.warn`` and stored as ``pms.warning<j>`` texts.
    """
    o = Options.resolve(options, strut=strut, rotational=rotational, strut_mass=strut_mass)
    return _generate(model, o.strut, o.rotational_set, o.strut_mass, 3).xml


def _generate(model: Model, strut: str, rotational: str, strut_mass: float | None,
              stacklevel: int) -> GeneratedMjcf:
    import mujoco

    from pms_mujoco.linear import STABILITY_SAFETY, largest_stable_step
    from pms_mujoco.preload import static_preload

    if strut_mass is None:
        strut_mass = STRUT_MASS_FRACTION * model.powertrain.mass
    lay = _layout(model, strut, rotational)
    inertia, warns = powertrain_inertia(model)
    for i in range(len(model.bodies)):
        warns += body_inertia(model, i)[1]
    if strut == "generic" and rotational == "none" and model.struts:
        warns.append(f"{model.source or model.name}: exact kinematics with no rotational stiffness at a "
                     "strut is ill-posed: the strut's roll about P1P2 is held only by second-order "
                     "effects and the equilibrium is not unique")
    damping = damping_rows(model, lay.conns, inertia, strut_mass)
    draft = _xml(model, strut, rotational, lay, strut_mass, inertia, None, damping, [], DRAFT_TIMESTEP)
    if mujoco.get_mjcb_passive() is not None:
        raise RuntimeError("generate_mjcf: a MuJoCo passive callback is installed; models cannot be "
                           "compiled while it is (leave the mount_forces context first)")
    m = mujoco.MjModel.from_xml_string(draft)
    pairs = []
    for i, c in enumerate(lay.conns):
        sa = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"c{i}_a")
        sb = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"c{i}_b")
        pairs.append((sa, sb, c.body_b == GROUND))
    k_t = np.array([[cv.origin_slope for cv in c.mount.translational] for c in lay.conns])
    k_r = np.array([[cv.origin_slope for cv in c.mount.rotational] for c in lay.conns])
    pt = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "powertrain")
    curves = [(*c.mount.translational, *c.mount.rotational) for c in lay.conns]  # the weight on the curves
    others = [(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"body{i}"), b.mass) for i, b in enumerate(model.bodies)]
    pre = static_preload(m, pairs, k_t, k_r, pt, model.powertrain.mass, model.source or model.name, curves,
                         others=others)
    preload = np.concatenate([pre.translational, pre.rotational], axis=1)
    if not pre.converged:
        warns.append(f"{model.source or model.name}: the static step on the mount curves did not converge "
                     f"(residual {pre.max_residual:.3g} N or N m after {pre.iterations} Newton iterations): "
                     "the curves may not carry the weight")
    for w in warns:
        _warnings.warn(w, stacklevel=stacklevel)
    lin = pre.linearization
    k_max = np.array([[cv.max_slope for cv in (*c.mount.translational, *c.mount.rotational)] for c in lay.conns])
    largest = largest_stable_step(lin.mass, lin.combine(k_max), lin.combine(damping))
    dt = STABILITY_SAFETY * largest
    xml = _xml(model, strut, rotational, lay, strut_mass, inertia, preload, damping, warns, dt)
    return GeneratedMjcf(xml, dt, largest, tuple(warns))


def load_cases_from(values: dict[str, list[float]], texts: dict[str, str], n: int) -> tuple[LoadCase, ...]:
    """The load cases stored in custom data (``values``/``texts`` by name)."""
    out = []
    for j in range(n):
        v = values[f"pms.case{j}.load"]
        out.append(LoadCase(texts[f"pms.case{j}.name"], np.array(v[:3]), np.array(v[3:6]),
                            texts.get(f"pms.case{j}.description", "")))
    return tuple(out)
