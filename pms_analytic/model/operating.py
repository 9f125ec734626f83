"""Each mount at an operating point, in the field's units: its spring forces along its own
axes and the tangent rate of each of its curves there (the stiffness an engineer reads off a
curve at the operating deflection, in place of a range or segment number), and the static
preload table (every mount at the dead weight).

Pure functions of a ``ModelResult``: the curves are the model's, under the result's options
(``model.connections``); the deflections are the result's totals (static + load).  The
tangent is the static one (no ``dynamic_factor``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from pms_analytic.model.curves import SpringLaw
from pms_analytic.model.model import connections
from pms_analytic.model.results import ModelResult, MountResult
from pms_analytic.model.units import DEG, MM, N_PER_MM, NM_PER_DEG

Vec6 = tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class MountAtPoint:
    """One mount at an operating point.

    Attributes:
        name: the mount's name (as in the result).
        deflection: total deflection along u, v, w (mm), then about u, v, w (deg).
        spring_force: the curves' force at those deflections: N along u, v, w, then N m
            about u, v, w (the spring's own axes, LCS).
        tangent: the curves' tangent rate there: N/mm along u, v, w, then N m/deg about
            u, v, w.
        force_N: reaction on the supported body, PCS, N (as the result gives it).
        moment_Nm: reaction couple, PCS, N m.
        index: the range (Table 1) or segment of each direction, and ``kinds`` which.
        kinds: 'range' or 'segment' per direction.
    """

    name: str
    deflection: Vec6
    spring_force: Vec6
    tangent: Vec6
    force_N: tuple[float, float, float]
    moment_Nm: tuple[float, float, float]
    index: tuple[int, ...]
    kinds: tuple[str, ...]


def mount_laws(res: ModelResult) -> dict[str, tuple[SpringLaw, ...]]:
    """The six spring laws (u v w, then about u v w) of every mount of ``res`` by name."""
    o = res.options
    return {c.name: (*c.mount.translational, *c.mount.rotational)
            for c in connections(res.model, o.strut, o.rotational_set)}


def at_point(res: ModelResult, mounts: Sequence[MountResult], laws: dict[str, tuple[SpringLaw, ...]] | None = None) -> list[MountAtPoint]:
    """``mounts`` (of the static result or of one case of ``res``) with their spring forces
    and tangent rates, from the curves of ``res.model`` under ``res.options`` (``laws``:
    ``mount_laws(res)`` when already at hand)."""
    curves = mount_laws(res) if laws is None else laws
    out = []
    for m in mounts:
        six = curves[m.name]
        x = [v * MM for v in m.deflection_mm] + [v * DEG for v in m.rotation_deg]
        force = tuple(float(six[k].force(x[k])) for k in range(6))
        rate = tuple(float(six[k].tangent(x[k])) / (N_PER_MM if k < 3 else NM_PER_DEG) for k in range(6))
        out.append(MountAtPoint(m.name, (*m.deflection_mm, *m.rotation_deg), force, rate,  # type: ignore[arg-type]
                                m.force_N, m.moment_Nm, (*m.range_translational, *m.range_rotational),
                                m.index_kind))
    return out


def preloads(res: ModelResult) -> list[MountAtPoint]:
    """The static (1 g) preload of every mount: each mount at the dead-weight equilibrium."""
    return at_point(res, res.static.mounts)
