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


def acceleration(value_g: Q, gravity: float) -> Q:
    """An acceleration in g (scalar or array) to m/s^2, with the model's ``gravity`` (m/s^2)
    as one g."""
    return value_g * gravity
