"""Mount spring laws: one object per mount direction (eq 3, Table 1), behind one interface.

Every law answers, for a deflection x (m or rad inside the package):

- ``evaluate(x)`` -> (force, tangent, index): the force (N or N m), the slope dF/dx and the
  index of the piece x lies on, as reported: the Table 1 range (1-5) of a five-range curve,
  3 for a linear one, the segment number (1 = left of the first point) of a tabulated one;
  ``index_name`` says which ('range' or 'segment');
- ``force(x)``, ``tangent(x)``, ``segment(x)`` (0-based piece);
- ``knots``: where the law changes piece (for plots); ``origin_slope``, ``max_slope``;
- ``data_range``: the deflections the data covers (a five-range curve: its outer tuning points
  a..d; a tabulated one: its first and last point; a linear one: everything); a deflection
  outside it is an extrapolation and is reported as such;
- ``encode()``: the numbers written into the MJCF custom data; ``decode`` reads them back;
- ``scaled(x_scale, f_scale)``: the same law in other units (the reader converts to SI).

``CurveSet`` evaluates many laws at once with numpy (the solvers' hot path), grouping them
by kind; each law class supplies its vectorised evaluator (``stack``).  A new law is a new
class here with these methods, and the reader's code that builds it: nothing else changes.

The laws of today are continuous and piecewise linear: breakpoints x_1 < ... < x_n and, on
each of the n + 1 segments, F = k_j x + D_j.  Segments are half-open on the left, as in
Table 1: range 1 is (-inf, a], range 2 (a, b], range 3 (b, c], range 4 (c, d], range 5
(d, +inf).  ``Curve.evaluate`` is plain Python (fast for one value, and usable from a MuJoCo
callback); ``CurveSet`` is numpy.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from dataclasses import dataclass
from typing import Sequence

import numpy as np

KINDS: tuple[str, ...] = ("five-range", "linear", "tabulated")  #: the piecewise-linear kinds


@dataclass(frozen=True)
class Curve:
    """A continuous piecewise-linear spring law F(x) = k_j x + D_j on segment j.

    Attributes:
        breakpoints: segment boundaries x_1 < ... < x_n (deflection units).
        slopes: k_j of the n + 1 segments (force per deflection).
        intercepts: D_j of the n + 1 segments (force).
        kind: 'five-range' (Table 1), 'linear' or 'tabulated' (measured points).
        data_range: (first, last) deflection the data covers; beyond it the law is an
            extrapolation (the five-range curve's a and d; the table's first and last point).
    """

    breakpoints: tuple[float, ...]
    slopes: tuple[float, ...]
    intercepts: tuple[float, ...]
    kind: str = "tabulated"
    data_range: tuple[float, float] = (-math.inf, math.inf)

    @property
    def range_base(self) -> int:
        """Reported index of the first segment: 3 for a linear law (its one range is Table
        1's linear range), else 1."""
        return 3 if self.kind == "linear" else 1

    @property
    def index_name(self) -> str:
        """'segment' for a tabulated law, 'range' (Table 1) otherwise."""
        return "segment" if self.kind == "tabulated" else "range"

    def evaluate(self, x: float) -> tuple[float, float, int]:
        """Force, slope and reported range or segment index at deflection ``x`` (Table 1)."""
        j = bisect_left(self.breakpoints, x)  # number of breakpoints strictly below x
        k = self.slopes[j]
        return k * x + self.intercepts[j], k, j + self.range_base

    def force(self, x: float) -> float:
        """Force at deflection ``x`` (eq 3: F = k x + D on the segment of x)."""
        j = bisect_left(self.breakpoints, x)
        return self.slopes[j] * x + self.intercepts[j]

    def tangent(self, x: float) -> float:
        """Slope dF/dx at deflection ``x`` (the segment's k; at a breakpoint, the left one)."""
        return self.slopes[bisect_left(self.breakpoints, x)]

    def segment(self, x: float) -> int:
        """0-based segment of deflection ``x``."""
        return bisect_left(self.breakpoints, x)

    def beyond_data(self, x: float) -> bool:
        """True when ``x`` lies outside ``data_range`` (the answer rests on no data)."""
        return x < self.data_range[0] or x > self.data_range[1]

    @property
    def knots(self) -> tuple[float, ...]:
        """Deflections where the law changes piece (the tuning points; a table's kinks)."""
        return self.breakpoints

    @property
    def origin_slope(self) -> float:
        """Slope of the segment that holds x = 0 (k3 of a five-range curve)."""
        return self.tangent(0.0)

    @property
    def max_slope(self) -> float:
        """The largest slope anywhere (the stiffest the spring can be)."""
        return max(self.slopes)

    @property
    def is_zero(self) -> bool:
        """True when the law carries no force anywhere."""
        return all(k == 0.0 for k in self.slopes)

    def scaled(self, x_scale: float, f_scale: float) -> "Curve":
        """The same law with deflections multiplied by ``x_scale`` and forces by ``f_scale``
        (a change of units; ``x_scale`` > 0)."""
        return Curve(
            tuple(b * x_scale for b in self.breakpoints),
            tuple(k * f_scale / x_scale for k in self.slopes),
            tuple(d * f_scale for d in self.intercepts),
            self.kind,
            (self.data_range[0] * x_scale, self.data_range[1] * x_scale),
        )

    def encode(self) -> list[float]:
        """[kind code, n, breakpoints (n), slopes (n+1), intercepts (n+1), data first, last]:
        the numbers ``decode`` reads back exactly (MJCF custom data)."""
        return [float(KINDS.index(self.kind)), float(len(self.breakpoints)), *self.breakpoints, *self.slopes,
                *self.intercepts, *self.data_range]

    stack = None  # set below: the vectorised evaluator of this class (CurveSet)


def decode(values: Sequence[float]) -> Curve:
    """The law whose ``encode()`` gave ``values``; ValueError if they are malformed."""
    v = [float(x) for x in values]
    if len(v) < 2 or not 0 <= v[0] < len(KINDS) or v[0] != int(v[0]) or v[1] != int(v[1]) or v[1] < 0:
        raise ValueError(f"malformed spring law ({len(v)} numbers)")
    n = int(v[1])
    if len(v) != 2 + n + 2 * (n + 1) + 2:
        raise ValueError(f"malformed spring law ({len(v)} numbers for {n} breakpoints)")
    bp, k, d = v[2:2 + n], v[2 + n:3 + 2 * n], v[3 + 2 * n:4 + 3 * n]
    return Curve(tuple(bp), tuple(k), tuple(d), KINDS[int(v[0])], (v[-2], v[-1]))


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
    return Curve((a, b, c, d), (k1, k2, k3, k4, k5), intercepts, "five-range", (a, d))


def linear(stiffness: float) -> Curve:
    """A linear spring F = k x; reports range 3."""
    return Curve((), (float(stiffness),), (0.0,), "linear")


ZERO = linear(0.0)  #: a direction with no stiffness


def tabulated(points: Sequence[Sequence[float]]) -> Curve:
    """A curve through measured (deflection, force) points, extended linearly past the ends.

    A point on a straight line between its neighbours is not a breakpoint: collinear
    segments are merged, so the segments (and segment numbers) are those where the slope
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
    return Curve(tuple(breaks), tuple(slopes), tuple(intercepts), "tabulated", (x[0], x[-1]))


class PiecewiseLinearStack:
    """Many piecewise-linear laws as padded arrays: row i belongs to law i."""

    def __init__(self, curves: Sequence[Curve]):
        n = len(curves)
        m = max((len(c.breakpoints) for c in curves), default=0)
        self.breakpoints = np.full((n, m), np.inf)
        self.slopes = np.zeros((n, m + 1))
        self.intercepts = np.zeros((n, m + 1))
        for i, c in enumerate(curves):
            nb = len(c.breakpoints)
            self.breakpoints[i, :nb] = c.breakpoints
            self.slopes[i, : nb + 1] = c.slopes
            self.intercepts[i, : nb + 1] = c.intercepts
        self._rows = np.arange(n)

    def segments(self, x: np.ndarray) -> np.ndarray:
        """0-based segment of each deflection x (..., n)."""
        return np.count_nonzero(x[..., None] > self.breakpoints, axis=-1)

    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Forces, slopes and 0-based segments at x (..., n)."""
        j = self.segments(x)
        k = self.slopes[self._rows, j]
        return k * x + self.intercepts[self._rows, j], k, j

    def evaluate_in(self, x: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forces and slopes with each law held on segment ``j`` (0-based), whatever x is."""
        k = self.slopes[self._rows, j]
        return k * x + self.intercepts[self._rows, j], k


Curve.stack = PiecewiseLinearStack


class CurveSet:
    """Many spring laws evaluated together: column i of every array belongs to law i.

    Laws are grouped by class; each group is evaluated by its class's ``stack``.  With one
    class (today's case) there is no regrouping at all."""

    def __init__(self, curves: Sequence[Curve]):
        self.curves = tuple(curves)
        n = len(self.curves)
        self.range_base = np.array([c.range_base for c in self.curves], dtype=int)
        self.origin_slopes = np.array([c.origin_slope for c in self.curves])
        self.data_low = np.array([c.data_range[0] for c in self.curves], dtype=float).reshape(n)
        self.data_high = np.array([c.data_range[1] for c in self.curves], dtype=float).reshape(n)
        groups: dict[type, list[int]] = {}
        for i, c in enumerate(self.curves):
            groups.setdefault(type(c).stack, []).append(i)
        self._groups = [(np.array(idx), stack([self.curves[i] for i in idx])) for stack, idx in groups.items()]
        self._single = self._groups[0][1] if len(self._groups) == 1 else None

    def _each(self, method: str, x: np.ndarray, *extra: np.ndarray) -> list[np.ndarray]:
        """Call ``method`` of every group on its columns and scatter the outputs back."""
        outs: list[np.ndarray] | None = None
        for idx, st in self._groups:
            res = getattr(st, method)(x[..., idx], *(e[..., idx] for e in extra))
            res = res if isinstance(res, tuple) else (res,)
            if outs is None:
                outs = [np.empty(x.shape, dtype=r.dtype) for r in res]
            for o, r in zip(outs, res):
                o[..., idx] = r
        return outs or [np.empty(x.shape)]

    def segments(self, x: np.ndarray) -> np.ndarray:
        """Segment index (0-based) of each deflection; x is (n,) or a batch (..., n)."""
        if self._single is not None:
            return self._single.segments(x)
        return self._each("segments", x)[0]

    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Forces, slopes and reported indices (Table 1 range or segment) at x (..., n)."""
        if self._single is not None:
            f, k, j = self._single.evaluate(x)
        else:
            f, k, j = self._each("evaluate", x)
        return f, k, j + self.range_base

    def evaluate_in(self, x: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forces and slopes with each law held on segment ``j`` (0-based), whatever x is:
        the fixed-range system of the paper's range iteration (steps 3 and 6)."""
        if self._single is not None:
            return self._single.evaluate_in(x, j)
        f, k = self._each("evaluate_in", x, j)
        return f, k

    def beyond_data(self, x: np.ndarray) -> np.ndarray:
        """True where a deflection x (..., n) lies outside its law's data."""
        return (x < self.data_low) | (x > self.data_high)


class TangentScaled:
    """A ``CurveSet`` whose slopes are multiplied by ``factors`` about the deflections
    ``reference``: F'(x) = F(x_ref) + s (F(x) - F(x_ref)), so the force at the reference is
    the same and the tangent there is s times the curve's (the dynamic stiffness of rubber,
    for modes)."""

    def __init__(self, base: CurveSet, reference: np.ndarray, factors: np.ndarray):
        self.base = base
        self.curves = base.curves
        self.range_base = base.range_base
        self.origin_slopes = base.origin_slopes
        self.reference = np.asarray(reference, dtype=float)
        self.factors = np.asarray(factors, dtype=float)
        self.f_ref = base.evaluate(self.reference)[0]

    def segments(self, x: np.ndarray) -> np.ndarray:
        """As ``CurveSet.segments``."""
        return self.base.segments(x)

    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Forces, scaled slopes and indices at x (..., n)."""
        f, k, j = self.base.evaluate(x)
        return self.f_ref + self.factors * (f - self.f_ref), self.factors * k, j

    def evaluate_in(self, x: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """As ``CurveSet.evaluate_in``, scaled."""
        f, k = self.base.evaluate_in(x, j)
        return self.f_ref + self.factors * (f - self.f_ref), self.factors * k

    def beyond_data(self, x: np.ndarray) -> np.ndarray:
        """As ``CurveSet.beyond_data``."""
        return self.base.beyond_data(x)
