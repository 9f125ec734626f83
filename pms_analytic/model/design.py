"""A design applied to a model: pure functions, ``dataclasses.replace`` on the SI model.

``apply_design(model, parameters, values)`` is the model an engineer would get by editing
the file by hand (the reference every batched sweep is tested against); ``effects`` gives
the same edits of many designs at once as arrays, for the batched solve
(``pms_analytic.statics.batch``).  The edits (docs/study-format.md):

- a curve's scale s multiplies its forces: F_new(x) = s F(x) (every slope and intercept;
  the tuning points, or the table's deflections, stay);
- a position offset moves the mount's elastic centre by the offset (mm, VCS);
- an orientation angle turns the mount's frame about its own local axis (right-handed):
  A_new = Q^T A with Q the rotation about that basis axis (rows of A are the local axes);
- the mass and inertia scales multiply them; the CG offset moves the CG (and so the PCS
  origin: every mount's position relative to the CG changes by minus the offset);
- a load scale multiplies a load case's force and moment (``loads``: every case).  Load
  cases are forces and moments, not accelerations: scaling the mass leaves them alone;
- a hydraulic scale multiplies that value (k1, k2, fluid_mass, fluid_damping or
  rubber_damping) of every hydraulic law of the mount; a table's scale its storage stiffness
  K' at every frequency and amplitude (the loss angle stays); a Maxwell scale k0 (where
  given) and every k_i (the time constants stay).  These change the dynamics only;
- a body-side scale multiplies the forces of that direction's attachment curve (its
  deflections stay), which changes the series law of the pair.

``effects`` expresses what the batch's shared spring laws take as a factor on each spring's
force; a design that changes a law otherwise (an attachment's curve, or a curve of a
direction in series with an attachment: the pair's law is not a multiple of the old one)
goes through ``apply_design`` one by one (``per_design``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import partial
from collections.abc import Callable, Sequence

import numpy as np

from pms_analytic.model.dynamic import DynamicLaw, DynamicTable, Hydraulic, Maxwell
from pms_analytic.model.model import Connection, Model, Mount
from pms_analytic.model.study import Parameter, study_mounts
from pms_analytic.model.units import DEG, MM


def axis_rotation(axis: int, angle_rad: np.ndarray | float) -> np.ndarray:
    """Q (..., 3, 3): the rotation by ``angle_rad`` (...,) about basis axis ``axis`` (0, 1, 2)."""
    a = np.asarray(angle_rad, dtype=float)
    c, s = np.cos(a), np.sin(a)
    Q = np.zeros(a.shape + (3, 3))
    i, j = (axis + 1) % 3, (axis + 2) % 3
    Q[..., axis, axis] = 1.0
    Q[..., i, i] = c
    Q[..., j, j] = c
    Q[..., j, i] = s
    Q[..., i, j] = -s
    return Q


def _scaled_law(law: DynamicLaw | None, p: Parameter, value: float) -> DynamicLaw | None:
    """A frequency-dependent law with the parameter's scale applied (None stays None)."""
    if p.field == "hydraulic" and isinstance(law, Hydraulic):
        return replace(law, **{p.curve_group: getattr(law, p.curve_group) * value})
    if p.field == "dynamic_stiffness" and isinstance(law, DynamicTable):
        return replace(law, curves=tuple(replace(c, storage=c.storage * value) for c in law.curves))
    if p.field == "maxwell" and isinstance(law, Maxwell):
        return replace(law, branches=tuple((k * value, tau) for k, tau in law.branches),
                       k0=None if law.k0 is None else law.k0 * value)
    return law


def _edit_mount(m: Mount, p: Parameter, value: float) -> Mount:
    if p.field == "hydraulic":
        return replace(m, frequency_dependent=tuple(_scaled_law(law, p, value) for law in m.frequency_dependent))
    if p.field in ("dynamic_stiffness", "maxwell"):
        laws = list(m.frequency_dependent)
        laws[p.direction] = _scaled_law(laws[p.direction], p, value)
        return replace(m, frequency_dependent=tuple(laws))
    if p.field == "body_side":
        body = list(m.body_side)
        law = body[p.direction]
        body[p.direction] = None if law is None else law.scaled(1.0, value)
        return replace(m, body_side=tuple(body))
    if p.field == "curve":
        curves = list(getattr(m, p.curve_group))
        curves[p.index] = curves[p.index].scaled(1.0, value)
        if p.curve_group == "translational":
            return replace(m, translational=tuple(curves))
        return replace(m, rotational=tuple(curves))
    if p.field == "position":
        pos = np.array(m.position, dtype=float)
        pos[p.index] += value * MM
        return replace(m, position=pos)
    Q = axis_rotation(p.index, value * DEG)
    return replace(m, orientation=Q.T @ m.orientation)


def _scaled(inertia: np.ndarray | None, factor: float) -> np.ndarray | None:
    return None if inertia is None else inertia * factor


def map_mount(model: Model, name: str, edit: Callable[[Mount], Mount]) -> Model:
    """``model`` with the mount that a study calls ``name`` replaced by ``edit(mount)``."""
    mounts = tuple(edit(m) if m.name == name else m for m in model.mounts)
    struts = []
    for s in model.struts:
        for part in ("mount1", "mount2", "simplified"):
            if name == f"{s.name}/{part}":
                mount = getattr(s, part)
                s = replace(s, mount1=edit(mount)) if part == "mount1" else \
                    replace(s, mount2=edit(mount)) if part == "mount2" else replace(s, simplified=edit(mount))
        struts.append(s)
    return replace(model, mounts=mounts, struts=tuple(struts))


def apply_design(model: Model, parameters: Sequence[Parameter], values: Sequence[float] | np.ndarray) -> Model:
    """The model with every parameter set to its value (a factor, mm or deg), applied in the
    study's order: what editing the file by hand gives."""
    for p, v in zip(parameters, values):
        v = float(v)
        if p.mount is not None:
            model = map_mount(model, p.mount, partial(_edit_mount, p=p, value=v))
        elif p.field == "mass":
            model = replace(model, powertrain=replace(model.powertrain, mass=model.powertrain.mass * v))
        elif p.field == "inertia":
            model = replace(model, powertrain=replace(model.powertrain, inertia=_scaled(model.powertrain.inertia, v)))
        elif p.field == "cg":
            cg = np.array(model.powertrain.cg, dtype=float)
            cg[p.index] += v * MM
            model = replace(model, powertrain=replace(model.powertrain, cg=cg))
        else:  # loads, load_case
            model = replace(model, load_cases=tuple(
                replace(c, force=c.force * v, moment=c.moment * v) if p.field == "loads" or c.name == p.case else c
                for c in model.load_cases))
    return model


def connection_target(conn: Connection, strut_names: Sequence[str]) -> str:
    """The name a study gives the mount behind a connection: the connection's own name,
    except a strut's one mount in the simplified model (the connection named after the
    strut, in ``strut_names``), '<strut>/simplified'."""
    return f"{conn.name}/simplified" if conn.name in strut_names else conn.name


@dataclass(frozen=True)
class Effects:
    """What D designs change, as arrays over the connections of one assembly (SI).

    Attributes:
        spring_scale: (D, 6 nc) factor on every spring's force (the assembly's spring order:
            translational u v w of each connection, then rotational).
        position: (D, nc, 3) offset of each connection's point, VCS, m (before the CG's).
        rotation: (D, nc, 3, 3) Q^T per connection: A_new = rotation @ A.
        mass_scale: (D,) factor on the powertrain mass.
        inertia_scale: (D,) factor on its inertia.
        cg: (D, 3) CG offset, m.
        load_scale: (D, K) factor on each load case's force and moment.
        geometry: True when some design moves or turns a mount or the CG (per-design
            geometry); False when every design shares the model's.
    """

    spring_scale: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    mass_scale: np.ndarray
    inertia_scale: np.ndarray
    cg: np.ndarray
    load_scale: np.ndarray
    geometry: bool


def unedited(nc: int, ncases: int) -> Effects:
    """The effects of one design that edits nothing (the model as it is): ``nc``
    connections, ``ncases`` load cases."""
    return Effects(np.ones((1, 6 * nc)), np.zeros((1, nc, 3)), np.broadcast_to(np.eye(3), (1, nc, 3, 3)).copy(),
                   np.ones(1), np.ones(1), np.zeros((1, 3)), np.ones((1, ncases)), False)


def effects(parameters: Sequence[Parameter], values: np.ndarray, conns: Sequence[Connection],
            strut_names: Sequence[str], case_names: Sequence[str]) -> Effects:
    """The edits of the designs ``values`` (D, P) as arrays over ``conns`` (the assembly's
    connections; ``strut_names`` the model's struts) and the load cases ``case_names``.  A
    parameter on a mount that is not among the connections (e.g. a strut's mount 1 under
    the simplified model) changes nothing here; ``unused`` finds those."""
    values = np.asarray(values, dtype=float)
    values = values.reshape(values.shape[0] if values.ndim == 2 else -1, len(parameters))
    D, nc, K = values.shape[0], len(conns), len(case_names)
    spring = np.ones((D, 6 * nc))
    pos = np.zeros((D, nc, 3))
    rot = np.broadcast_to(np.eye(3), (D, nc, 3, 3)).copy()
    mass, inertia, cg, loads = np.ones(D), np.ones(D), np.zeros((D, 3)), np.ones((D, K))
    index = {connection_target(c, strut_names): i for i, c in enumerate(conns)}
    geometry = False
    for j, p in enumerate(parameters):
        v = values[:, j]
        if p.mount is not None:
            c = index.get(p.mount)
            if c is None or p.field in ("hydraulic", "dynamic_stiffness", "maxwell", "body_side"):
                continue  # a dynamic law (not in the statics), or an attachment (``per_design``)
            if p.field == "curve":
                spring[:, (0 if p.curve_group == "translational" else 3 * nc) + 3 * c + p.index] *= v
            elif p.field == "position":
                pos[:, c, p.index] += v * MM
                geometry = True
            else:
                rot[:, c] = np.swapaxes(axis_rotation(p.index, v * DEG), -1, -2) @ rot[:, c]
                geometry = True
        elif p.field == "mass":
            mass *= v
        elif p.field == "inertia":
            inertia *= v
        elif p.field == "cg":
            cg[:, p.index] += v * MM
            geometry = True
        elif p.field == "loads":
            loads *= v[:, None]
        else:
            loads[:, list(case_names).index(p.load_case)] *= v
    return Effects(spring, pos, rot, mass, inertia, cg, loads, geometry)


def per_design(parameters: Sequence[Parameter], model: Model) -> bool:
    """True when some parameter changes a spring law in a way that is not a factor on its
    force (``Effects.spring_scale``): an attachment's curve (``body_side``), or a curve of a
    mount direction in series with an attachment.  Such designs are solved one by one,
    each as the model edited by hand (``apply_design``)."""
    mounts = dict(study_mounts(model))
    return any(p.field == "body_side" or (p.field == "curve" and p.mount is not None
                                          and mounts[p.mount].body_side[p.direction] is not None)
               for p in parameters)


def has_frequency_dependent(model: Model) -> bool:
    """True when some mount of ``model`` (a strut's too) has a frequency-dependent law (a
    table, a hydraulic or a Maxwell law): what a parameter on such a law changes (the
    statics and the constant-factor modes do not see it; the modes at their own frequency
    do)."""
    return any(law is not None for _, m in study_mounts(model) for law in m.frequency_dependent)


def unused(parameters: Sequence[Parameter], conns: Sequence[Connection], strut_names: Sequence[str]) -> list[Parameter]:
    """The parameters on a mount that the analysed system does not have (a strut's mounts
    under the simplified model, its simplified mount under the generic one)."""
    names = {connection_target(c, strut_names) for c in conns}
    return [p for p in parameters if p.mount is not None and p.mount not in names]
