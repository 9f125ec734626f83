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

Native springs (the section at the end): spatial tendons with the mount law linearised at the
operating point, so that the file alone rests at its equilibrium in plain MuJoCo.  The
operating point comes from the MuJoCo side: the reference pose with the static preload of
``preload.static_preload`` (the equilibrium under the weight on MuJoCo's kinematics).
``load_system`` sets their stiffness and damping to 0 (``disable_native_springs``).
"""

from __future__ import annotations

import math
import warnings as _warnings
from dataclasses import dataclass
from typing import Any
from collections.abc import Sequence
from xml.sax.saxutils import quoteattr

import numpy as np

from pms_analytic.model.curves import SpringLaw, decode
from pms_analytic.model.dynamic import Hydraulic, Maxwell
from pms_analytic.model.model import (GROUND, Connection, LoadCase, Model, ModelError, body_names, body_origins, connections,
                                      strut_inertia)
# the default mount damping is model data, said once there (pms frf uses the same values)
from pms_analytic.model.model import STRUT_MASS_FRACTION, damping_rows
from pms_analytic.model.options import Options, RotationalSet, StrutModel

from pms_mujoco.rotations import quat_from_matrix
from pms_mujoco.series import with_body_side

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
            inertia: np.ndarray, preload: np.ndarray, damping: np.ndarray, warns: list[str],
            time_domain: bool = False) -> list[str]:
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
        for k, body in enumerate(mt.body_side):  # the attachment in series (body_side), where given
            if body is not None:
                num(p + f"{'bt' if k < 3 else 'br'}{k % 3}", encode_curve(body))
        num(p + "preload", preload[i])
        num(p + "damping", damping[i])
        num(p + "damping_given", given)
        if time_domain:
            out += _time_domain_custom(i, c)
    for j, case in enumerate(model.load_cases):
        text(f"pms.case{j}.name", case.name)
        text(f"pms.case{j}.description", case.description)
        num(f"pms.case{j}.load", [*case.force, *case.moment])
    return out


def _xml(model: Model, strut: str, rotational: str, lay: _Layout, strut_mass: float,
         inertia: np.ndarray, preload: np.ndarray | None, damping: np.ndarray, warns: list[str],
         timestep: float, native: tuple[list[NativeTendon], list[str]] | None = None,
         time_domain: bool = False) -> str:
    """The MJCF text; ``preload`` None: the draft (no ``<custom>`` data); ``native``: the
    native springs (``native_tendons``) to write, None: none; ``time_domain``: with the
    fluid bodies and the laws' custom data (``_time_domain_bodies``)."""
    for c in lay.conns:  # the callback and its sites take the ground on side B only (the default)
        if c.body_a == GROUND:
            raise ModelError(f"{model.source or model.name}: mount '{c.name}': between = [\"ground\", ...]: the MuJoCo "
                             "model takes the ground on side B only: swap the sides and mirror the curves")
    tendons = native[0] if native is not None else []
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
        lines += ["  <!-- PMS CALLBACK DATA: the full mount law (curves, preload, damping), the options and",
                  "       the load cases, read by pms_mujoco.system.load_system for its mount-force callback. -->",
                  "  <custom>"]
        lines += ["    " + s for s in _custom(model, strut, rotational, lay, strut_mass, inertia, preload, damping, warns,
                                               time_domain)]
        lines += ["  </custom>"]
    lines += ["  <worldbody>"]
    for i, c in enumerate(lay.conns):
        if c.body_b == GROUND:
            lines.append("    " + _site(f"c{i}_b", c.position, c.mount.orientation, 0.012, "0.2 0.2 0.9 1"))
    lines += ["    " + s for s in native_sites(tendons, GROUND, np.zeros(3))]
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
        lines += ["      " + s for s in native_sites(tendons, b, origin)]
        lines.append("    </body>")
    if time_domain:
        lines += ["    " + s for s in _time_domain_bodies(lay)]
    lines += ["  </worldbody>"]
    if native is not None:
        lines += ["  " + s for s in native_tendon_section(*native)]
    lines += ["</mujoco>", ""]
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
             rotational: RotationalSet | None = None, strut_mass: float | None = None,
             time_domain_mounts: bool = False) -> GeneratedMjcf:
    """``generate_mjcf`` with the timestep it wrote (arguments as there)."""
    o = Options.resolve(options, strut=strut, rotational=rotational, strut_mass=strut_mass)
    return _generate(model, o.strut, o.rotational_set, o.strut_mass, 3, time_domain_mounts)


def generate_mjcf(model: Model, options: Options | None = None, *, strut: StrutModel | None = None,
                  rotational: RotationalSet | None = None, strut_mass: float | None = None,
                  time_domain_mounts: bool = False) -> str:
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

    ``time_domain_mounts``: the hydraulic mounts' fluid bodies and the Maxwell series in the
    MJCF too (``_time_domain_bodies``, docs/vibration.md), for MuJoCo's time-domain harmonic
    check of ``pms frf``; off (the default), the MJCF is the quasi-static mount of the
    statics and modes checks, the static curve alone.
    """
    o = Options.resolve(options, strut=strut, rotational=rotational, strut_mass=strut_mass)
    return _generate(model, o.strut, o.rotational_set, o.strut_mass, 3, time_domain_mounts).xml


def _generate(model: Model, strut: str, rotational: str, strut_mass: float | None,
              stacklevel: int, time_domain: bool = False) -> GeneratedMjcf:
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
    if time_domain:
        damping = _time_domain_damping(model, lay, damping)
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
    curves = [with_body_side((*c.mount.translational, *c.mount.rotational), c.mount.body_side)
              for c in lay.conns]  # the weight on the curves (an attachment in series where given)
    k_t = np.array([[cv.origin_slope for cv in cs[:3]] for cs in curves]).reshape(len(lay.conns), 3)
    k_r = np.array([[cv.origin_slope for cv in cs[3:]] for cs in curves]).reshape(len(lay.conns), 3)
    pt = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "powertrain")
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
    k_max = np.array([[cv.max_slope for cv in cs] for cs in curves]).reshape(len(lay.conns), 6)
    if time_domain:
        k_max = k_max + _time_domain_stiffening(lay)
    largest = largest_stable_step(lin.mass, lin.combine(k_max), lin.combine(damping))
    dt = STABILITY_SAFETY * largest
    native = native_tendons(lay.conns, preload, damping)
    xml = _xml(model, strut, rotational, lay, strut_mass, inertia, preload, damping, warns, dt, native, time_domain)
    return GeneratedMjcf(xml, dt, largest, tuple(warns))


# -- time-domain mount laws (issue 20): hydraulic fluid bodies and Maxwell series -----------
# (written only with ``time_domain_mounts``; read back by ``system._time_domain_links``, their
# forces in ``forces.MountForces`` (fluid paths) and ``compiled_forces`` (both, with the
# Maxwell branch states); docs/vibration.md "MuJoCo's time-domain mounts")

def _time_domain_laws(conn: Connection) -> list[tuple[int, Hydraulic | Maxwell]]:
    """(direction, law) of every hydraulic or Maxwell law of the connection's mount."""
    return [(j, law) for j, law in enumerate(conn.mount.frequency_dependent) if isinstance(law, (Hydraulic, Maxwell))]


def _time_domain_damping(model: Model, lay: _Layout, damping: np.ndarray) -> np.ndarray:
    """The damping rows with a hydraulic direction's damping the main rubber's c_r and a
    Maxwell direction's 0 (its branches damp it), as ``pms frf`` has them; ModelError for a
    hydraulic mount whose side B is not the ground (its fluid body is a body of the world)."""
    out = np.array(damping, dtype=float)
    for i, c in enumerate(lay.conns):
        for j, law in _time_domain_laws(c):
            if isinstance(law, Hydraulic) and c.body_b != GROUND:
                raise ModelError(f"{model.source or model.name}: {c.name}: a hydraulic law is modelled in MuJoCo's "
                                 "time domain only on a mount to the ground")
            out[i, j] = law.rubber_damping if isinstance(law, Hydraulic) else 0.0
    return out


def _time_domain_stiffening(lay: _Layout) -> np.ndarray:
    """(nc, 6) what the laws can add to a direction's stiffness on the body's side, N/m or
    N m/rad, for the stable step: k1 (the fluid held) for a hydraulic law, sum k_i for a
    Maxwell series (its branches at high frequency)."""
    out = np.zeros((len(lay.conns), 6))
    for i, c in enumerate(lay.conns):
        for j, law in _time_domain_laws(c):
            out[i, j] = law.k1 if isinstance(law, Hydraulic) else sum(k for k, _ in law.branches)
    return out


def _time_domain_custom(i: int, conn: Connection) -> list[str]:
    """The ``pms.c<i>.law<j>`` numerics: [1, k1, k2, m_f, c_f, c_r] a hydraulic law (SI),
    [2, has_k0, k0, k_1, tau_1, k_2, tau_2, ...] a Maxwell series."""
    out = []
    for j, law in _time_domain_laws(conn):
        if isinstance(law, Hydraulic):
            v = [1.0, law.k1, law.k2, law.fluid_mass, law.fluid_damping, law.rubber_damping]
        else:
            v = [2.0, float(law.k0 is not None), law.k0 or 0.0, *(x for b in law.branches for x in b)]
        out.append(f'<numeric name="pms.c{i}.law{j}" data="{fmts(v)}"/>')
    return out


def _time_domain_bodies(lay: _Layout) -> list[str]:
    """The fluid body of every hydraulic direction: ``fluid<i>_<j>``, a child of the world at
    the mount point with a slide joint of the same name along the direction's LCS axis, mass
    m_f, ``gravcomp="1"`` (the static curve carries the whole mount's weight); its springs
    k1 (to the powertrain's mount point) and k2 and damper c_f (to the ground) are the
    callback's forces, not MuJoCo's joint stiffness."""
    out = []
    for i, c in enumerate(lay.conns):
        for j, law in _time_domain_laws(c):
            if not isinstance(law, Hydraulic):
                continue
            name = f"fluid{i}_{j}"
            axis = np.asarray(c.mount.orientation, dtype=float)[j]  # row j of A: the LCS axis in PCS
            small = fmt(law.fluid_mass * 1e-4)
            out += [f'<body name="{name}" pos="{fmts(c.position)}" gravcomp="1">',
                    f'  <joint name="{name}" type="slide" axis="{fmts(axis)}"/>',
                    f'  <inertial pos="0.0 0.0 0.0" mass="{fmt(law.fluid_mass)}" diaginertia="{small} {small} {small}"/>',
                    f'  <geom name="{name}_column" type="sphere" size="0.015" rgba="0.2 0.6 0.9 0.8"/>',
                    "</body>"]
    return out


def load_cases_from(values: dict[str, list[float]], texts: dict[str, str], n: int) -> tuple[LoadCase, ...]:
    """The load cases stored in custom data (``values``/``texts`` by name)."""
    out = []
    for j in range(n):
        v = values[f"pms.case{j}.load"]
        out.append(LoadCase(texts[f"pms.case{j}.name"], np.array(v[:3]), np.array(v[3:6]),
                            texts.get(f"pms.case{j}.description", "")))
    return tuple(out)


# =============================================================================================
# Native springs: MuJoCo's own springs, linearised at the operating point, so that the MJCF
# rests at its equilibrium in plain MuJoCo (no pms callback).  ``load_system`` switches them
# off (``disable_native_springs``): inside pms the callback carries the full mount law.
# =============================================================================================

NATIVE_PREFIX = "pms_native_"  #: name prefix of every native-spring tendon and site
NATIVE_ARM = 10.0  #: m: length of a native tendon (opposed pairs: their geometric stiffnesses T / NATIVE_ARM cancel)
NATIVE_GROUP = 3  #: tendon and site group of the native springs (hidden in MuJoCo's viewer by default)
_AXES = "uvw"
_PAIR = {1: "p", -1: "m", 0: ""}  #: name part of a tendon pair's offset (+a, -a, none)


@dataclass(frozen=True)
class NativeTendon:
    """One spatial tendon of a native spring, at the reference pose (world = PCS axes).

    Attributes:
        name: tendon name (``pms_native_c<i>_<axis><offset p|m|><side f|r>``); its sites are
            name + ``_a`` (near), ``_b`` (far).
        body_a, body_b: pms body indices of the near site (on the mount's body A) and of the
            far site (on body B; GROUND = the world).
        near, far: site positions, m (far = near + NATIVE_ARM x the tendon's LCS axis).
        stiffness: N/m; springlength: m (the tendon's rest length: its tension at the
            reference pose is the preload's, ``stiffness * (NATIVE_ARM - springlength)``).
        damping: N s/m along the tendon.
    """

    name: str
    body_a: int
    body_b: int
    near: np.ndarray
    far: np.ndarray
    stiffness: float
    springlength: float
    damping: float


def native_tendons(conns: Sequence[Connection], preload: np.ndarray, damping: np.ndarray
                   ) -> tuple[list[NativeTendon], list[str]]:
    """The native springs of ``conns``: per mount and LCS axis d, spatial tendons along d.

    The mount law linearised at the operating point (the reference pose with the static
    preload (U0, phi0), which ``preload.static_preload`` makes the equilibrium under the
    weight on MuJoCo's own kinematics): along d the tangent k_d = f_d'(U0_d) and the force
    f_d(U0_d); about n the tangent k_n = m_n'(phi0_n) and the moment m_n(phi0_n), with
    (d, o, n) cyclic in (u, v, w).  A pair of near sites sits on body A at p +- a o, with
    a = sqrt(k_n / k_d); from each, two opposed tendons ('f', 'r') run to far sites on body B
    at +- NATIVE_ARM along d, each of stiffness k_d / 4 and damping c_d / 4: together k_d
    along d and 2 (k_d / 2) a^2 = k_n about n (o x d = -n).  The pull on A along d of the
    near site at +-a o is P+- = (-f_d +- m_n / a) / 2, split as tension P/2 in 'f' and
    compression P/2 in 'r', so that A gets the preload force -f_d d at p and moment -m_n n,
    as from the callback (``forces.spring_law``: A receives -F, -M), and the opposed
    tendons' transverse geometric stiffness (+-T / NATIVE_ARM) cancels.  With no rotational
    stiffness about n (a = 0) there is one near site and each tendon has k_d / 2.  The force
    follows body B's axes, as ``spring_law``'s S_B; what the tendons differ by from the
    linearised law is of second order in the motion.

    Args:
        conns: the connections (``model.connections``).
        preload: (nc, 6) U0 (m) and phi0 (rad) per connection.
        damping: (nc, 6) mount damping (N s/m, N m s/rad); the rotational damping the pair
            gives about n is c_d k_n / k_d, not c_n.

    Returns:
        (tendons, notes): notes name the axes with no native spring (a tangent <= 0 along d,
        or a preload moment with a zero rotational tangent).
    """
    out: list[NativeTendon] = []
    notes: list[str] = []
    for i, c in enumerate(conns):
        lcs = np.asarray(c.mount.orientation, float)  # rows u, v, w in PCS
        laws = (*c.mount.translational, *c.mount.rotational)
        for d in range(3):
            o, n = (d + 1) % 3, (d + 2) % 3
            k_d, f_d = laws[d].tangent(float(preload[i, d])), laws[d].force(float(preload[i, d]))
            k_n, m_n = laws[3 + n].tangent(float(preload[i, 3 + n])), laws[3 + n].force(float(preload[i, 3 + n]))
            if not (k_d > 0.0 and math.isfinite(k_d)):
                notes.append(f"{c.name}: no native spring along {_AXES[d]} (tangent {k_d:.6g} N/m at the preload)")
                continue
            a = math.sqrt(k_n / k_d) if k_n > 0.0 else 0.0
            if a == 0.0 and m_n != 0.0:
                notes.append(f"{c.name}: the preload moment {m_n:.6g} N m about {_AXES[n]} has no native "
                             "spring (tangent 0 there)")
            pairs = [(+1, 0.5), (-1, 0.5)] if a > 0.0 else [(0, 1.0)]
            for sign, share in pairs:
                pull = share * -f_d + (0.5 * sign * m_n / a if a > 0.0 else 0.0)  # on A along +d
                near = np.asarray(c.position, float) + sign * a * lcs[o]
                stem = f"{NATIVE_PREFIX}c{i}_{_AXES[d]}{_PAIR[sign]}"
                for side, direction in (("f", 1.0), ("r", -1.0)):  # opposed: T / l cancels
                    k = 0.5 * share * k_d
                    tension = 0.5 * pull * direction
                    out.append(NativeTendon(stem + side, c.body_a, c.body_b, near,
                                            near + direction * NATIVE_ARM * lcs[d], k,
                                            NATIVE_ARM - tension / k, 0.5 * share * float(damping[i, d])))
    return out, notes


def native_sites(tendons: Sequence[NativeTendon], body: int, origin: np.ndarray) -> list[str]:
    """The ``<site>`` lines of the native tendons' ends on pms body ``body`` (GROUND: the world,
    ``origin`` zero), positions relative to the body's ``origin``."""
    lines = []
    for t in tendons:
        for end, b, p in (("_a", t.body_a, t.near), ("_b", t.body_b, t.far)):
            if b == body:
                lines.append(f'<site name="{t.name}{end}" pos="{fmts(np.asarray(p) - origin)}" size="0.003" '
                             f'group="{NATIVE_GROUP}" rgba="0.2 0.7 0.3 0.6"/>')
    return lines


def native_tendon_section(tendons: Sequence[NativeTendon], notes: Sequence[str]) -> list[str]:
    """The ``<tendon>`` section (with the comments that say what it is), or nothing."""
    if not tendons:
        return []
    lines = [
        "<!-- NATIVE SPRINGS (plain MuJoCo): spatial tendons, the mount law linearised at the",
        "     operating point (the reference pose, the static equilibrium under the weight with the",
        "     preload in pms.c<i>.preload): per mount and LCS axis d a pair of tendons along d whose",
        "     stiffness, rest length and offset give the tangent stiffness along d and about the next",
        "     axis but one and the preload force and moment. They let this file rest at its",
        "     equilibrium in any MJCF reader; away from it they are the linear law only (under a full",
        "     load case pms's answer differs). pms_mujoco.system.load_system sets their stiffness and",
        "     damping to 0: with pms, the mount-force callback (the full nonlinear law, from the",
        "     <custom> data) carries the mounts instead. -->",
    ]
    lines += [f"<!-- {_comment_text(s)} -->" for s in notes]
    lines.append("<tendon>")
    for t in tendons:
        lines.append(f'  <spatial name="{t.name}" stiffness="{fmt(t.stiffness)}" springlength="{fmt(t.springlength)}" '
                     f'damping="{fmt(t.damping)}" group="{NATIVE_GROUP}" width="0.002" rgba="0.2 0.7 0.3 0.6">')
        lines.append(f'    <site site="{t.name}_a"/>')
        lines.append(f'    <site site="{t.name}_b"/>')
        lines.append("  </spatial>")
    lines.append("</tendon>")
    return lines


def _comment_text(s: str) -> str:
    """``s`` safe inside an XML comment (no ``--``)."""
    return s.replace("--", "- -")


def disable_native_springs(m: Any) -> int:
    """Set the stiffness and damping of every native-spring tendon of the compiled MjModel
    ``m`` to 0 (the pms callback carries the mounts); returns how many there were."""
    import mujoco

    count = 0
    for t in range(m.ntendon):
        if (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_TENDON, t) or "").startswith(NATIVE_PREFIX):
            m.tendon_stiffness[t] = 0.0
            m.tendon_damping[t] = 0.0
            count += 1
    return count
