"""Frequency-dependent mount stiffness: K*(w) of one mount direction (docs/vibration.md
section 8, docs/model-format.md "Dynamic mounts").

A rubber mount stiffens with frequency and its loss angle changes; a hydraulic mount has a
notch and a peak around its inertia track's resonance.  Each law here gives the complex
dynamic stiffness K*(w) of one direction of one mount (SI: N/m or N m/rad; w in rad/s), the
quantity a rig measures: a force Re(K* e e^{i w t}) for a deflection Re(e e^{i w t}).

- ``DynamicTable``: a rig's table of storage stiffness K'(f) and loss angle delta(f) (one
  curve per excitation amplitude, optionally): K* = K'(f) (1 + i tan delta(f)), each of K'
  and delta interpolated by a monotone cubic (PCHIP) in log f.  Outside the measured band
  the end values are held and the frequency is flagged ``extrapolated``.  The table is the
  whole mount at its operating point: it replaces the tangent.
- ``Hydraulic``: the linear lumped model of a hydraulic mount with an inertia track (Flower
  1985; Singh, Kim & Ravindra 1992): k1 (the upper chamber's bulge stiffness) in series with
  the fluid column (effective mass m_f, damping c_f) on the lower chamber's stiffness k2.  With
  D(w) = k2 + i w c_f - w^2 m_f the fluid path is k1 D / (D + k1); the static curve already is
  the whole mount (k1 k2 / (k1 + k2) of the fluid path at 0 Hz included), so the element adds

      K_h(w) = k1 D / (D + k1) - k1 k2 / (k1 + k2) + i w c_r

  to the static tangent (K_h(0) = 0; w -> inf with the track blocked: k1 - k1 k2/(k1 + k2)
  = k1^2 / (k1 + k2), plus i w c_r).  That is the force on the powertrain's side per unit
  deflection (``value``, what the equations of motion need); the force on the body, the
  ground side of the fluid path (``transfer``), lacks the fluid's inertia force.  Undamped, the fluid path's stiffness is zero (a notch)
  at w^2 = k2 / m_f and infinite (a peak) at w^2 = (k1 + k2) / m_f.
- ``Maxwell``: a generalised Maxwell series (springs k_i in series with dashpots of time
  constant tau_i, in parallel): k0 + sum_i k_i i w tau_i / (1 + i w tau_i); k0 is the static
  tangent unless the file gives it (a fitted table, ``pms fit-dynamic``).

``fit_maxwell`` fits a Maxwell series to a table (non-negative k_i, the time constants
refined by least squares).  Pure functions and frozen data; scipy is imported only when a
table is evaluated or fitted (``pms solve`` reads these models without it).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

#: the directions of a mount, in the order of ``Mount.frequency_dependent``
DIRECTIONS: tuple[str, ...] = ("u", "v", "w", "ru", "rv", "rw")
TABLE, HYDRAULIC, MAXWELL = "table", "hydraulic", "maxwell"  #: the kinds of law


@dataclass(frozen=True)
class DynamicValue:
    """K*(w) of one law at some frequencies.

    Attributes:
        stiffness: (nf,) complex K*, N/m or N m/rad.
        extrapolated: (nf,) True where the frequency lies outside a table's measured band (the
            end value held); always False for the closed-form laws.
    """

    stiffness: np.ndarray
    extrapolated: np.ndarray


@dataclass(frozen=True, eq=False)
class TableCurve:
    """One measured curve of a dynamic stiffness table (SI); equal only to itself (arrays).

    Attributes:
        frequency_Hz: (n,) strictly increasing, > 0.
        storage: (n,) K', N/m or N m/rad, > 0.
        loss_angle: (n,) delta, rad, in [0, pi/2).
        amplitude: the excitation amplitude of the curve, m or rad (None: the table has none).
    """

    frequency_Hz: np.ndarray
    storage: np.ndarray
    loss_angle: np.ndarray
    amplitude: float | None = None

    @cached_property
    def _interpolants(self) -> tuple[Any, Any]:
        from scipy.interpolate import PchipInterpolator

        x = np.log(self.frequency_Hz)
        return PchipInterpolator(x, self.storage), PchipInterpolator(x, self.loss_angle)

    def evaluate(self, f_hz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(K', delta, extrapolated) at the frequencies ``f_hz`` (Hz, >= 0): PCHIP in log f
        inside the band, the end values held (and flagged) outside it."""
        f = np.asarray(f_hz, dtype=float).reshape(-1)
        lo, hi = float(self.frequency_Hz[0]), float(self.frequency_Hz[-1])
        outside = (f < lo) | (f > hi)
        x = np.log(np.clip(f, lo, hi))
        ks, kd = self._interpolants
        return ks(x), kd(x), outside


@dataclass(frozen=True)
class DynamicTable:
    """A rig's dynamic stiffness table of one mount direction.

    Attributes:
        curves: one curve per amplitude, amplitudes increasing (one curve with amplitude None
            when the table has no amplitude column).
        amplitude: the amplitude the table is evaluated at, m or rad (None without an
            amplitude column): on a curve's amplitude that curve; between two, K' and delta
            interpolated linearly in amplitude at each frequency.
        source: the table's ``file`` as the model file wrote it ('' for inline ``points``).
        rotational: True for a rotational direction (N m/rad, amplitudes in rad).
    """

    curves: tuple[TableCurve, ...]
    amplitude: float | None = None
    source: str = ""
    rotational: bool = False
    kind: str = field(default=TABLE, init=False)

    @property
    def band_Hz(self) -> tuple[float, float]:
        """(lowest, highest) frequency measured on the curves used, Hz."""
        used = self._used()
        return (max(float(c.frequency_Hz[0]) for c, _ in used), min(float(c.frequency_Hz[-1]) for c, _ in used))

    def _used(self) -> list[tuple[TableCurve, float]]:
        """The curves the table is evaluated on, with their weights."""
        if len(self.curves) == 1 or self.amplitude is None:
            return [(self.curves[0], 1.0)]
        amps = [float(c.amplitude) for c in self.curves if c.amplitude is not None]
        a = float(self.amplitude)
        j = int(np.searchsorted(amps, a))
        if j < len(amps) and amps[j] == a:
            return [(self.curves[j], 1.0)]
        j = min(max(j, 1), len(amps) - 1)
        t = (a - amps[j - 1]) / (amps[j] - amps[j - 1])
        return [(self.curves[j - 1], 1.0 - t), (self.curves[j], t)]

    def storage_and_loss(self, f_hz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(K', delta (rad), extrapolated) at ``f_hz`` (Hz)."""
        f = np.asarray(f_hz, dtype=float).reshape(-1)
        ks = np.zeros(f.size)
        kd = np.zeros(f.size)
        out = np.zeros(f.size, dtype=bool)
        for curve, weight in self._used():
            s, d, o = curve.evaluate(f)
            ks += weight * s
            kd += weight * d
            out |= o
        return ks, kd, out

    def value(self, omega: np.ndarray, tangent: float = 0.0) -> DynamicValue:
        """K*(w) = K'(f) (1 + i tan delta(f)) at ``omega`` (rad/s); ``tangent`` is not used
        (the table is the whole mount)."""
        f = np.asarray(omega, dtype=float).reshape(-1) / (2.0 * math.pi)
        ks, kd, out = self.storage_and_loss(f)
        return DynamicValue(ks * (1.0 + 1j * np.tan(kd)), out)

    def transfer(self, omega: np.ndarray, tangent: float = 0.0) -> np.ndarray:
        """The force on the body per unit deflection: ``value`` (a rig's table is the force at
        its fixed base)."""
        return self.value(omega, tangent).stiffness

    def describe(self) -> str:
        """In words, for the output."""
        unit = "deg" if self.rotational else "mm"
        conv = 180.0 / math.pi if self.rotational else 1e3
        lo, hi = self.band_Hz
        amp = f", amplitude {self.amplitude * conv:g} {unit}" if self.amplitude is not None else ""
        return f"table {self.source or '(points)'} ({lo:g}-{hi:g} Hz{amp})"


@dataclass(frozen=True)
class Hydraulic:
    """The lumped hydraulic mount (SI): see the module docstring.

    Attributes:
        k1: upper-chamber bulge stiffness, N/m (> 0).
        k2: lower-chamber stiffness, N/m (> 0).
        fluid_mass: effective fluid mass of the inertia track, kg (> 0).
        fluid_damping: the track's damping c_f, N s/m (>= 0).
        rubber_damping: the main rubber's damping c_r, N s/m (>= 0).
    """

    k1: float
    k2: float
    fluid_mass: float
    fluid_damping: float = 0.0
    rubber_damping: float = 0.0
    kind: str = field(default=HYDRAULIC, init=False)

    def element(self, omega: np.ndarray) -> np.ndarray:
        """K_h(w), N/m (complex), at ``omega`` (rad/s)."""
        w = np.asarray(omega, dtype=float).reshape(-1)
        k1, k2 = self.k1, self.k2
        D = k2 + 1j * w * self.fluid_damping - w * w * self.fluid_mass
        with np.errstate(divide="ignore", invalid="ignore"):
            path = k1 * D / (D + k1)
        return path - k1 * k2 / (k1 + k2) + 1j * w * self.rubber_damping

    def value(self, omega: np.ndarray, tangent: float = 0.0) -> DynamicValue:
        """K*(w) = ``tangent`` (the static curve's slope at the operating point, N/m) + K_h(w)."""
        k = tangent + self.element(omega)
        return DynamicValue(k, np.zeros(k.shape, dtype=bool))

    def transfer(self, omega: np.ndarray, tangent: float = 0.0) -> np.ndarray:
        """The force on the body (the ground side) per unit deflection, N/m: the main rubber's
        ``tangent`` - k1 k2 / (k1 + k2) + i w c_r plus the fluid path's ground side,
        k1 (k2 + i w c_f) / (D + k1); it differs from ``value`` (the force on the powertrain's
        side) by the fluid's inertia force m_f w^2 k1 / (D + k1)."""
        w = np.asarray(omega, dtype=float).reshape(-1)
        k1, k2 = self.k1, self.k2
        D = k2 + 1j * w * self.fluid_damping - w * w * self.fluid_mass
        with np.errstate(divide="ignore", invalid="ignore"):
            ground = k1 * (k2 + 1j * w * self.fluid_damping) / (D + k1)
        return tangent - k1 * k2 / (k1 + k2) + 1j * w * self.rubber_damping + ground

    @property
    def notch_Hz(self) -> float:
        """The undamped notch sqrt(k2 / m_f) / (2 pi), Hz."""
        return math.sqrt(self.k2 / self.fluid_mass) / (2 * math.pi)

    @property
    def peak_Hz(self) -> float:
        """The undamped peak sqrt((k1 + k2) / m_f) / (2 pi), Hz."""
        return math.sqrt((self.k1 + self.k2) / self.fluid_mass) / (2 * math.pi)

    def describe(self) -> str:
        """In words, for the output."""
        return f"hydraulic (notch {self.notch_Hz:.4g} Hz, peak {self.peak_Hz:.4g} Hz undamped)"


@dataclass(frozen=True)
class Maxwell:
    """A generalised Maxwell series (SI): k0 + sum_i k_i i w tau_i / (1 + i w tau_i).

    Attributes:
        branches: ((k_i N/m or N m/rad, tau_i s), ...), k_i >= 0, tau_i > 0.
        k0: the stiffness at 0 Hz, N/m or N m/rad; None: the static tangent.
    """

    branches: tuple[tuple[float, float], ...]
    k0: float | None = None
    kind: str = field(default=MAXWELL, init=False)

    def series(self, omega: np.ndarray) -> np.ndarray:
        """sum_i k_i i w tau_i / (1 + i w tau_i) at ``omega`` (rad/s), complex."""
        w = np.asarray(omega, dtype=float).reshape(-1, 1)
        k = np.array([b[0] for b in self.branches], dtype=float)
        tau = np.array([b[1] for b in self.branches], dtype=float)
        iwt = 1j * w * tau[None, :]
        return (k[None, :] * iwt / (1.0 + iwt)).sum(axis=1)

    def value(self, omega: np.ndarray, tangent: float = 0.0) -> DynamicValue:
        """K*(w) = (k0, or ``tangent`` when k0 is None) + the series."""
        base = self.k0 if self.k0 is not None else tangent
        k = base + self.series(omega)
        return DynamicValue(k, np.zeros(k.shape, dtype=bool))

    def transfer(self, omega: np.ndarray, tangent: float = 0.0) -> np.ndarray:
        """The force on the body per unit deflection: ``value`` (massless branches)."""
        return self.value(omega, tangent).stiffness

    def describe(self) -> str:
        """In words, for the output."""
        return f"maxwell ({len(self.branches)} branches" + (", k0 given)" if self.k0 is not None else ")")


DynamicLaw = DynamicTable | Hydraulic | Maxwell  #: the laws of one direction


# -- the table's text -------------------------------------------------------------------------

class TableDataError(ValueError):
    """A problem in a dynamic stiffness table; the message names the row ('line 4: ...')."""


#: header names of the columns (lower case), and which column each is
COLUMNS: dict[str, str] = {"frequency_hz": "frequency", "stiffness": "stiffness", "storage_stiffness": "stiffness",
                           "loss_angle_deg": "loss_angle", "amplitude_mm": "amplitude", "amplitude_deg": "amplitude"}
ORDER = ("frequency", "stiffness", "loss_angle", "amplitude")  #: the columns of a table without a header


@dataclass(frozen=True)
class TableRow:
    """One row of a table in the file's units (Hz, N/mm or N m/deg, deg, mm or deg).

    Attributes:
        frequency: Hz.
        stiffness: K', N/mm or N m/deg.
        loss_angle: delta, deg.
        amplitude: mm or deg, or None (no amplitude column).
        where: 'line 4' or 'points[3]'.
    """

    frequency: float
    stiffness: float
    loss_angle: float
    amplitude: float | None
    where: str


def parse_table(text: str) -> list[TableRow]:
    """The rows of a dynamic stiffness CSV ``text``: ``#`` comments, blank lines skipped, an
    optional header naming the columns (``frequency_Hz``, ``stiffness``, ``loss_angle_deg``,
    optionally ``amplitude_mm`` or ``amplitude_deg``, in any order), then rows of 3 (or 4:
    with the amplitude) numbers, separated as a curve file (``;``, a tab or a comma; a
    decimal comma with the first two).  Without a header the columns are in that order.
    TableDataError naming the line on a bad row."""
    from pms_analytic.model.measured import (
        CurveDataError,
        _is_number,
        _number,
        _separator,
    )

    rows: list[TableRow] = []
    columns: list[str] | None = None
    first = True
    sep = None
    for number, line in enumerate(text.lstrip("\ufeff").splitlines(), start=1):
        body = line.split("#", 1)[0].strip()
        if not body:
            continue
        where = f"line {number}"
        if first and not any(_is_number(f) for f in body.replace(";", ",").replace("\t", ",").split(",")):
            first = False
            sep = _separator(body)
            names = [n.strip().lower() for n in body.split(sep)]
            unknown = [n for n in names if n not in COLUMNS]
            if unknown:
                raise TableDataError(f"{where}: unknown column {unknown[0][:30]!r} in the header (columns: "
                                     "frequency_Hz, stiffness, loss_angle_deg and optionally amplitude_mm or "
                                     "amplitude_deg)")
            columns = [COLUMNS[n] for n in names]
            missing = [c for c in ORDER[:3] if c not in columns]
            if missing or len(set(columns)) != len(columns):
                raise TableDataError(f"{where}: the header must name frequency_Hz, stiffness and loss_angle_deg once "
                                     "each (and optionally one amplitude column)")
            continue
        first = False
        sep = sep or _separator(body)
        fields = body.split(sep)
        cols = columns or list(ORDER[:len(fields)])
        if len(fields) != len(cols) or len(fields) not in (3, 4):
            want = len(columns) if columns else "3 or 4"
            raise TableDataError(f"{where}: expected {want} columns (frequency_Hz, stiffness, loss_angle_deg"
                                 f"{', amplitude' if not columns or 'amplitude' in cols else ''}) separated by "
                                 f"{sep!r}, found {len(fields)} ({len(body)} characters)")
        comma = sep != ","
        try:
            vals = {c: _number(v, where, c.replace("_", " "), comma) for c, v in zip(cols, fields)}
        except CurveDataError as exc:
            raise TableDataError(str(exc)) from None
        rows.append(TableRow(vals["frequency"], vals["stiffness"], vals["loss_angle"], vals.get("amplitude"), where))
    if not rows:
        raise TableDataError("no data rows (an empty file, or only comments and a header)")
    return rows


def rows_from_points(points: Sequence[Sequence[float]]) -> list[TableRow]:
    """Inline ``points`` [[f, K', delta], ...] or [[f, K', delta, amplitude], ...] as rows."""
    return [TableRow(float(p[0]), float(p[1]), float(p[2]), float(p[3]) if len(p) > 3 else None, f"points[{i}]")
            for i, p in enumerate(points)]


MAX_LOSS_ANGLE_DEG = 89.0  #: a loss angle at or above this is refused (tan delta beyond 57)


def table_curves(rows: Sequence[TableRow]) -> list[list[TableRow]]:
    """The rows grouped into curves, one per amplitude (in increasing amplitude; one group
    without an amplitude column), each checked: at least two rows, frequencies > 0 and
    strictly increasing, stiffness > 0, loss angle in [0, MAX_LOSS_ANGLE_DEG) deg, amplitude
    > 0.  TableDataError naming the row."""
    with_amp = [r.amplitude is not None for r in rows]
    if any(with_amp) and not all(with_amp):
        r = rows[with_amp.index(False)]
        raise TableDataError(f"{r.where}: has no amplitude while other rows do")
    groups: dict[float | None, list[TableRow]] = {}
    for r in rows:
        if not r.frequency > 0:
            raise TableDataError(f"{r.where}: the frequency {r.frequency:g} Hz must be above 0 (a table is "
                                 "interpolated in log f)")
        if not r.stiffness > 0:
            raise TableDataError(f"{r.where}: the storage stiffness {r.stiffness:g} must be positive")
        if not 0 <= r.loss_angle < MAX_LOSS_ANGLE_DEG:
            raise TableDataError(f"{r.where}: the loss angle {r.loss_angle:g} deg must be at least 0 and below "
                                 f"{MAX_LOSS_ANGLE_DEG:g} deg")
        if r.amplitude is not None and not r.amplitude > 0:
            raise TableDataError(f"{r.where}: the amplitude {r.amplitude:g} must be positive")
        groups.setdefault(r.amplitude, []).append(r)
    out = []
    for amp in sorted(groups, key=lambda a: -1.0 if a is None else a):
        g = groups[amp]
        label = f" of amplitude {amp:g}" if amp is not None else ""
        if len(g) < 2:
            raise TableDataError(f"{g[0].where}: the curve{label} needs at least two frequencies, found 1")
        for lower, upper in itertools.pairwise(g):
            if not upper.frequency > lower.frequency:
                raise TableDataError(f"{upper.where}: the frequency {upper.frequency:g} Hz does not increase "
                                     f"(after {lower.frequency:g} Hz, {lower.where}){label}: list each curve's "
                                     "frequencies in increasing order")
        out.append(g)
    return out


# -- fitting a Maxwell series to a table ------------------------------------------------------

@dataclass(frozen=True)
class MaxwellFit:
    """A Maxwell series fitted to a table (``fit_maxwell``), SI.

    Attributes:
        law: the fitted series (its k0 the fitted stiffness at 0 Hz).
        frequency_Hz: (n,) the table's frequencies.
        measured: (n,) K* of the table, complex.
        fitted: (n,) K* of the fit, complex.
    """

    law: Maxwell
    frequency_Hz: np.ndarray
    measured: np.ndarray
    fitted: np.ndarray

    @property
    def relative_error(self) -> np.ndarray:
        """(n,) |K*_fit - K*_table| / |K*_table| per frequency."""
        return np.abs(self.fitted - self.measured) / np.abs(self.measured)


def _nnls_fit(w: np.ndarray, K: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(coefficients [k0, k_1..k_n] >= 0, weighted residual) of the best fit of K at w with
    the time constants ``tau``, every frequency weighted by 1 / |K|."""
    from scipy.optimize import nnls

    iwt = 1j * w[:, None] * tau[None, :]
    basis = np.concatenate([np.ones((w.size, 1)), iwt / (1.0 + iwt)], axis=1) / np.abs(K)[:, None]
    A = np.concatenate([basis.real, basis.imag])
    b = np.concatenate([(K / np.abs(K)).real, (K / np.abs(K)).imag])
    x, _ = nnls(A, b)
    return x, A @ x - b


def fit_maxwell(frequency_hz: Sequence[float] | np.ndarray, measured: Sequence[complex] | np.ndarray,
                branches: int) -> MaxwellFit:
    """Fit k0 + sum_i k_i i w tau_i / (1 + i w tau_i), ``branches`` terms, to the complex
    stiffness ``measured`` (SI) at ``frequency_hz`` (> 0): every frequency's relative error
    weighted alike; the k_i >= 0 by non-negative least squares (scipy.optimize.nnls) for given
    time constants, the time constants (log-spaced over the band to start: tau = 1 / w from the
    highest to the lowest frequency) refined by least squares on log tau (variable
    projection).  A branch the data does not need gets k_i = 0."""
    from scipy.optimize import least_squares

    f = np.asarray(frequency_hz, dtype=float).reshape(-1)
    K = np.asarray(measured, dtype=complex).reshape(-1)
    w = 2.0 * math.pi * f
    n = int(branches)
    if n < 1:
        raise ValueError("branches must be at least 1")
    log_tau0 = np.linspace(math.log(1.0 / w.max()), math.log(1.0 / w.min()), n) if n > 1 else \
        np.array([-math.log(math.sqrt(w.max() * w.min()))])

    def residual(log_tau: np.ndarray) -> np.ndarray:
        return _nnls_fit(w, K, np.exp(log_tau))[1]

    span = math.log(w.max() / w.min()) + 2 * math.log(10.0)
    lo = math.log(1.0 / w.max()) - math.log(10.0)
    sol = least_squares(residual, log_tau0, bounds=(np.full(n, lo), np.full(n, lo + span)), x_scale=1.0,
                        xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=400 * n)
    tau = np.exp(sol.x)
    coef, _ = _nnls_fit(w, K, tau)
    order = np.argsort(tau)
    law = Maxwell(tuple((float(coef[1 + i]), float(tau[i])) for i in order), float(coef[0]))
    return MaxwellFit(law, f, K, law.value(w).stiffness)
