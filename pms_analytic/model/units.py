"""The one place where the field's units meet the internal ones.

Files and outputs use the units of powertrain mounting: mm, deg, N, N m, N/mm, N m/deg,
kg, kg m^2, m/s^2.  Inside the package everything is SI (m, rad, N, N m, N/m, N m/rad),
so that no formula carries a conversion factor.  The model reader converts on the way in,
the result writers on the way out, and nothing else converts.
"""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np

Q = TypeVar("Q", float, np.ndarray)  #: a scalar or an array: the conversions keep its type

MM = 1.0e-3  #: metres per millimetre
DEG = math.pi / 180.0  #: radians per degree
N_PER_MM = 1.0 / MM  #: (N/m) per (N/mm)
NM_PER_DEG = 1.0 / DEG  #: (N m/rad) per (N m/deg)


def mm(value_m: Q) -> Q:
    """Metres (scalar or array) to millimetres."""
    return value_m / MM


def deg(value_rad: Q) -> Q:
    """Radians (scalar or array) to degrees."""
    return value_rad / DEG


def field_number(value_si: float, unit: float) -> float:
    """An SI number in the field's unit (``unit``: SI per field unit, e.g. ``MM``), chosen so
    that it converts back to exactly ``value_si`` (``result * unit == value_si``) whenever
    such a number lies within a few ulps of ``value_si / unit``: of those, the one with the
    shortest decimal form.  So a limit read as ``x`` mm (stored ``x * MM``) is shown and
    written as ``x`` again, and a file written from the SI number reads back bit for bit.
    A number with no exact preimage is ``value_si / unit``."""
    value_si, unit = float(value_si), float(unit)
    y = value_si / unit
    if unit == 1.0 or not math.isfinite(y):
        return y
    best: float | None = None
    z = y
    for _ in range(4):  # y and 3 ulps below
        if z * unit == value_si and (best is None or len(repr(z)) < len(repr(best))):
            best = z
        z = math.nextafter(z, -math.inf)
    z = math.nextafter(y, math.inf)
    for _ in range(3):  # 3 ulps above
        if z * unit == value_si and (best is None or len(repr(z)) < len(repr(best))):
            best = z
        z = math.nextafter(z, math.inf)
    return y if best is None else best


def order_frequency(rpm: float | np.ndarray, order: float) -> np.ndarray:
    """f = order * rpm / 60, Hz: the frequency of excitation order ``order`` (cycles per
    revolution) at engine speed ``rpm`` (rev/min; scalar or array): engine speeds as the field
    gives them, in the frequencies of the analysis."""
    return float(order) * np.asarray(rpm, dtype=float) / 60.0


def acceleration(value_g: Q, gravity: float) -> Q:
    """An acceleration in g (scalar or array) to m/s^2, with the model's ``gravity`` (m/s^2)
    as one g."""
    return value_g * gravity
