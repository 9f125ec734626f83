"""The layout figure of a model (``pms layout``, and the validation report's layout figure):
the geometry gathered from the model, the torque roll and elastic axes at the dead weight,
and a load case's displaced pose, drawn by ``pms.plots.layout_views``.

The axes come from the modes at the dead weight (``pms_analytic.linear.modes``: static tangent
stiffness, struts massless); a model without ``powertrain.inertia`` or ``crank_axis`` has none
to draw, and the figure says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pms import plots
from pms_analytic.linear.modes import operating_modes
from pms_analytic.model.model import Model, connections
from pms_analytic.model.options import Options
from pms_analytic.statics.analysis import STATIC, SolvedSystem, analyse


@dataclass(frozen=True)
class LayoutFigure:
    """A drawn layout.

    Attributes:
        data: the image file's bytes (PNG or SVG).
        case: the load case drawn displaced, or None.
        scale: how many times the displacements are enlarged in the drawing (1 without a case).
        largest_mm: the largest displacement of a drawn point in that case, mm (0 without).
        axes_note: why the TRA and eTRA are not drawn ('' when they are).
    """

    data: bytes
    case: str | None
    scale: float
    largest_mm: float
    axes_note: str


def roll_axes(system: SolvedSystem) -> tuple[np.ndarray | None, np.ndarray | None, str]:
    """(TRA, eTRA, note) at the dead weight of a solved system: unit directions in PCS, or
    None with the reason in ``note``."""
    pt = system.model.powertrain
    if pt.crank_axis is None:
        return None, None, "no powertrain.crank_axis: TRA and eTRA not drawn"
    if pt.inertia is None:
        return None, None, "no powertrain.inertia: TRA and eTRA not drawn"
    tra = operating_modes(system, [STATIC], dynamic=False)[0].tra
    assert tra is not None  # a crank axis gives one
    return np.array(tra.direction), np.array(tra.etra_direction), ""


def strut_lines(model: Model, strut: str) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(name, P1, P2) per strut body in PCS, m (none for the simplified strut model, whose
    struts are single mounts fixed to the body)."""
    cg = model.powertrain.cg
    return [(s.name, s.mount1.position - cg, s.mount2.position - cg) for s in model.struts] if strut == "generic" \
        else []


def layout_figure(model: Model, options: Options | None = None, case: str | None = None, *, fmt: str = "png",
                  title: str | None = None, system: SolvedSystem | None = None) -> LayoutFigure:
    """Draw the layout of ``model`` under ``options`` (the strut model and rotational set
    decide the connections), with load case ``case`` displaced (scaled by
    ``plots.layout_scale``) when given.  ``system``: the model already solved under these
    options (with ``case`` among its cases), else solved here.  ModelError for an unknown case."""
    options = options or Options()
    if system is None:
        system = analyse(model, [case] if case else [], options=options)
    o = system.options
    conns = connections(model, o.strut, o.rotational or "all")  # analyse resolves rotational
    struts = strut_lines(model, o.strut)
    tra, etra, note = roll_axes(system)
    poses, scale, largest = None, 1.0, 0.0
    if case is not None:
        poses = system.solution(case).reshape(-1, 6)
        scale = plots.layout_scale(conns, struts, poses)
        largest = plots.layout_displacements(conns, struts, poses) * 1e3
    said = f"{model.name}: kinematics {o.kinematics}, strut {o.strut}, rotational {o.rotational}"
    data = plots.layout_views(conns, struts, tra, etra, title or f"Layout: {said}", axes_note=note, case=case,
                              poses=poses, scale=scale, fmt=fmt)
    return LayoutFigure(data, case, scale, largest, note)
