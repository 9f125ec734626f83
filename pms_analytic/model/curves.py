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

``SpringLaw`` is the abstract base that declares all of these; a law class that leaves one
out cannot be built.

The one scaled view of laws: ``scale_forces`` (the arithmetic, on arrays): a factor on the
forces (a study's curve scale) and, about an operating point, a factor on the slopes (the
mounts' dynamic factor).  ``ScaledLaw`` is one law seen through it (plain Python, for the
MuJoCo callback), ``CurveSet.scaled`` many laws (numpy, for the solvers).

``CurveSet`` evaluates many laws at once with numpy (the solvers' hot path) from ONE packed
form (``PackedLaws``): every law, of whatever class, is a piecewise cubic: breakpoints, and on
each segment a cubic in t = x - origin (a piecewise-linear law has origin 0 and c3 = c2 = 0).
Each law class gives its pieces (``pieces()``); the compiled kernels read the same arrays.  A
new law is a new class here with these methods, and the reader's code that builds it:
nothing else changes.

Two classes of law:

- ``Curve``: continuous and piecewise linear (five-range, linear, tabulated with straight
  lines between the points): breakpoints x_1 < ... < x_n and, on each of the n + 1
  segments, F = k_j x + D_j;
- ``Pchip``: a monotone cubic through measured points with a continuous slope (scipy's
  PCHIP, ``scipy.interpolate.PchipInterpolator``), straight past the first and last point
  with the end slopes.  Its breakpoints are the data points, its segments the data
  intervals (plus the two straight ends).

Segments are half-open on the left, as in Table 1: range 1 is (-inf, a], range 2 (a, b],
range 3 (b, c], range 4 (c, d], range 5 (d, +inf).  ``evaluate``, ``force`` and ``tangent``
are plain Python (fast for one value, and usable from a MuJoCo callback); ``CurveSet`` is
numpy, with the same arithmetic in the same order, so that both give the same numbers.

A law built from measured points keeps them in ``measured`` (the rig's points as read, SI,
before any zero offset is removed or a branch of a loop is chosen) for the plots; they are
not part of the law (not encoded, not compared).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from bisect import bisect_left
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

KINDS: tuple[str, ...] = ("five-range", "linear", "tabulated", "pchip")  #: every kind; the index is its code

Points = tuple[tuple[float, float], ...]  #: (deflection, force) pairs


class SpringLaw(ABC):
    """The interface of every spring law (see the module docstring): what the reader, the
    solvers, the MJCF writer and the MuJoCo callback call.  Each law class derives from it and
    defines the abstract members; the rest follows from ``breakpoints`` (segment boundaries),
    ``tangent`` and ``data_range``.

    Attributes:
        breakpoints: segment boundaries, increasing (deflection units).
        measured: the measured points the law was made from, as read; empty if none.
    """

    breakpoints: tuple[float, ...]
    measured: Points

    @property
    @abstractmethod
    def kind(self) -> str:
        """One of ``KINDS``: how the law was given."""

    @property
    @abstractmethod
    def data_range(self) -> tuple[float, float]:
        """(first, last) deflection the data covers; beyond it the law is an extrapolation."""

    @property
    @abstractmethod
    def range_base(self) -> int:
        """The reported index of the first segment (3 for a linear law: Table 1's range 3)."""

    @property
    @abstractmethod
    def index_name(self) -> str:
        """What the reported index counts: 'range' (Table 1) or 'segment'."""

    @abstractmethod
    def evaluate(self, x: float) -> tuple[float, float, int]:
        """Force, slope dF/dx and reported range or segment index at deflection ``x``."""

    @abstractmethod
    def force(self, x: float) -> float:
        """Force at deflection ``x``."""

    @abstractmethod
    def tangent(self, x: float) -> float:
        """Slope dF/dx at deflection ``x``."""

    @property
    @abstractmethod
    def max_slope(self) -> float:
        """The largest slope anywhere (the stiffest the spring can be)."""

    @property
    @abstractmethod
    def is_zero(self) -> bool:
        """True when the law carries no force anywhere."""

    @abstractmethod
    def scaled(self, x_scale: float, f_scale: float) -> SpringLaw:
        """The same law with deflections multiplied by ``x_scale`` and forces by ``f_scale``
        (a change of units; ``x_scale`` > 0)."""

    @abstractmethod
    def encode(self) -> list[float]:
        """The numbers ``decode`` reads back exactly (MJCF custom data)."""

    def segment(self, x: float) -> int:
        """0-based segment of deflection ``x`` (0: left of the first breakpoint; segments are
        half-open on the left)."""
        return bisect_left(self.breakpoints, x)

    def beyond_data(self, x: float) -> bool:
        """True when ``x`` lies outside ``data_range`` (the answer rests on no data)."""
        return x < self.data_range[0] or x > self.data_range[1]

    @property
    def knots(self) -> tuple[float, ...]:
        """Deflections where the law changes piece (tuning points, a table's kinks, the data
        points of a pchip curve)."""
        return self.breakpoints

    @property
    def origin_slope(self) -> float:
        """The slope at zero deflection (k3 of a five-range curve)."""
        return self.tangent(0.0)

    @abstractmethod
    def pieces(self) -> tuple[tuple[float, ...], tuple[float, ...], tuple[Cubic, ...]]:
        """The law as a piecewise cubic (what ``PackedLaws`` packs): its breakpoints, the
        origin of each of the len(breakpoints) + 1 segments and their cubics (c3, c2, c1, c0),
        F = ((c3 t + c2) t + c1) t + c0 in t = x - origin."""


@dataclass(frozen=True)
class Curve(SpringLaw):
    """A continuous piecewise-linear spring law F(x) = k_j x + D_j on segment j.

    Attributes:
        breakpoints: segment boundaries x_1 < ... < x_n (deflection units).
        slopes: k_j of the n + 1 segments (force per deflection).
        intercepts: D_j of the n + 1 segments (force).
        kind: 'five-range' (Table 1), 'linear' or 'tabulated' (measured points).
        data_range: (first, last) deflection the data covers; beyond it the law is an
            extrapolation (the five-range curve's a and d; the table's first and last point).
        measured: the measured points the law was made from, as read (see the module
            docstring); empty for a five-range or linear law.
    """

    breakpoints: tuple[float, ...]
    slopes: tuple[float, ...]
    intercepts: tuple[float, ...]
    kind: str = "tabulated"
    data_range: tuple[float, float] = (-math.inf, math.inf)
    measured: Points = field(default=(), compare=False)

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
        """Force, slope and reported range or segment index at deflection ``x`` (eq 3, Table 1)."""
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

    @property
    def max_slope(self) -> float:
        """The largest slope anywhere (the stiffest the spring can be)."""
        return max(self.slopes)

    @property
    def is_zero(self) -> bool:
        """True when the law carries no force anywhere."""
        return all(k == 0.0 for k in self.slopes)

    def scaled(self, x_scale: float, f_scale: float) -> Curve:
        """The same law with deflections multiplied by ``x_scale`` and forces by ``f_scale``
        (a change of units; ``x_scale`` > 0)."""
        return Curve(
            tuple(b * x_scale for b in self.breakpoints),
            tuple(k * f_scale / x_scale for k in self.slopes),
            tuple(d * f_scale for d in self.intercepts),
            self.kind,
            (self.data_range[0] * x_scale, self.data_range[1] * x_scale),
            _scale_points(self.measured, x_scale, f_scale),
        )

    def encode(self) -> list[float]:
        """[kind code, n, breakpoints (n), slopes (n+1), intercepts (n+1), data first, last]:
        the numbers ``decode`` reads back exactly (MJCF custom data)."""
        return [float(KINDS.index(self.kind)), float(len(self.breakpoints)), *self.breakpoints, *self.slopes,
                *self.intercepts, *self.data_range]

    def pieces(self) -> tuple[tuple[float, ...], tuple[float, ...], tuple[Cubic, ...]]:
        """Breakpoints, origins (all 0) and cubics (0, 0, k_j, D_j): F = k_j x + D_j exactly
        (Horner's form of it rounds the same)."""
        return self.breakpoints, (0.0,) * len(self.slopes), tuple((0.0, 0.0, k, d) for k, d in zip(self.slopes,
                                                                                                       self.intercepts))


def _scale_points(points: Points, x_scale: float, f_scale: float) -> Points:
    return tuple((x * x_scale, f * f_scale) for x, f in points)


def decode(values: Sequence[float]) -> Curve | Pchip:
    """The law whose ``encode()`` gave ``values`` (any class: the first number is the kind's
    code in ``KINDS``); ValueError if they are malformed."""
    v = [float(x) for x in values]
    if len(v) < 2 or not 0 <= v[0] < len(KINDS) or v[0] != int(v[0]) or v[1] != int(v[1]) or v[1] < 0:
        raise ValueError(f"malformed spring law ({len(v)} numbers)")
    if KINDS[int(v[0])] == "pchip":
        return Pchip.decode(v)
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


def tabulated(points: Sequence[Sequence[float]], measured: Sequence[Sequence[float]] = ()) -> Curve:
    """A curve through (deflection, force) points with straight lines between them, extended
    linearly past the ends (deflection and force in any consistent units).

    A point on a straight line between its neighbours is not a breakpoint: collinear
    segments are merged, so the segments (and segment numbers) are those where the slope
    changes.  The deflections must increase strictly and the curve must pass through the
    origin (the reader checks both before calling).  ``measured``: the rig's points as read
    (kept for the plots; default none)."""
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
    return Curve(tuple(breaks), tuple(slopes), tuple(intercepts), "tabulated", (x[0], x[-1]),
                 tuple((float(p[0]), float(p[1])) for p in measured))


Cubic = tuple[float, float, float, float]  #: (c3, c2, c1, c0): F = ((c3 t + c2) t + c1) t + c0


@dataclass(frozen=True)
class Pchip(SpringLaw):
    """A monotone piecewise-cubic spring law through measured points (PCHIP), straight past
    the first and last point with the end slopes.

    Knots x_0 < ... < x_{n-1} (the data's deflections) cut the line into n + 1 segments,
    half-open on the left: segment 0 is (-inf, x_0], segment j (x_{j-1}, x_j] for
    j = 1 .. n-1, segment n (x_{n-1}, +inf).  On segment j the force is the cubic
    F = ((c3 t + c2) t + c1) t + c0 in t = x - origin_j, with origin_j = x_0 for j = 0 and
    x_{j-1} otherwise; the two end segments are straight (c3 = c2 = 0).  The interior
    cubics are scipy's ``PchipInterpolator`` coefficients (Fritsch-Carlson monotone slopes):
    monotone data give a monotone law with a continuous slope.

    Attributes:
        breakpoints: the knots x_0 .. x_{n-1} (deflection units).
        coefficients: the n + 1 cubics (c3, c2, c1, c0), one per segment.
        measured: the measured points as read (see the module docstring).
    """

    breakpoints: tuple[float, ...]
    coefficients: tuple[Cubic, ...]
    measured: Points = field(default=(), compare=False)

    @property
    def kind(self) -> str:
        """'pchip'."""
        return "pchip"

    @property
    def range_base(self) -> int:
        """1: segment 0 is reported as 1."""
        return 1

    @property
    def index_name(self) -> str:
        """'segment'."""
        return "segment"

    @property
    def origins(self) -> tuple[float, ...]:
        """The t = 0 point of each segment: x_0, x_0, x_1, ..., x_{n-1}."""
        return (self.breakpoints[0], *self.breakpoints)

    @property
    def data_range(self) -> tuple[float, float]:
        """The first and last knot: beyond them the law is straight, an extrapolation."""
        return self.breakpoints[0], self.breakpoints[-1]

    def _piece(self, x: float) -> tuple[int, float, Cubic]:
        j = bisect_left(self.breakpoints, x)
        return j, x - (self.breakpoints[j - 1] if j else self.breakpoints[0]), self.coefficients[j]

    def evaluate(self, x: float) -> tuple[float, float, int]:
        """Force, slope dF/dx and reported segment (1 = left of the first point) at ``x``."""
        j, t, (c3, c2, c1, c0) = self._piece(x)
        return ((c3 * t + c2) * t + c1) * t + c0, (3.0 * c3 * t + 2.0 * c2) * t + c1, j + 1

    def force(self, x: float) -> float:
        """Force at deflection ``x``: the cubic of its segment (Horner, plain floats)."""
        _, t, (c3, c2, c1, c0) = self._piece(x)
        return ((c3 * t + c2) * t + c1) * t + c0

    def tangent(self, x: float) -> float:
        """Slope dF/dx at ``x`` (continuous; at a knot, from the segment on its left)."""
        _, t, (c3, c2, c1, _) = self._piece(x)
        return (3.0 * c3 * t + 2.0 * c2) * t + c1

    @property
    def max_slope(self) -> float:
        """The largest slope anywhere: the largest of each cubic's slope over its interval
        (at its ends, or at the vertex of the slope parabola when that lies inside)."""
        x = self.breakpoints
        best = max(self.coefficients[0][2], self.coefficients[-1][2])
        for j in range(1, len(x)):
            c3, c2, c1, _ = self.coefficients[j]
            h = x[j] - x[j - 1]
            cands = [c1, (3.0 * c3 * h + 2.0 * c2) * h + c1]
            if c3 < 0.0 and 0.0 < -c2 / (3.0 * c3) < h:
                t = -c2 / (3.0 * c3)
                cands.append((3.0 * c3 * t + 2.0 * c2) * t + c1)
            best = max(best, *cands)
        return best

    @property
    def is_zero(self) -> bool:
        """True when the law carries no force anywhere."""
        return all(c == 0.0 for cubic in self.coefficients for c in cubic)

    def scaled(self, x_scale: float, f_scale: float) -> Pchip:
        """The same law with deflections multiplied by ``x_scale`` and forces by ``f_scale``
        (a change of units, ``x_scale`` > 0): c_k -> f_scale c_k / x_scale^k."""
        return Pchip(tuple(b * x_scale for b in self.breakpoints),
                     tuple((c3 * f_scale / x_scale**3, c2 * f_scale / x_scale**2, c1 * f_scale / x_scale, c0 * f_scale)
                           for c3, c2, c1, c0 in self.coefficients),
                     _scale_points(self.measured, x_scale, f_scale))

    def encode(self) -> list[float]:
        """[kind code, n, knots (n), the n + 1 cubics (c3, c2, c1, c0)]: the numbers
        ``decode`` reads back exactly (MJCF custom data)."""
        return [float(KINDS.index(self.kind)), float(len(self.breakpoints)), *self.breakpoints,
                *(c for cubic in self.coefficients for c in cubic)]

    @classmethod
    def decode(cls, v: Sequence[float]) -> Pchip:
        """The law whose ``encode()`` gave ``v``; ValueError if they are malformed."""
        n = int(v[1])
        if n < 2 or len(v) != 2 + n + 4 * (n + 1):
            raise ValueError(f"malformed pchip spring law ({len(v)} numbers for {n} knots)")
        c = v[2 + n:]
        return cls(tuple(v[2:2 + n]), tuple((c[4 * j], c[4 * j + 1], c[4 * j + 2], c[4 * j + 3]) for j in range(n + 1)))

    def pieces(self) -> tuple[tuple[float, ...], tuple[float, ...], tuple[Cubic, ...]]:
        """Knots, segment origins and the cubics, as they are."""
        return self.breakpoints, self.origins, self.coefficients


def pchip(points: Sequence[Sequence[float]], measured: Sequence[Sequence[float]] = ()) -> Pchip:
    """The monotone cubic (scipy's PCHIP) through (deflection, force) points, straight past
    the ends with the end slopes (any consistent units).  The deflections must increase
    strictly (at least two points) and the forces must not decrease (the reader checks).
    ``measured``: the rig's points as read (kept for the plots)."""
    from scipy.interpolate import PchipInterpolator  # here, not at import: scipy is slow to load

    x = np.array([float(p[0]) for p in points])
    f = np.array([float(p[1]) for p in points])
    c = PchipInterpolator(x, f, extrapolate=False).c  # (4, n - 1): c3, c2, c1, c0 about x_{j}
    inner = [(float(c[0, j]), float(c[1, j]), float(c[2, j]), float(c[3, j])) for j in range(len(x) - 1)]
    c3, c2, c1, c0 = inner[-1]
    h = float(x[-1] - x[-2])
    f_end = ((c3 * h + c2) * h + c1) * h + c0  # the last cubic at the last point, as evaluated
    d_end = (3.0 * c3 * h + 2.0 * c2) * h + c1
    left = (0.0, 0.0, inner[0][2], inner[0][3])  # straight on with the first slope
    right = (0.0, 0.0, d_end, f_end)
    return Pchip(tuple(float(v) for v in x), (left, *inner, right), tuple((float(p[0]), float(p[1])) for p in measured))


@dataclass(frozen=True)
class ScaledLaw(SpringLaw):
    """A law seen through ``scale_forces``: its forces times ``force_factor`` c, then, with a
    ``slope_factor`` s, its slopes times s about the force ``reference_force`` F_ref at an
    operating point: F'(x) = F_ref + s (c F(x) - F_ref), dF'/dx = s c dF/dx.  At the
    operating point the force is unchanged and the tangent s times the law's (the mounts'
    dynamic factor; the geometric stiffness of the forces is unchanged with it).  Segments,
    indices and data range are the base law's (the breakpoints do not move).

    Attributes:
        base: the law.
        force_factor: c (> 0; 1 leaves the forces as they are).
        slope_factor: s (> 0), or None for no slope factor.
        reference_force: F_ref, N or N m (with ``slope_factor``).
    """

    base: SpringLaw
    force_factor: float = 1.0
    slope_factor: float | None = None
    reference_force: float = 0.0
    breakpoints: tuple[float, ...] = field(init=False, repr=False, compare=False)
    measured: Points = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "breakpoints", self.base.breakpoints)
        object.__setattr__(self, "measured", self.base.measured)

    @property
    def kind(self) -> str:
        """The base law's kind."""
        return self.base.kind

    @property
    def data_range(self) -> tuple[float, float]:
        """The base law's data range."""
        return self.base.data_range

    @property
    def range_base(self) -> int:
        """The base law's."""
        return self.base.range_base

    @property
    def index_name(self) -> str:
        """The base law's."""
        return self.base.index_name

    def _scale(self, f: float, k: float) -> tuple[float, float]:
        # scale_forces on one law (the same arithmetic in the same order)
        if self.force_factor != 1.0:
            f, k = f * self.force_factor, k * self.force_factor
        if self.slope_factor is not None:
            f, k = self.reference_force + self.slope_factor * (f - self.reference_force), k * self.slope_factor
        return f, k

    def evaluate(self, x: float) -> tuple[float, float, int]:
        """Force, slope and the base law's reported index at ``x``, scaled."""
        f, k, j = self.base.evaluate(x)
        return (*self._scale(f, k), j)

    def force(self, x: float) -> float:
        """F'(x) = F_ref + s (c F(x) - F_ref)."""
        return self._scale(self.base.force(x), 0.0)[0]

    def tangent(self, x: float) -> float:
        """s c F'(x)."""
        return self._scale(0.0, self.base.tangent(x))[1]

    @property
    def max_slope(self) -> float:
        """The largest slope: s c times the base law's."""
        return self._scale(0.0, self.base.max_slope)[1]

    @property
    def is_zero(self) -> bool:
        """True when the law carries no force anywhere."""
        return self.base.is_zero and (self.slope_factor is None or self.reference_force == 0.0)

    def scaled(self, x_scale: float, f_scale: float) -> ScaledLaw:
        """The same scaled law in other units (deflections times ``x_scale``, forces times
        ``f_scale``)."""
        return ScaledLaw(self.base.scaled(x_scale, f_scale), self.force_factor, self.slope_factor,
                         self.reference_force * f_scale)

    def encode(self) -> list[float]:
        """Not defined: a scaled view is not written to an MJCF file (encode its ``base``)."""
        raise TypeError("a scaled spring law is a view at an operating point: encode its base law")

    def pieces(self) -> tuple[tuple[float, ...], tuple[float, ...], tuple[Cubic, ...]]:
        """The base law's pieces with the cubics scaled: F' = s c F + (1 - s) F_ref."""
        bp, origins, cubics = self.base.pieces()
        c = self.force_factor * (1.0 if self.slope_factor is None else self.slope_factor)
        shift = 0.0 if self.slope_factor is None else (1.0 - self.slope_factor) * self.reference_force
        return bp, origins, tuple((c * c3, c * c2, c * c1, c * c0 + shift) for c3, c2, c1, c0 in cubics)


SPLIT_ITERATIONS = 200  #: the most Newton/bisection steps of one series split (it needs a few)


def split(mount: SpringLaw, body: SpringLaw, x: float) -> tuple[float, float, float]:
    """The series split of a total deflection ``x`` between a mount and its attachment (body
    side): the mount's own deflection e_m with f_m(e_m) = f_b(x - e_m), solved by Newton's
    method safeguarded by bisection on the bracket between 0 and ``x`` (both laws pass
    through the origin and never fall; the attachment's slope is positive everywhere, so
    g(e_m) = f_m(e_m) - f_b(x - e_m) rises strictly and has one root).

    Returns:
        (e_m, force, slope): the mount's deflection, the force both carry, f_m(e_m), and the
        series slope 1 / (1/k_m + 1/k_b) there (0 where the mount's slope is 0).
    """
    if x == 0.0:
        km, kb = mount.tangent(0.0), body.tangent(0.0)
        return 0.0, 0.0, series_slope(km, kb)
    lo, hi = (0.0, x) if x > 0.0 else (x, 0.0)
    km0, kb0 = mount.origin_slope, body.origin_slope
    em = x * kb0 / (km0 + kb0)  # the linear split: exact when both are linear
    scale = abs(x)
    for _ in range(SPLIT_ITERATIONS):
        fm, km, _ = mount.evaluate(em)
        fb, kb, _ = body.evaluate(x - em)
        g = fm - fb
        if g == 0.0:
            break
        if g > 0.0:
            hi = em
        else:
            lo = em
        slope = km + kb
        step = -g / slope if slope > 0.0 else math.nan
        nxt = em + step
        if not lo < nxt < hi:  # Newton leaves the bracket: bisect
            nxt = 0.5 * (lo + hi)
        if abs(nxt - em) <= 1e-15 * scale or hi - lo <= 1e-15 * scale:
            em = nxt
            break
        em = nxt
    return em, mount.force(em), series_slope(mount.tangent(em), body.tangent(x - em))


def series_slope(km: float, kb: float) -> float:
    """1 / (1/k_m + 1/k_b): two slopes in series (0 when either is 0)."""
    return km * kb / (km + kb) if km > 0.0 and kb > 0.0 else 0.0


def _inverse(law: Curve, f: float) -> float | None:
    """The deflection where a piecewise-linear law carries ``f`` on a rising segment, or None
    (``f`` on a flat segment, or beyond what the law reaches)."""
    forces = [law.force(b) for b in law.breakpoints]
    j = bisect_left(forces, f)
    k = law.slopes[j]
    return (f - law.intercepts[j]) / k if k > 0.0 else None


@dataclass(frozen=True)
class Series(SpringLaw):
    """A mount direction in series with its attachment (the body side: a bracket, a rail),
    as one spring law of the total deflection e = e_m + e_b: the force f = f_m(e_m) =
    f_b(e_b) both carry and the series slope 1/(1/k_m + 1/k_b).

    ``evaluate``, ``force``, ``tangent`` and ``split`` solve the split (``split``: Newton
    with bisection) at each call.  Two piecewise-linear laws in series are themselves
    exactly piecewise linear (on each pair of segments e is linear in f): ``combined`` is
    that law, built once from the pieces, and ``pieces`` gives it to ``PackedLaws`` (the
    solvers and the compiled kernels); a test holds the two equal.  The reported index
    (``evaluate``, ``index_name``, ``range_base``) is the mount's own: the range of its own
    deflection on its own curve.  Both laws must be piecewise linear (five-range, linear or
    tabulated); the attachment's slope must be positive everywhere.

    Attributes:
        mount: the mount's own law of its own deflection e_m.
        body: the attachment's law of its deflection e_b.
        combined: the law of e (init=False: built from the two).
    """

    mount: Curve
    body: Curve
    combined: Curve = field(init=False, repr=False, compare=False)
    breakpoints: tuple[float, ...] = field(init=False, repr=False, compare=False)
    measured: Points = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (isinstance(self.mount, Curve) and isinstance(self.body, Curve)):
            raise TypeError("a series law joins two piecewise-linear laws")
        if min(self.body.slopes) <= 0.0:
            raise ValueError("the attachment's slope must be positive everywhere")
        object.__setattr__(self, "combined", self._combine())
        object.__setattr__(self, "breakpoints", self.combined.breakpoints)
        object.__setattr__(self, "measured", self.mount.measured)

    def _total(self, em: float | None, eb: float | None) -> float | None:
        return None if em is None or eb is None else em + eb

    def _combine(self) -> Curve:
        m, b = self.mount, self.body
        if m.is_zero:
            return Curve((), (0.0,), (0.0,), "tabulated")
        points = {self._total(x, _inverse(b, m.force(x))) for x in m.breakpoints}
        points |= {self._total(_inverse(m, b.force(y)), y) for y in b.breakpoints}
        ordered = sorted(p for p in points if p is not None)
        breaks: list[float] = []
        for p in ordered:  # a breakpoint of each within rounding of one of the other: one
            if not breaks or p - breaks[-1] > 1e-12 * max(abs(p), abs(breaks[-1]), 1e-300):
                breaks.append(p)
        samples = ([breaks[0] - 1.0] + [0.5 * (p + q) for p, q in zip(breaks, breaks[1:])] + [breaks[-1] + 1.0]
                   if breaks else [0.0])
        slopes, intercepts = [], []
        for e in samples:
            em = split(m, b, e)[0]
            jm, jb = m.segment(em), b.segment(e - em)
            km, dm, kb, db = m.slopes[jm], m.intercepts[jm], b.slopes[jb], b.intercepts[jb]
            if km > 0.0:  # e = (f - D_m)/k_m + (f - D_b)/k_b
                k = series_slope(km, kb)
                slopes.append(k)
                intercepts.append(k * (dm / km + db / kb))
            else:  # a flat piece of the mount: the force is its D_m
                slopes.append(0.0)
                intercepts.append(dm)
        ends = []
        for side, bound in ((0, -math.inf), (1, math.inf)):
            xm, yb = m.data_range[side], b.data_range[side]
            found = [e for e in (self._total(xm, _inverse(b, m.force(xm))) if math.isfinite(xm) else None,
                                 self._total(_inverse(m, b.force(yb)), yb) if math.isfinite(yb) else None)
                     if e is not None]
            ends.append((max if side == 0 else min)(found, default=bound))
        lo, hi = ends
        return Curve(tuple(breaks), tuple(slopes), tuple(intercepts), "tabulated", (lo, hi))

    @property
    def kind(self) -> str:
        """The mount's kind."""
        return self.mount.kind

    @property
    def data_range(self) -> tuple[float, float]:
        """The total deflections at which the mount's (or the attachment's) deflection
        reaches the end of its data."""
        return self.combined.data_range

    @property
    def range_base(self) -> int:
        """The mount's."""
        return self.mount.range_base

    @property
    def index_name(self) -> str:
        """The mount's."""
        return self.mount.index_name

    def split(self, x: float) -> tuple[float, float, float]:
        """(e_m, force, slope) at total deflection ``x`` (module function ``split``)."""
        return split(self.mount, self.body, x)

    def evaluate(self, x: float) -> tuple[float, float, int]:
        """Force, series slope and the mount's reported index at its own deflection."""
        em, f, k = self.split(x)
        return f, k, self.mount.evaluate(em)[2]

    def force(self, x: float) -> float:
        """The force both carry at total deflection ``x``."""
        return self.split(x)[1]

    def tangent(self, x: float) -> float:
        """The series slope at total deflection ``x``."""
        return self.split(x)[2]

    @property
    def max_slope(self) -> float:
        """The largest slope anywhere."""
        return self.combined.max_slope

    @property
    def is_zero(self) -> bool:
        """True when the mount carries no force anywhere."""
        return self.mount.is_zero

    def scaled(self, x_scale: float, f_scale: float) -> Series:
        """Both laws in other units."""
        return Series(self.mount.scaled(x_scale, f_scale), self.body.scaled(x_scale, f_scale))

    def encode(self) -> list[float]:
        """Not defined: the MJCF carries the mount's and the attachment's laws apart."""
        raise TypeError("a series law is written as its two laws (the mount's and the attachment's)")

    def pieces(self) -> tuple[tuple[float, ...], tuple[float, ...], tuple[Cubic, ...]]:
        """The combined piecewise-linear law's pieces."""
        return self.combined.pieces()


def in_series(mount: SpringLaw, body: SpringLaw | None) -> SpringLaw:
    """The law of a mount direction with its attachment ``body`` in series (``Series``), or
    the mount's own law when there is no attachment stiffness (a rigid body side)."""
    if body is None:
        return mount
    if not (isinstance(mount, Curve) and isinstance(body, Curve)):
        raise TypeError("a series law joins two piecewise-linear laws")
    return Series(mount, body)


class PackedLaws:
    """Many spring laws of any class as one padded piecewise-cubic table: row i is law i.

    The one form the solvers evaluate (numpy here, the compiled kernels the same arrays).
    Segments are half-open on the left: the segment of x is the number of breakpoints below
    it.  On segment j of law i, with t = x - origins[i, j] and (c3, c2, c1, c0) =
    coefficients[i, j], F = ((c3 t + c2) t + c1) t + c0 and dF/dx = (3 c3 t + 2 c2) t + c1.

    Attributes:
        breakpoints: (n, m) every law's breakpoints, padded with +inf (m the most of any law).
        origins: (n, m + 1) the t = 0 point of each segment (0 for piecewise-linear laws).
        coefficients: (n, m + 1, 4) the cubics (c3, c2, c1, c0), padded with zeros.
        cubic: True when some law has a non-zero c3 or c2 (else the evaluation skips them).
    """

    def __init__(self, curves: Sequence[SpringLaw]):
        n = len(curves)
        pieces = [c.pieces() for c in curves]
        m = max((len(bp) for bp, _, _ in pieces), default=0)
        self.breakpoints = np.full((n, m), np.inf)
        self.origins = np.zeros((n, m + 1))
        self.coefficients = np.zeros((n, m + 1, 4))
        for i, (bp, origins, cubics) in enumerate(pieces):
            self.breakpoints[i, :len(bp)] = bp
            self.origins[i, :len(origins)] = origins
            self.coefficients[i, :len(cubics)] = cubics
        self.cubic = bool(np.any(self.coefficients[..., :2] != 0.0))
        self._rows = np.arange(n)

    def segments(self, x: np.ndarray) -> np.ndarray:
        """0-based segment of each deflection x (..., n)."""
        return np.add.reduce(x[..., None] > self.breakpoints, axis=-1, dtype=np.intp)  # count_nonzero, fewer calls

    def evaluate_in(self, x: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forces and slopes with each law held on segment ``j`` (0-based): that segment's
        cubic (or straight line) continued, whatever x is."""
        c = self.coefficients[self._rows, j]
        if not self.cubic:  # every law piecewise linear: F = k x + D, origin 0
            k = c[..., 2]
            return k * x + c[..., 3], k
        t = x - self.origins[self._rows, j]
        c3, c2, c1, c0 = c[..., 0], c[..., 1], c[..., 2], c[..., 3]
        return ((c3 * t + c2) * t + c1) * t + c0, (3.0 * c3 * t + 2.0 * c2) * t + c1

    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Forces, slopes and 0-based segments at x (..., n)."""
        j = self.segments(x)
        f, k = self.evaluate_in(x, j)
        return f, k, j


class CurveSet:
    """Many spring laws evaluated together: column i of every array belongs to law i.

    Every law is evaluated from one ``PackedLaws`` table (``packed``), whatever its class,
    and seen through ``scale_forces``: forces times ``force`` (n,) and, with ``tangent``
    (n,), slopes times that factor about the forces ``reference`` (n,) (default: neither;
    ``scaled`` gives the same laws with other factors).  Segments, indices and data ranges
    are the laws' own (scaling does not move the breakpoints).

    Attributes:
        curves: the laws, in column order.
        packed: their packed piecewise-cubic form.
        force, tangent, reference: the scaling (``scale_forces``); 1.0, None, None: none.
        range_base: (n,) the reported index of each law's first segment.
        origin_slopes: (n,) each law's slope at zero deflection (k3), times ``force``.
        data_low, data_high: (n,) the deflections each law's data covers.
    """

    def __init__(self, curves: Sequence[SpringLaw], force: np.ndarray | float = 1.0,
                 tangent: np.ndarray | None = None, reference: np.ndarray | None = None, *,
                 packed: PackedLaws | None = None):
        """``packed``: the laws' packed form when the caller has it (``scaled`` shares it)."""
        self.curves = tuple(curves)
        n = len(self.curves)
        self.force: np.ndarray | float = force if isinstance(force, float) else np.asarray(force, dtype=float)
        self.tangent = None if tangent is None else np.asarray(tangent, dtype=float)
        self.reference = None if reference is None else np.asarray(reference, dtype=float)
        self.range_base = np.array([c.range_base for c in self.curves], dtype=np.int64)
        slopes = np.array([c.origin_slope for c in self.curves])
        self.origin_slopes = slopes if isinstance(force, float) and force == 1.0 else \
            scale_forces(np.zeros_like(slopes), slopes, self.force)[1]
        self.data_low = np.array([c.data_range[0] for c in self.curves], dtype=float).reshape(n)
        self.data_high = np.array([c.data_range[1] for c in self.curves], dtype=float).reshape(n)
        self.packed = packed if packed is not None else PackedLaws(self.curves)

    def scaled(self, force: np.ndarray | float = 1.0, tangent: np.ndarray | None = None,
               reference: np.ndarray | None = None) -> CurveSet:
        """The same laws (the packed form shared) seen through other factors (``scale_forces``)."""
        return CurveSet(self.curves, force, tangent, reference, packed=self.packed)

    def _scaled(self, f: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return scale_forces(f, k, self.force, self.tangent, self.reference)

    def segments(self, x: np.ndarray) -> np.ndarray:
        """Segment index (0-based) of each deflection; x is (n,) or a batch (..., n)."""
        return self.packed.segments(x)

    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Forces, slopes and reported indices (Table 1 range or segment) at x (..., n)."""
        f, k, j = self.packed.evaluate(x)
        return (*self._scaled(f, k), j + self.range_base)

    def evaluate_in(self, x: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forces and slopes with each law held on segment ``j`` (0-based), whatever x is:
        the fixed-range system of the paper's range iteration (steps 3 and 6)."""
        return self._scaled(*self.packed.evaluate_in(x, j))

    def beyond_data(self, x: np.ndarray) -> np.ndarray:
        """True where a deflection x (..., n) lies outside its law's data."""
        return (x < self.data_low) | (x > self.data_high)


def scale_forces(f: np.ndarray, k: np.ndarray, force: np.ndarray | float = 1.0, tangent: np.ndarray | None = None,
                 reference: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The one scaling of spring forces f and slopes k (..., n): every force and slope times
    ``force`` (what scaling a curve's forces in the file does: F' = c F), then, with
    ``tangent``, every slope times that factor about the forces ``reference`` at an operating
    point: F'' = F_ref + s (F' - F_ref), k'' = s k' (the dynamic stiffness of rubber, for
    modes: at the operating point the force is unchanged and the tangent is s times the
    curve's).  Arrays broadcast over the leading axes."""
    if not (isinstance(force, float) and force == 1.0):
        f, k = f * force, k * force
    if tangent is not None:
        f, k = reference + tangent * (f - reference), k * tangent
    return f, k
