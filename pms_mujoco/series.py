"""A mount direction in series with its attachment (``body_side``), MuJoCo's own code.

The independent check does not reuse the analytic package's split (``curves.Series``): it
solves the force balance of the massless node between a mount and its attachment itself,
by the Illinois variant of regula falsi on the bracket between 0 and the total deflection
x, where g(e_m) = f_m(e_m) - f_b(x - e_m) changes sign (both laws pass through the origin and
never fall; the attachment's slope is positive, so g rises strictly and has one root).

``MjSeries`` is the pair as a spring law of the total deflection (what the mount-force
callback evaluates); ``own`` gives the mount's own deflection, which the results report.
The compiled callback (``compiled_forces``) has no packed form of it: a system with one
runs the Python callback.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pms_analytic.model.curves import Cubic, SpringLaw

__all__ = ["MjSeries", "node_split", "with_body_side"]

ILLINOIS_STEPS = 400  #: the most regula-falsi steps of one split (it needs far fewer)


def node_split(mount: SpringLaw, body: SpringLaw, x: float) -> float:
    """The mount's own deflection e_m at total deflection ``x``: f_m(e_m) = f_b(x - e_m), by
    Illinois regula falsi on [min(0, x), max(0, x)]."""
    if x == 0.0:
        return 0.0
    a, b = (0.0, x) if x > 0.0 else (x, 0.0)
    ga = mount.force(a) - body.force(x - a)
    gb = mount.force(b) - body.force(x - b)
    if ga >= 0.0:
        return a
    if gb <= 0.0:
        return b
    side = 0
    for _ in range(ILLINOIS_STEPS):
        c = (a * gb - b * ga) / (gb - ga)
        if not a < c < b:
            c = 0.5 * (a + b)
        gc = mount.force(c) - body.force(x - c)
        if gc == 0.0 or b - a <= 4e-16 * abs(x):
            return c
        if gc < 0.0:
            a, ga = c, gc
            if side == -1:
                gb *= 0.5
            side = -1
        else:
            b, gb = c, gc
            if side == 1:
                ga *= 0.5
            side = 1
    return 0.5 * (a + b)


@dataclass(frozen=True)
class MjSeries(SpringLaw):
    """A mount's law ``mount`` in series with its attachment's ``body``, as a law of the total
    deflection (see the module docstring).  Reports the mount's own index and data."""

    mount: SpringLaw
    body: SpringLaw

    def __post_init__(self) -> None:
        object.__setattr__(self, "breakpoints", ())
        object.__setattr__(self, "measured", ())

    def own(self, x: float) -> float:
        """The mount's own deflection at total deflection ``x``."""
        return node_split(self.mount, self.body, x)

    @property
    def kind(self) -> str:
        """The mount's kind."""
        return self.mount.kind

    @property
    def data_range(self) -> tuple[float, float]:
        """Not used: ``beyond_data`` asks both laws at their own deflections."""
        return -math.inf, math.inf

    def beyond_data(self, x: float) -> bool:
        """True when the mount's or the attachment's own deflection lies beyond its data."""
        em = self.own(x)
        return self.mount.beyond_data(em) or self.body.beyond_data(x - em)

    @property
    def range_base(self) -> int:
        """The mount's."""
        return self.mount.range_base

    @property
    def index_name(self) -> str:
        """The mount's."""
        return self.mount.index_name

    def evaluate(self, x: float) -> tuple[float, float, int]:
        """Force, series slope and the mount's index at its own deflection."""
        em = self.own(x)
        f, km, j = self.mount.evaluate(em)
        kb = self.body.tangent(x - em)
        return f, (km * kb / (km + kb) if km > 0.0 else 0.0), j

    def force(self, x: float) -> float:
        """The force the pair carries at total deflection ``x``."""
        return self.mount.force(self.own(x))

    def tangent(self, x: float) -> float:
        """1 / (1/k_m + 1/k_b) at the split of ``x``."""
        return self.evaluate(x)[1]

    @property
    def max_slope(self) -> float:
        """At most the series of the two largest slopes."""
        km, kb = self.mount.max_slope, self.body.max_slope
        return km * kb / (km + kb) if km > 0.0 else 0.0

    @property
    def origin_slope(self) -> float:
        """The series slope at zero deflection."""
        return self.tangent(0.0)

    @property
    def is_zero(self) -> bool:
        """True when the mount carries no force."""
        return self.mount.is_zero

    def scaled(self, x_scale: float, f_scale: float) -> MjSeries:
        """Both laws in other units."""
        return MjSeries(self.mount.scaled(x_scale, f_scale), self.body.scaled(x_scale, f_scale))

    def encode(self) -> list[float]:
        """Not defined: the MJCF carries the two laws apart."""
        raise TypeError("a series pair is written as its two laws")

    def pieces(self) -> tuple[tuple[float, ...], tuple[float, ...], tuple[Cubic, ...]]:
        """Not defined: the compiled callback does not take a series pair."""
        raise TypeError("a series pair has no packed piecewise-cubic form")


def with_body_side(laws: tuple[SpringLaw, ...], body: tuple[SpringLaw | None, ...]) -> tuple[SpringLaw, ...]:
    """``laws`` with each direction that has an attachment law in ``body`` turned into an
    ``MjSeries``."""
    return tuple(law if b is None else MjSeries(law, b) for law, b in zip(laws, body))
