"""Design requirements: travel, CG-displacement and force limits per load case, frequency
windows and a minimum decoupling per mode; each checked with its margin.

A requirement is a quantity, what it is of (a mount and a direction or component, a mode,
some load cases) and a lower and/or upper limit, in the field's units:

================================  ===============================================  =========
quantity                          what                                             unit
================================  ===============================================  =========
``mount_deflection_mm``           signed deflection of a mount along u, v or w     mm
                                  (total from the free mount, as ``pms solve``
                                  reports it): the snubber clearances
``mount_travel_mm``               \\|deflection\\| of a mount along u, v or w        mm
``mount_force_N``                 a mount's reaction (PCS) x, y, z or magnitude    N
``cg_translation_mm``             CG displacement x, y, z or magnitude             mm
``cg_rotation_deg``               CG rotation alpha, beta, gamma or magnitude      deg
``frequency_Hz``                  a mode's frequency at the dead-weight point      Hz
``decoupling_percent``            a mode's dominant kinetic-energy share there     %
================================  ===============================================  =========

The margin of a requirement is its distance to the nearest limit, positive inside:
``max - value`` and ``value - min``, the smaller of the two; its relative margin is that
divided by the limit's magnitude (so that margins of different units compare).  Over several
load cases the worst case governs.

The limits are read in those units and held in SI (m, rad, N, Hz, %) from then on: the
quantities they are checked on are SI (``CaseQuantities``), and so are a check's values and
margins (``Check``); the field's units are views (``Requirement.min_in_unit``,
``Check.value_in_unit``, ``Check.margin_in_unit``), through ``units`` (the one place that
converts).

A frequency window may also be given in engine speed (``EngineSpeed``): an engine order over
an rpm range, f = rpm / 60 x order (x a factor), with the mode kept outside, inside, below or
above it.  Its limits are held in Hz like any other; ``outside`` windows have the margin
``max(min - value, value - max)`` (positive outside the band).

Everything here is pure: the reader builds ``Requirement`` objects (``reader.py``, model
files; ``study.py``, study files) and ``evaluate`` works on arrays of results.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pms_analytic.model import units

__all__ = ["QUANTITIES", "MODE_QUANTITIES", "DIRECTIONS", "FORCE_COMPONENTS", "CG_COMPONENTS", "TABLES", "KEEP",
           "EngineSpeed", "Requirement", "CaseQuantities", "Check", "RowVerdict", "margin", "scale", "case_values",
           "applies", "mode_values", "check", "verdict", "on_mounts", "si_per_unit"]

#: quantity -> (unit, what it needs: 'mount' (+ direction u/v/w), 'mount-component',
#: 'component' (CG), 'mode')
QUANTITIES: dict[str, tuple[str, str]] = {
    "mount_deflection_mm": ("mm", "mount"),
    "mount_travel_mm": ("mm", "mount"),
    "mount_force_N": ("N", "mount-component"),
    "cg_translation_mm": ("mm", "component"),
    "cg_rotation_deg": ("deg", "component"),
    "frequency_Hz": ("Hz", "mode"),
    "decoupling_percent": ("%", "mode"),
}
#: the field's unit -> SI per that unit (what a limit is multiplied by at reading)
_SI_PER_UNIT = {"mm": units.MM, "deg": units.DEG, "N": 1.0, "Hz": 1.0, "%": 1.0}
MODE_QUANTITIES = ("frequency_Hz", "decoupling_percent")  #: per design, at the dead-weight point
DIRECTIONS = ("u", "v", "w")
FORCE_COMPONENTS = ("x", "y", "z", "magnitude")
CG_COMPONENTS = {"cg_translation_mm": ("x", "y", "z", "magnitude"),
                 "cg_rotation_deg": ("alpha", "beta", "gamma", "magnitude")}

#: the model file's [requirements] sub-tables -> the quantity each one limits
TABLES: dict[str, str] = {
    "travel": "mount_deflection_mm",
    "force": "mount_force_N",
    "cg": "cg_translation_mm",  # or cg_rotation_deg, by its component
    "frequency": "frequency_Hz",
    "decoupling": "decoupling_percent",
}

#: where an engine-speed window keeps a mode: out of the band, in it, below its lowest or
#: above its highest frequency
KEEP = ("outside", "inside", "below", "above")


def si_per_unit(quantity: str) -> float:
    """SI per field unit of a quantity (``units.MM`` for mm, ``units.DEG`` for deg, else 1)."""
    return _SI_PER_UNIT[QUANTITIES[quantity][0]]


@dataclass(frozen=True)
class EngineSpeed:
    """A frequency window given in engine speed: the engine order ``order`` over the speeds
    ``rpm_min``..``rpm_max`` (equal for one speed), f = rpm / 60 x order x factor, Hz.

    Attributes:
        order: the engine order (2 for the firing order of a four-cylinder four-stroke).
        rpm_min: the lowest engine speed, rpm.
        rpm_max: the highest engine speed, rpm (``rpm_min`` for one speed).
        keep: 'outside', 'inside', 'below' or 'above' the band (``KEEP``).
        factor: what the order's frequency is multiplied by (0.5: half of it).
        single: the speed was given as one number (the writer writes it so).
    """

    order: float
    rpm_min: float
    rpm_max: float
    keep: str = "outside"
    factor: float = 1.0
    single: bool = False

    @property
    def band_Hz(self) -> tuple[float, float]:
        """The band's lowest and highest frequency, Hz: rpm / 60 x order x factor
        (``units.order_frequency`` of the order x factor)."""
        k = self.order * self.factor
        return float(units.order_frequency(self.rpm_min, k)), float(units.order_frequency(self.rpm_max, k))

    @property
    def limits_Hz(self) -> tuple[float | None, float | None]:
        """(min, max) of the requirement, Hz: the band (outside, inside), its lowest
        frequency as the max (below), its highest as the min (above)."""
        lo, hi = self.band_Hz
        return {"outside": (lo, hi), "inside": (lo, hi), "below": (None, lo), "above": (hi, None)}[self.keep]

    def text(self) -> str:
        """'outside order 2 at 700-900 rpm' (with 'x 0.5' for a factor)."""
        rpm = f"{self.rpm_min:g}" if self.single else f"{self.rpm_min:g}-{self.rpm_max:g}"
        return (f"{self.keep} order {self.order:g}" + (f" x {self.factor:g}" if self.factor != 1.0 else "") +
                f" at {rpm} rpm")


@dataclass(frozen=True)
class Requirement:
    """One limit on one quantity.

    Attributes:
        quantity: a key of ``QUANTITIES``.
        label: where it was written and what it limits, for reports ('travel engine w').
        mount: the mount's reported name ('engine', 'torque_strut/mount1') or None.
        component: u/v/w for mount deflections; x/y/z/magnitude for forces and CG
            translation; alpha/beta/gamma/magnitude for CG rotation; None for modes.
        mode: 1..6 (ascending frequency) for the mode quantities, else None.
        cases: the load cases it applies to (None: every case).
        min: lower limit, SI (m, rad, N, Hz, %), or None.
        max: upper limit, SI, or None.
        outside: the value must lie outside [min, max] (an engine-speed band to keep out of).
        speed: the engine-speed window the frequency limits were given as, or None.
    """

    quantity: str
    label: str
    mount: str | None = None
    component: str | None = None
    mode: int | None = None
    cases: tuple[str, ...] | None = None
    min: float | None = None
    max: float | None = None
    outside: bool = False
    speed: EngineSpeed | None = None

    @property
    def unit(self) -> str:
        """The field's unit of the quantity (mm, deg, N, Hz, %), what it is shown in."""
        return QUANTITIES[self.quantity][0]

    @property
    def si_per_unit(self) -> float:
        """SI per field unit of the quantity (``units.MM``, ``units.DEG`` or 1)."""
        return si_per_unit(self.quantity)

    def in_unit(self, value_si: np.ndarray) -> np.ndarray:
        """SI values (an array) of the quantity in its field unit."""
        return np.asarray(value_si, dtype=float) / self.si_per_unit

    @property
    def min_in_unit(self) -> float | None:
        """``min`` in the field's unit, as it was read (``units.field_number``)."""
        return None if self.min is None else units.field_number(self.min, self.si_per_unit)

    @property
    def max_in_unit(self) -> float | None:
        """``max`` in the field's unit, as it was read."""
        return None if self.max is None else units.field_number(self.max, self.si_per_unit)

    @property
    def per_mode(self) -> bool:
        """True for a mode quantity (one value per design, not per load case)."""
        return self.quantity in MODE_QUANTITIES

    def limits_text(self) -> str:
        """'<= 9 mm', '>= 5 Hz', 'in [-12, 8] mm', 'outside [23.33, 30] Hz', in the field's unit."""
        lo, hi = self.min_in_unit, self.max_in_unit
        if lo is not None and hi is not None:
            return f"{'outside' if self.outside else 'in'} [{lo:g}, {hi:g}] {self.unit}"
        if hi is not None:
            return f"<= {hi:g} {self.unit}"
        return f">= {lo:g} {self.unit}"


def margin(req: Requirement, value: np.ndarray) -> np.ndarray:
    """The margin (same shape as ``value``, SI like it): the smaller of ``max - value`` and
    ``value - min``; for an ``outside`` band the larger of ``min - value`` and ``value -
    max`` (positive outside); NaN where the value is NaN (not computed)."""
    value = np.asarray(value, dtype=float)
    out = np.full(value.shape, np.inf)
    if req.outside and req.min is not None and req.max is not None:
        out = np.maximum(req.min - value, value - req.max)
    elif req.max is not None:
        out = np.minimum(out, req.max - value)
    if req.min is not None and not req.outside:
        out = np.minimum(out, value - req.min)
    return np.where(np.isnan(value), np.nan, out)


def scale(req: Requirement) -> float:
    """What a margin is divided by to make it relative: the largest |limit| (SI; 1 when every
    limit is 0)."""
    lims = [abs(v) for v in (req.min, req.max) if v is not None]
    big = max(lims) if lims else 1.0
    return big if big > 0 else 1.0


@dataclass(frozen=True)
class CaseQuantities:
    """What the per-case requirements are evaluated on, for D designs and K load cases, SI;
    the views ``cg_mm``, ``cg_deg`` and ``deflection_mm`` in the field's units.

    Attributes:
        cases: the K case names.
        mounts: the nc reported mount names.
        cg_m: (D, K, 3) CG translation, m.
        cg_rad: (D, K, 3) CG rotation, rad.
        deflection_m: (D, K, nc, 3) mount deflections u v w, m.
        force_N: (D, K, nc, 3) mount reactions (PCS), N.
        converged: (D, K) the case converged (a value that did not is NaN for the checks).
    """

    cases: tuple[str, ...]
    mounts: tuple[str, ...]
    cg_m: np.ndarray
    cg_rad: np.ndarray
    deflection_m: np.ndarray
    force_N: np.ndarray
    converged: np.ndarray

    @property
    def cg_mm(self) -> np.ndarray:
        """``cg_m`` in mm."""
        return units.mm(self.cg_m)

    @property
    def cg_deg(self) -> np.ndarray:
        """``cg_rad`` in deg."""
        return units.deg(self.cg_rad)

    @property
    def deflection_mm(self) -> np.ndarray:
        """``deflection_m`` in mm."""
        return units.mm(self.deflection_m)


def _component(values: np.ndarray, names: tuple[str, ...], component: str) -> np.ndarray:
    if component == "magnitude":
        return np.linalg.norm(values, axis=-1)
    return values[..., names.index(component)]


def case_values(req: Requirement, q: CaseQuantities) -> np.ndarray:
    """The quantity of a per-case requirement, (D, K), SI; NaN for a case that did
    not converge and for the cases it does not apply to.  KeyError naming the mount when the
    solved system has no such mount (e.g. a strut mount under the simplified strut model)."""
    if req.quantity in ("cg_translation_mm", "cg_rotation_deg"):
        src = q.cg_m if req.quantity == "cg_translation_mm" else q.cg_rad
        v = _component(src, CG_COMPONENTS[req.quantity], req.component or "magnitude")
    else:
        if req.mount not in q.mounts:
            raise KeyError(req.mount)
        c = q.mounts.index(req.mount)
        if req.quantity == "mount_force_N":
            v = _component(q.force_N[:, :, c], ("x", "y", "z"), req.component or "magnitude")
        else:
            v = q.deflection_m[:, :, c, DIRECTIONS.index(req.component)]
            if req.quantity == "mount_travel_mm":
                v = np.abs(v)
    v = np.where(q.converged, v, np.nan)
    if req.cases is not None:
        keep = np.array([c in req.cases for c in q.cases])
        v = np.where(keep[None, :], v, np.nan)
    return v


def applies(req: Requirement, cases: tuple[str, ...]) -> np.ndarray:
    """(K,) True for the cases a per-case requirement applies to."""
    return np.array([req.cases is None or c in req.cases for c in cases], dtype=bool)


def mode_values(req: Requirement, frequencies_Hz: np.ndarray, decoupling_percent: np.ndarray) -> np.ndarray:
    """The quantity of a mode requirement, (D,): the frequency (Hz) or decoupling (%) of its
    mode, from (D, 6) arrays (NaN where the modes were not computed)."""
    src = frequencies_Hz if req.quantity == "frequency_Hz" else decoupling_percent
    if req.mode is None:
        raise ValueError(f"{req.label}: not a mode requirement")
    return np.asarray(src, dtype=float)[:, req.mode - 1]


@dataclass(frozen=True)
class Check:
    """One requirement checked over D designs and K load cases.

    Attributes:
        requirement: what was checked.
        value: (D, K) per case (NaN where it does not apply or did not converge), or (D, 1)
            for a mode requirement; SI (m, rad, N, Hz, %).
        margin: (D, K) or (D, 1) margins, SI (NaN where not evaluated).
        applies: (K,) or (1,) where it applies.
    """

    requirement: Requirement
    value: np.ndarray
    margin: np.ndarray
    applies: np.ndarray

    @property
    def value_in_unit(self) -> np.ndarray:
        """``value`` in the requirement's field unit (mm, deg, N, Hz, %)."""
        return self.requirement.in_unit(self.value)

    @property
    def margin_in_unit(self) -> np.ndarray:
        """``margin`` in the requirement's field unit."""
        return self.requirement.in_unit(self.margin)

    @property
    def relative(self) -> np.ndarray:
        """The margins divided by the limit's magnitude (dimensionless)."""
        return self.margin / scale(self.requirement)

    @property
    def satisfied(self) -> np.ndarray:
        """(D, K) or (D, 1): True where it applies and holds; a value not computed (a case
        that did not converge) fails."""
        ok = self.margin >= 0.0
        return np.where(self.applies[None, :], ok, True)

    def worst(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per design: the governing (smallest) margin, the value there and the index of its
        case (0 for a mode requirement); a NaN margin (not converged) governs as -inf."""
        m = np.where(self.applies[None, :], self.margin, np.inf)
        m = np.where(np.isnan(m), -np.inf, m)
        k = np.argmin(m, axis=1)
        rows = np.arange(m.shape[0])
        return m[rows, k], self.value[rows, k], k


def check(reqs: tuple[Requirement, ...] | list[Requirement], q: CaseQuantities,
          frequencies_Hz: np.ndarray | None = None, decoupling_percent: np.ndarray | None = None) -> list[Check]:
    """Check every requirement; the mode ones need the (D, 6) frequencies and decoupling
    (NaN rows where a design's modes were not computed)."""
    out = []
    for r in reqs:
        if r.per_mode:
            if frequencies_Hz is None or decoupling_percent is None:
                raise ValueError(f"{r.label}: needs the modes")
            v = mode_values(r, frequencies_Hz, decoupling_percent)[:, None]
            out.append(Check(r, v, margin(r, v), np.ones(1, dtype=bool)))
        else:
            v = case_values(r, q)
            out.append(Check(r, v, margin(r, v), applies(r, q.cases)))
    return out


@dataclass(frozen=True)
class RowVerdict:
    """The requirements summed up per design and load case (what the sweep table carries).

    Attributes:
        governing: (D, K) label of the requirement with the smallest relative margin among
            those that apply to the case (the per-case ones and the design's mode ones); ''
            when none applies.
        margin: (D, K) its margin, in its own field unit (mm, deg, N, Hz, %: the sweep
            table's column; NaN when none applies).
        relative: (D, K) its relative margin.
        case_pass: (D, K) every requirement that applies to this case holds (and it
            converged).
        design_pass: (D,) every case of the design passes, and its mode requirements hold.
    """

    governing: np.ndarray
    margin: np.ndarray
    relative: np.ndarray
    case_pass: np.ndarray
    design_pass: np.ndarray


def verdict(checks: list[Check], converged: np.ndarray) -> RowVerdict:
    """Per design and case: the governing requirement, its margin and pass/fail; a case
    that did not converge (``converged`` (D, K) false) fails."""
    D, K = converged.shape
    labels = np.full((D, K), "", dtype=object)
    best_rel = np.full((D, K), np.inf)
    best_abs = np.full((D, K), np.nan)
    case_pass = np.array(converged, dtype=bool)
    for c in checks:
        rel = np.broadcast_to(c.relative, (D, K)) if c.requirement.per_mode else c.relative
        mar = np.broadcast_to(c.margin_in_unit, (D, K)) if c.requirement.per_mode else c.margin_in_unit
        app = np.broadcast_to(c.applies if c.requirement.per_mode else c.applies[None, :], (D, K))
        ok = np.broadcast_to(c.satisfied, (D, K))
        case_pass &= ok
        r = np.where(np.isnan(rel), -np.inf, rel)
        better = app & (r < best_rel)
        best_rel = np.where(better, r, best_rel)
        best_abs = np.where(better, mar, best_abs)
        labels[better] = c.requirement.label
    rel_out = np.where(np.isinf(best_rel) & (best_rel > 0), np.nan, best_rel)
    rel_out = np.where(np.isneginf(rel_out), np.nan, rel_out)
    return RowVerdict(labels, best_abs, rel_out, case_pass, np.asarray(case_pass.all(axis=1)))


def on_mounts(reqs: tuple[Requirement, ...] | list[Requirement],
              mounts: set[str] | frozenset[str]) -> tuple[tuple[Requirement, ...], tuple[Requirement, ...]]:
    """(the requirements that apply to a system with the mounts named ``mounts``, those on a
    mount it does not have): a strut's mounts under the simplified strut model (where the
    strut is one mount named after it), or its simplified mount under the generic one."""
    keep = tuple(r for r in reqs if r.mount is None or r.mount in mounts)
    return keep, tuple(r for r in reqs if r.mount is not None and r.mount not in mounts)
