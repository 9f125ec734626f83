"""A frequency response as ``pms frf`` and the report give it (``run_frf``: the operating
point's linearisation, the response to an ``Excitation`` and the modes there) and the results
read off it: the transmissibility, each mount's peak force, the damping used.  SI, except
``damping_summary`` (the file's units, for the output)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from pms_analytic.linear.excitation import Excitation, ground_displacements
from pms_analytic.linear.frf import (
    STRUCTURAL,
    Linearisation,
    Response,
    base_response,
    linearise,
    solve,
)
from pms_analytic.linear.modes import MASSLESS_STRUT_LIMIT, massless_strut_mass_matrix, operating_modes
from pms_analytic.model import units
from pms_analytic.model.model import Model, ModelError
from pms_analytic.statics.analysis import SolvedSystem


@dataclass(frozen=True)
class FrfRun:
    """A frequency response as the command reports it.

    Attributes:
        system: the solved system (the operating point's options).
        point: 'static' or the load case's name.
        excitation: the load.
        lin: the linearisation.
        response: the response.
        modes_Hz: the six undamped mode frequencies at the point (the powertrain's; massless
            struts condensed).
        stable: the operating point's tangent stiffness has no negative eigenvalue.
        notes: what the output must say besides (the struts' mass, ``strut_mass_notes``).
    """

    system: SolvedSystem
    point: str
    excitation: Excitation
    lin: Linearisation
    response: Response
    modes_Hz: tuple[float, ...]
    stable: bool
    notes: tuple[str, ...] = ()


def need_inertia(model: Model) -> None:
    """ModelError naming powertrain.inertia when the model has none (the mass matrix)."""
    if model.powertrain.inertia is None:
        raise ModelError(f"{model.source or model.name}: powertrain.inertia: not given; the frequency response needs "
                         "the powertrain's inertia ([Ixx, Iyy, Izz, Ixy, Ixz, Iyz], kg m^2)")


def run_frf(system: SolvedSystem, point: str | None, exc: Excitation, *, dynamic: bool = True,
            frequency_dependent: bool = True) -> FrfRun:
    """The frequency response of ``system`` at ``point`` (None: the dead weight's) to ``exc``
    (``frequency_dependent``: the mounts' tables, hydraulic and Maxwell laws where given); a
    base excitation (``exc.ground``) moves the body at the attachments (``frf.base_response``;
    ModelError naming a motion's mount that is not fixed to the body)."""
    lin = linearise(system, point, dynamic=dynamic, frequency_dependent=frequency_dependent)
    if getattr(exc, "ground", ()):  # a duck-typed excitation without it is a load at the CG
        try:
            u = ground_displacements(exc, lin.names, lin.on_ground)
        except ValueError as e:
            raise ModelError(f"{system.model.source or system.model.name}: --{exc.kind.replace('_', '-')}: {e}") from None
        response = base_response(lin, exc.frequencies_Hz, u)
    else:
        response = solve(lin, exc.frequencies_Hz, exc.load)
    m = operating_modes(system, [point], dynamic=dynamic)[0]
    notes = strut_mass_notes(system, point, lin, response, exc)
    return FrfRun(system, lin.point, exc, lin, response, tuple(m.frequencies_Hz), m.stable, tuple(notes))


def strut_mass_notes(system: SolvedSystem, point: str | None, lin: Linearisation, response: Response,
                     exc: Excitation) -> list[str]:
    """Where the file gives a strut a mass (kept as a body): one line per connection whose
    transmitted force with the struts massless (condensed, the paper's struts) differs from the
    massive answer by more than MASSLESS_STRUT_LIMIT of its largest amplitude in the band
    asked for, naming the frequency; [] otherwise."""
    if not any(s.mass is not None for s in system.model.struts) or system.assembly.strut != "generic":
        return []
    bare = solve(replace(lin, M=massless_strut_mass_matrix(system, point)), exc.frequencies_Hz, exc.load)
    out = []
    for c, name in enumerate(lin.names):
        heavy = np.linalg.norm(response.transmitted[:, c, :3], axis=1)
        diff = np.linalg.norm(response.transmitted[:, c, :3] - bare.transmitted[:, c, :3], axis=1)
        top = float(heavy.max()) if heavy.size else 0.0
        if top > 0 and float(diff.max()) > MASSLESS_STRUT_LIMIT * top:
            k = int(np.argmax(diff))
            out.append(f"mount '{name}': with the struts massless (the paper's model) its force would differ by "
                       f"{100 * diff[k] / top:.1f} % of its peak at {response.frequencies_Hz[k]:g} Hz (beyond "
                       f"{100 * MASSLESS_STRUT_LIMIT:g} %): the struts' mass is kept here")
    return out


def not_finite(run: FrfRun) -> str | None:
    """Where the response of ``run`` is not finite (NaN or inf: an undamped resonance hit
    exactly, or a load beyond double precision), in words; None when every number is."""
    r = run.response
    parts = [r.cg_translation, r.cg_rotation, r.transmitted.reshape(len(r.frequencies_Hz), -1)]
    good = np.all(np.isfinite(np.concatenate([np.abs(p).reshape(len(r.frequencies_Hz), -1) for p in parts], axis=1)),
                  axis=1) & np.isfinite(run.excitation.amplitude)
    if good.all():
        return None
    first = float(r.frequencies_Hz[int(np.argmin(good))])
    return (f"the frequency response is not finite (NaN or inf) at {int((~good).sum())} of {good.size} frequencies, "
            f"the first {first:g} Hz: an undamped resonance hit exactly, or a load beyond double precision")


def transmissibility(run: FrfRun) -> np.ndarray:
    """(nf, nc, 3) |transmitted force component| per unit excitation amplitude (N/N, or
    N/(N m) for a moment; a base excitation: N/mm, or N/(m/s^2)); NaN where the amplitude
    is 0."""
    a = run.excitation.amplitude
    safe = np.where(a > 0, a, np.nan)
    return np.abs(run.response.transmitted[:, :, :3]) / safe[:, None, None]


def damping_summary(lin: Linearisation) -> list[dict[str, Any]]:
    """Per connection the damping used, in the file's units (N s/mm, N m s/deg, or the loss
    factor)."""
    out = []
    for d in lin.damping:
        row: dict[str, Any] = {"name": d.name}
        for g, (key, conv, unit) in enumerate((("translational", units.MM, "N s/mm"), ("rotational", units.DEG, "N m s/deg"))):
            kind = d.kinds[g]
            if kind == STRUCTURAL:
                row[key] = {"kind": kind, "loss_factor": d.loss_factor[3 * g:3 * g + 3].tolist()}
            else:
                row[key] = {"kind": kind, "damping": (d.viscous[3 * g:3 * g + 3] * conv).tolist(), "unit": unit}
        out.append(row)
    return out


def damping_kind(lin: Linearisation) -> str:
    """'viscous', 'structural' or 'mixed' (viscous and structural groups)."""
    kinds = {("structural" if k == STRUCTURAL else "viscous") for d in lin.damping for k in d.kinds}
    return kinds.pop() if len(kinds) == 1 else "mixed"


def struts_text(run: FrfRun) -> str:
    """How the struts enter: massless bodies condensed at each frequency, or none."""
    if any(s.mass is not None for s in run.system.model.struts) and run.lin.n > 6:
        return "with the mass the file gives them as bodies (a strut without one massless), condensed exactly at each frequency"
    if run.lin.n > 6:
        return "massless, condensed exactly at each frequency"
    return "no strut body (the simplified model: one mount per strut)" if run.system.model.struts else "none"


def peaks(run: FrfRun) -> list[tuple[str, float, float, float]]:
    """Per mount (name, peak |F| (N, the vector's amplitude sqrt(|Fx|^2 + |Fy|^2 + |Fz|^2)),
    its frequency Hz, and |F| per unit excitation at the lowest frequency)."""
    F = np.linalg.norm(np.abs(run.response.transmitted[:, :, :3]), axis=2)
    out = []
    a0 = run.excitation.amplitude[0]
    for c, name in enumerate(run.lin.names):
        k = int(np.argmax(F[:, c]))
        out.append((name, float(F[k, c]), float(run.response.frequencies_Hz[k]), float(F[0, c] / a0) if a0 > 0 else math.nan))
    return out


def transmissibility_unit(exc: Excitation) -> str:
    """The unit of ``transmissibility`` for the excitation ``exc``: 'N/N', 'N/(N m)', 'N/mm',
    'N/(m/s^2)'."""
    return {"N": "N/N", "N m": "N/(N m)", "mm": "N/mm"}.get(exc.unit, f"N/({exc.unit})")


def motion_transmissibility(run: FrfRun) -> np.ndarray | None:
    """(nf, 3) a base excitation's CG translation amplitude over the body's (the largest
    motion's) displacement amplitude, along Xp, Yp, Zp (the classic transmissibility
    |X| / |Y| of a body shake); None for a load at the CG."""
    exc = run.excitation
    if not getattr(exc, "ground", ()):
        return None
    ref = exc.amplitude * units.MM if exc.kind == "base_displacement" else \
        exc.amplitude / (2.0 * np.pi * exc.frequencies_Hz) ** 2
    return np.abs(run.response.cg_translation) / ref[:, None]


def cg_response(response: Response) -> np.ndarray:
    """(nf, 6) the CG's complex amplitudes in the output's units: translation mm, rotation deg."""
    return np.concatenate([response.cg_translation / units.MM, response.cg_rotation / units.DEG], axis=1)
