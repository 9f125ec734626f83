"""Mount characteristic curves: piecewise-linear force-deflection laws (eq 3, Table 1).

A curve is stored as breakpoints x_1 < ... < x_n and, for each of the n + 1 segments, the
line F = k x + D that holds there.  The paper's five-range law (tuning points a < b < c < d,
stiffnesses k1..k5) is the case n = 4; a direction given as ``linear`` has no breakpoint;
a tabulated curve (deflection, force) points has one breakpoint per inner point.  A curve
passes through the origin.

Segments are half-open on the left, as in Table 1: range 1 is (-inf, a], range 2 (a, b],
range 3 (b, c], range 4 (c, d], range 5 (d, +inf).  The range index reported for a five-range
curve is that of Table 1 (1..5); a linear curve reports 3 (the linear range); a tabulated
curve reports its segment number, 1 for the segment left of the first point.

Units are whatever the caller built the curve in; inside the package they are SI (the model
reader converts).  ``Curve.evaluate`` is plain Python (fast for one value, and usable from a
MuJoCo callback); ``CurveSet`` evaluates many curves at once with numpy.
"""

from __future__ import annotations

from bisect import bisect_left
from dataclasses import dataclass
from typing import Sequence

import numpy as np


@dataclass(frozen=True)
class Curve:
    """A continuous piecewise-linear spring law F(x) = k_j x + D_j on segment j.

    Attributes:
        breakpoints: segment boundaries x_1 < ... < x_n (deflection units).
        slopes: k_j of the n + 1 segments (force per deflection).
        intercepts: D_j of the n + 1 segments (force).
        range_base: range index of the first segment (1; 3 for a linear curve).
    """

    breakpoints: tuple[float, ...]
    slopes: tuple[float, ...]
    intercepts: tuple[float, ...]
    range_base: int = 1

    def evaluate(self, x: float) -> tuple[float, float, int]:
        """Force, slope and range index at deflection ``x`` (Table 1)."""
        j = bisect_left(self.breakpoints, x)  # number of breakpoints strictly below x
        k = self.slopes[j]
        return k * x + self.intercepts[j], k, j + self.range_base

    def force(self, x: float) -> float:
        """Force at deflection ``x``."""
        j = bisect_left(self.breakpoints, x)
        return self.slopes[j] * x + self.intercepts[j]

    @property
    def origin_slope(self) -> float:
        """Slope of the segment that holds x = 0 (k3 of a five-range curve)."""
        return self.slopes[bisect_left(self.breakpoints, 0.0)]

    @property
    def is_zero(self) -> bool:
        """True when the curve carries no force anywhere."""
        return all(k == 0.0 for k in self.slopes)

    def scaled(self, x_scale: float, f_scale: float) -> "Curve":
        """The same law with deflections multiplied by ``x_scale`` and forces by ``f_scale``
        (a change of units)."""
        return Curve(
            tuple(b * x_scale for b in self.breakpoints),
            tuple(k * f_scale / x_scale for k in self.slopes),
            tuple(d * f_scale for d in self.intercepts),
            self.range_base,
        )


def five_range(stiffness: Sequence[float], tuning: Sequence[float]) -> Curve:
    """The paper's five-range curve (eq 3, Table 1).

    Args:
        stiffness: k1..k5 (force per deflection).
        tuning: a, b, c, d with a < b <= 0 <= c < d (deflection, from the free mount).
    """
    k1, k2, k3, k4, k5 = (float(k) for k in stiffness)
    a, b, c, d = (float(t) for t in tuning)
    # Table 1, the D column, range by range.
    intercepts = (
        -k1 * a + k2 * (a - b) + k3 * b,
        -k2 * b + k3 * b,
        0.0,
        k3 * c - k4 * c,
        k3 * c - k4 * c + k4 * d - k5 * d,
    )
    return Curve((a, b, c, d), (k1, k2, k3, k4, k5), intercepts, 1)


def linear(stiffness: float) -> Curve:
    """A linear spring F = k x; reports range 3."""
    return Curve((), (float(stiffness),), (0.0,), 3)


ZERO = linear(0.0)  #: a direction with no stiffness


def tabulated(points: Sequence[Sequence[float]]) -> Curve:
    """A curve through measured (deflection, force) points, extended linearly past the ends.

    A point on a straight line between its neighbours is not a breakpoint: collinear
    segments are merged, so the segments (and range numbers) are those where the slope
    changes.  The deflections must increase strictly and the curve must pass through the
    origin (the reader checks both before calling)."""
    x = [float(p[0]) for p in points]
    f = [float(p[1]) for p in points]
    inner = [(f[i + 1] - f[i]) / (x[i + 1] - x[i]) for i in range(len(x) - 1)]
    breaks, slopes, intercepts = [], [inner[0]], [f[0] - inner[0] * x[0]]
    for i in range(1, len(x) - 1):  # the point x[i] between segments i - 1 and i
        k = inner[i]
        if abs(k - slopes[-1]) <= 1e-12 * max(abs(k), abs(slopes[-1]), 1e-300):
            continue
        breaks.append(x[i])
        slopes.append(k)
        intercepts.append(f[i] - k * x[i])
    return Curve(tuple(breaks), tuple(slopes), tuple(intercepts), 1)


class CurveSet:
    """Many curves evaluated together: row i of every array belongs to curve i."""

    def __init__(self, curves: Sequence[Curve]):
        n = len(curves)
        m = max((len(c.breakpoints) for c in curves), default=0)
        self.breakpoints = np.full((n, m), np.inf)
        self.slopes = np.zeros((n, m + 1))
        self.intercepts = np.zeros((n, m + 1))
        self.range_base = np.array([c.range_base for c in curves], dtype=int)
        for i, c in enumerate(curves):
            nb = len(c.breakpoints)
            self.breakpoints[i, :nb] = c.breakpoints
            self.slopes[i, : nb + 1] = c.slopes
            self.intercepts[i, : nb + 1] = c.intercepts
        self._rows = np.arange(n)
        self.origin_slopes = np.array([c.origin_slope for c in curves])

    def segments(self, x: np.ndarray) -> np.ndarray:
        """Segment index (0-based) of each deflection; x is (n,) or a batch (..., n)."""
        return np.count_nonzero(x[..., None] > self.breakpoints, axis=-1)

    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Forces, slopes and range indices (Table 1) of all curves at deflections x (..., n)."""
        j = self.segments(x)
        k = self.slopes[self._rows, j]
        return k * x + self.intercepts[self._rows, j], k, j + self.range_base

    def evaluate_in(self, x: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forces and slopes with each curve held on segment ``j`` (0-based), whatever x is:
        the fixed-range system of the paper's range iteration (steps 3 and 6)."""
        k = self.slopes[self._rows, j]
        return k * x + self.intercepts[self._rows, j], k
