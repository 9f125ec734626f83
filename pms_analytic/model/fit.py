"""Fitting the paper's five-range curve (eq 3, Table 1) to measured points by least squares.

For fixed tuning points a < b <= 0 <= c < d the five-range force is linear in the five
stiffnesses (``basis``):

    F(x) = k1 phi1(x) + ... + k5 phi5(x),
    phi1 = min(x - a, 0)          phi2 = clip(x, a, b) - b      phi3 = clip(x, b, c)
    phi4 = clip(x, c, d) - c      phi5 = max(x - d, 0)

so the best k >= 0 for given tuning points is a non-negative least-squares problem
(``scipy.optimize.nnls``), and the fit searches the tuning points only: a grid over the data's
range, coordinate descent over the data's deflections from the best grid points, then
Nelder-Mead (``scipy.optimize.minimize``), each evaluation solving for k.  The curve passes through the origin and is continuous by its form.
A range that holds no data point takes the stiffness of its neighbour towards the origin.

The law passes through the origin by its form; the data need not (noise): the fit is a least-squares
fit to the data as measured.  ``zero_offset`` estimates the data's own F(0) from a local fit around
zero, with its standard error from that fit's residual scatter, so that a command can tell a rig's zero
offset (to remove) from noise (to fit through).  ``range_points`` counts the points each range of a fit
holds: a range with fewer than ``MIN_RANGE_POINTS`` is not determined by the data.

Units: whatever the points are in (mm and N, or deg and N m); the results are in the same.
scipy is imported when a fit runs, not with this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import product
from collections.abc import Callable, Sequence

import numpy as np

from pms_analytic.model.curves import Curve, five_range
from pms_analytic.model.tolerances import MIN_GAP, REFINE_TOL

GRID = 5  #: grid points per tuning-point axis of the first search (5^4 evaluations)
STARTS = 4  #: coordinate descents (each polished by Nelder-Mead), from the best grid points
MAX_ITER = 2000  #: Nelder-Mead iterations per start
#: the local fit of F(0) (``zero_offset``) uses at most this many points nearest to deflection 0,
#: those inside a window where a first fit's law has no kink (but at least ``MIN_NEAR_ZERO``)
NEAR_ZERO_POINTS = 20
MIN_NEAR_ZERO = 8
#: an F(0) of the data further from zero than noise alone would put it in this fraction of
#: files is an offset the noise cannot explain: the limit is the Student's t quantile of the
#: local fit's degrees of freedom times its standard error (about 5.2 standard errors with 15
#: degrees of freedom, 11 with 5); measured on 90,000 noisy samples of five-range and
#: progressive curves (uniform and normal noise, points 0.1-1 mm apart) noise alone passed it 3 times
FALSE_REFUSAL = 1e-4
#: a range of a fit holding fewer points than this is not determined by the data (two points
#: fix its slope exactly, with nothing left to check it against)
MIN_RANGE_POINTS = 3


@dataclass(frozen=True)
class FiveRangeFit:
    """A five-range curve fitted to measured points.

    Attributes:
        stiffness: k1..k5 (force per deflection, the points' units), each >= 0.
        tuning: a, b, c, d with a < b <= 0 <= c < d (deflection).
        rms: root-mean-square force error over the points (force).
        max_error: largest |force error| (force).
        worst_at: the deflection where it is.
        points: how many points were fitted.
    """

    stiffness: tuple[float, float, float, float, float]
    tuning: tuple[float, float, float, float]
    rms: float
    max_error: float
    worst_at: float
    points: int

    @property
    def curve(self) -> Curve:
        """The fitted five-range law (the points' units)."""
        return five_range(self.stiffness, self.tuning)


@dataclass(frozen=True)
class ZeroOffset:
    """The data's force at deflection 0, from a local fit.

    Attributes:
        value: F(0) (force).
        standard_error: its standard error from the local fit's residual scatter (force); NaN
            when the local fit has no degree of freedom left (too few points).
        dof: the local fit's degrees of freedom (points less fitted parameters).
        points: how many points the local fit used.
        window: (first, last) deflection of those points.
    """

    value: float
    standard_error: float
    dof: int
    points: int
    window: tuple[float, float]

    @property
    def sigmas(self) -> float:
        """How many standard errors noise alone exceeds in a fraction FALSE_REFUSAL of files
        (two-sided Student's t quantile at ``dof``); NaN without a standard error."""
        if not math.isfinite(self.standard_error):
            return math.nan
        from scipy.stats import t

        return float(t.ppf(1.0 - FALSE_REFUSAL / 2.0, self.dof))

    def explained_by_noise(self, floor: float) -> bool:
        """True when |value| is within ``sigmas`` standard errors of zero, or within ``floor``
        (force: the round-off of exact data); with no standard error, only ``floor``."""
        limit = max(self.sigmas * self.standard_error, floor) if math.isfinite(self.standard_error) else floor
        return abs(self.value) <= limit


def zero_offset(x: np.ndarray, f: np.ndarray, window: tuple[float, float] | None = None) -> ZeroOffset:
    """F(0) of measured points (x, f) from a least-squares fit, to the NEAR_ZERO_POINTS points
    nearest deflection 0 that lie inside ``window`` (deflections between which a first fit's
    law has no kink but at 0; None: no limit; the MIN_NEAR_ZERO nearest points when it holds
    fewer), of a quadratic on each side of zero through a common F(0)
    (F = F0 + k- x- + k+ x+ + q- x-^2 + q+ x+^2, x- = min(x, 0), x+ = max(x, 0): a kink at 0
    allowed, as the five-range law allows, and the curvature of a progressive mount followed),
    with the standard error of F0 from the residual scatter, s^2 (A^T A)^-1, s^2 the residual
    sum of squares over n - p.  Not one point: the noise of every point near zero averages
    out.  A kink inside the window inflates s (the estimate then errs towards "explained by
    noise"): give the window of a first fit's tuning points."""
    x, f = np.asarray(x, dtype=float), np.asarray(f, dtype=float)
    order = np.argsort(np.abs(x), kind="stable")
    near = order[:NEAR_ZERO_POINTS]
    if window is not None:
        near = near[(x[near] > window[0]) & (x[near] < window[1])]
        if near.size < MIN_NEAR_ZERO:
            near = order[:MIN_NEAR_ZERO]
    xs, fs = x[near], f[near]
    lo, hi = np.minimum(xs, 0.0), np.maximum(xs, 0.0)
    A = np.column_stack([np.ones_like(xs), lo, hi, lo * lo, hi * hi])
    A = A[:, np.any(A != 0.0, axis=0)]  # a side with no point has no slope
    coef, _, p, _ = np.linalg.lstsq(A, fs, rcond=None)
    n = A.shape[0]
    se = math.nan
    if n > p:
        r = A @ coef - fs
        se = float(math.sqrt(max(float(r @ r) / (n - p) * float(np.linalg.pinv(A.T @ A)[0, 0]), 0.0)))
    return ZeroOffset(float(coef[0]), se, int(n - p), int(n), (float(xs.min()), float(xs.max())))


def range_points(x: np.ndarray, tuning: Sequence[float]) -> tuple[int, int, int, int, int]:
    """How many of the deflections ``x`` lie in each Table 1 range of ``tuning`` (range 1 is
    (-inf, a], range 2 (a, b], ... range 5 (d, inf))."""
    idx = np.searchsorted(np.asarray(tuning, dtype=float), np.asarray(x, dtype=float), side="left")
    return tuple(int(n) for n in np.bincount(idx, minlength=5))  # type: ignore[return-value]


def basis(x: np.ndarray, tuning: Sequence[float]) -> np.ndarray:
    """(n, 5) matrix Phi with F = Phi k for the five-range curve of ``tuning`` (eq 3, Table
    1 written in the stiffnesses); x (n,) deflections."""
    a, b, c, d = (float(t) for t in tuning)
    x = np.asarray(x, dtype=float)
    return np.stack([np.minimum(x - a, 0.0), np.clip(x, a, b) - b, np.clip(x, b, c), np.clip(x, c, d) - c,
                     np.maximum(x - d, 0.0)], axis=1)


def _fill_empty(k: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """A stiffness whose range holds no point (its column is zero) takes its neighbour's
    towards the origin (k2 for k1, k3 for k2 and k4, k4 for k5)."""
    k = k.copy()
    empty = ~np.any(phi != 0.0, axis=0)
    for i, j in ((1, 2), (3, 2), (0, 1), (4, 3)):
        if empty[i]:
            k[i] = k[j]
    return k


def stiffness_for(x: np.ndarray, f: np.ndarray, tuning: Sequence[float]) -> tuple[np.ndarray, float]:
    """The stiffnesses k >= 0 that fit (x, f) best for fixed tuning points (least squares,
    non-negative: NNLS where the plain optimum has a negative k) and the sum of squared force
    errors."""
    phi = basis(x, tuning)
    f = np.asarray(f, dtype=float)
    k = np.linalg.lstsq(phi, f, rcond=None)[0]  # the unconstrained optimum: often already >= 0
    if np.any(k < 0.0):
        from scipy.optimize import nnls

        k = nnls(phi, f)[0]
    r = phi @ k - f
    return _fill_empty(k, phi), float(r @ r)


def _tuning(p: np.ndarray, lo: float, hi: float, gap: float) -> tuple[float, float, float, float]:
    """Tuning points from four unconstrained numbers: b in [lo, 0], a in [lo - gap, b - gap],
    c in [0, hi], d in [c + gap, hi + gap] (each a logistic share of its interval), so that
    every p gives a < b <= 0 <= c < d."""
    s = 1.0 / (1.0 + np.exp(-np.asarray(p, dtype=float)))
    b = lo * s[0]
    a = (b - gap) - (b - lo) * s[1]
    c = hi * s[2]
    d = (c + gap) + (hi - c) * s[3]
    return float(a), float(b), float(c), float(d)


def _logit(share: float) -> float:
    share = min(max(share, 1e-6), 1.0 - 1e-6)
    return math.log(share / (1.0 - share))


def _descend(cost: Callable[[Sequence[float]], float], t: list[float],
             candidates: np.ndarray) -> tuple[list[float], float]:
    """Coordinate descent over discrete positions: move one tuning point at a time to the
    candidate that lowers ``cost`` most (keeping a < b <= 0 <= c < d), until none does."""
    best = cost(t)
    improved = True
    while improved:
        improved = False
        for i in range(4):
            for x in candidates:
                trial = list(t)
                trial[i] = float(x)
                if not trial[0] < trial[1] <= 0.0 <= trial[2] < trial[3]:
                    continue
                value = cost(trial)
                if value < best * (1.0 - 1e-12):
                    t, best, improved = trial, value, True
    return t, best


def fit_five_range(points: Sequence[Sequence[float]]) -> FiveRangeFit:
    """The five-range curve (eq 3) that fits measured (deflection, force) ``points`` best in
    least squares, with a < b <= 0 <= c < d and every stiffness >= 0.

    The tuning points are searched in three stages, each evaluation solving for the best
    stiffnesses (``stiffness_for``): a grid over the data's range; from the best grid
    points, coordinate descent over the data's deflections and the midpoints between them
    (the squared error has a kink wherever a tuning point crosses a data point, so a smooth
    optimiser alone stalls between them); then Nelder-Mead in continuous positions from
    each; the best of all.  A least-squares minimum, not proven global: the error surface
    has many shallow local minima (one per pattern of data points between the tuning
    points).

    The points need not pass through the origin (the curve does: remove a rig's zero offset
    first) and need not be sorted.  ValueError for fewer than two points or points that are
    not finite."""
    from scipy.optimize import minimize

    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) < 2 or not np.all(np.isfinite(pts)):
        raise ValueError("a fit needs at least two finite (deflection, force) points")
    x, f = pts[:, 0], pts[:, 1]
    span = float(x.max() - x.min()) or 1.0
    lo = min(float(x.min()), -MIN_GAP * span)  # a one-sided test still gets a negative side
    hi = max(float(x.max()), MIN_GAP * span)
    gap = MIN_GAP * span
    xs = np.unique(x)
    candidates = np.unique(np.concatenate([xs, 0.5 * (xs[1:] + xs[:-1]), [lo - gap, 0.0, hi + gap]]))

    def cost_t(t: Sequence[float]) -> float:
        return stiffness_for(x, f, t)[1]

    def cost(p: np.ndarray) -> float:
        return cost_t(_tuning(p, lo, hi, gap))

    shares = (np.arange(GRID) + 0.5) / GRID
    starts = []
    for sb, sa, sc, sd in product(shares, repeat=4):
        t = _tuning(np.array([_logit(sb), _logit(sa), _logit(sc), _logit(sd)]), lo, hi, gap)
        starts.append((cost_t(t), t))
    starts.sort(key=lambda item: item[0])
    found = []
    for _, t0 in starts[:STARTS]:
        descended, value = _descend(cost_t, list(t0), candidates)
        found.append((value, tuple(descended)))
        p0 = np.array([_logit(share) for share in _shares(descended, lo, hi, gap)])
        r = minimize(cost, p0, method="Nelder-Mead",
                     options={"xatol": REFINE_TOL, "fatol": REFINE_TOL * float(f @ f), "maxiter": MAX_ITER})
        found.append((float(r.fun), _tuning(r.x, lo, hi, gap)))
    tuning = min(found, key=lambda item: item[0])[1]
    k, _ = stiffness_for(x, f, tuning)
    return summarise(x, f, tuple(float(v) for v in k), tuning)


def _shares(t: Sequence[float], lo: float, hi: float, gap: float) -> tuple[float, float, float, float]:
    """The inverse of ``_tuning``: the logistic shares of tuning points t."""
    a, b, c, d = t
    return (b / lo if lo else 0.5, ((b - gap) - a) / (b - lo) if b > lo else 0.5, c / hi if hi else 0.5,
            (d - c - gap) / (hi - c) if hi > c else 0.5)


def summarise(x: np.ndarray, f: np.ndarray, stiffness: Sequence[float], tuning: Sequence[float]) -> FiveRangeFit:
    """The errors of the five-range curve (stiffness, tuning) against the points (x, f):
    RMS, largest and where it is."""
    curve = five_range(stiffness, tuning)
    err = np.array([curve.force(float(v)) for v in x]) - np.asarray(f, dtype=float)
    i = int(np.argmax(np.abs(err)))
    return FiveRangeFit(tuple(float(v) for v in stiffness), tuple(float(v) for v in tuning),  # type: ignore[arg-type]
                        float(np.sqrt(np.mean(err**2))), float(abs(err[i])), float(x[i]), len(x))
