"""Measured curve data: a test rig's (deflection, force) rows, loops and their branches.

A rig exports a CSV of force against deflection (docs/model-format.md, "Measured curves"):
``#`` starts a comment, the first other line may be a header (a line with no number in it),
then rows ``deflection,force``.  Often the rig loads the mount and then unloads it, so the
deflection rises and then falls: a *loop*, whose two *branches* differ by the rubber's
hysteresis.  This module turns rows into the points of one curve:

- ``parse_csv(text)``: the rows of a CSV text, each with its line number;
- ``rows_from_points(pairs)``: inline ``points`` as rows (named ``points[i]``);
- ``split_loop(rows)``: the loading and unloading branches of a loop, or the rows alone;
- ``curve_points(rows, branch)``: the points of the curve (deflections increasing, forces
  not decreasing), from a branch of a loop or the mean of both.

Pure functions on numbers in the file's units: nothing here reads a file or knows a unit.
A problem raises ``CurveDataError`` whose message names the row ("line 7: ..."); the model
reader adds the model file, the key and the CSV file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

BRANCHES: tuple[str, ...] = ("loading", "unloading", "mean")  #: the branches of a loop


class CurveDataError(ValueError):
    """A problem in measured curve data; the message names the row.

    Attributes:
        key: the model-file key the problem belongs to ('branch'), or None for the data
            itself (the ``file`` or ``points``)."""

    def __init__(self, message: str, key: str | None = None):
        super().__init__(message)
        self.key = key


@dataclass(frozen=True)
class Row:
    """One measured point.

    Attributes:
        deflection: in the file's unit (mm or deg).
        force: in the file's unit (N or N m).
        where: the row in words: 'line 7' (a CSV file) or 'points[3]' (inline points).
    """

    deflection: float
    force: float
    where: str


def _number(text: str, where: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise CurveDataError(f"{where}: the {what} {text.strip()!r} is not a number") from None
    if not math.isfinite(value):
        raise CurveDataError(f"{where}: the {what} {text.strip()!r} is not a finite number")
    return value


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def parse_csv(text: str) -> list[Row]:
    """The rows of a rig's CSV ``text``: ``#`` to the end of a line is a comment, blank lines
    are skipped, the first other line is a header when none of its fields is a number, and
    every other line is ``deflection,force`` (two comma-separated finite numbers).

    Raises CurveDataError naming the line: a bad number, NaN or inf, a wrong number of
    columns, or no data row at all."""
    rows: list[Row] = []
    first = True
    for number, line in enumerate(text.lstrip("\ufeff").splitlines(), start=1):
        body = line.split("#", 1)[0].strip()
        if not body:
            continue
        fields = body.split(",")
        if first and not any(_is_number(f) for f in fields):
            first = False
            continue  # the header
        first = False
        where = f"line {number}"
        if len(fields) != 2:
            shape = "too many" if len(fields) > 2 else "too few"
            raise CurveDataError(f"{where}: {shape} columns: expected 2 (deflection, force) separated by a comma, "
                                 f"found {len(fields)}: {body!r}")
        rows.append(Row(_number(fields[0], where, "deflection"), _number(fields[1], where, "force"), where))
    if not rows:
        raise CurveDataError("no data rows (an empty file, or only comments and a header)")
    return rows


def rows_from_points(pairs: Sequence[Sequence[float]]) -> list[Row]:
    """Inline ``points`` [[deflection, force], ...] as rows named ``points[i]``."""
    return [Row(float(p[0]), float(p[1]), f"points[{i}]") for i, p in enumerate(pairs)]


def split_loop(rows: Sequence[Row]) -> tuple[list[Row], list[Row] | None]:
    """(rows, None) when the deflections increase throughout; (loading, unloading) when they
    rise and then fall once (a loop): loading = the rows up to the turning point, unloading =
    the rows from it on, reversed so that its deflections increase too (the turning point
    belongs to both).  Anything else (a deflection repeated, or falling and rising again)
    raises CurveDataError naming the row."""
    turn = None
    for i in range(1, len(rows)):
        prev, row = rows[i - 1], rows[i]
        if row.deflection == prev.deflection:
            raise CurveDataError(f"{row.where}: the deflection {row.deflection:g} repeats {prev.where}: "
                                 "deflections must increase (or rise and then fall once: a loading/unloading loop)")
        falling = row.deflection < prev.deflection
        if turn is None and falling:
            turn = i - 1
        elif turn is not None and not falling:
            raise CurveDataError(f"{row.where}: the deflection {row.deflection:g} rises again after falling from "
                                 f"{rows[turn].deflection:g} ({rows[turn].where}): deflections must increase (or rise "
                                 "and then fall once: a loading/unloading loop)")
    if turn is None:
        return list(rows), None
    return list(rows[: turn + 1]), list(reversed(rows[turn:]))


def _check_forces(rows: Sequence[Row], unloading: bool) -> None:
    """Forces must not decrease as the deflection increases (rows in increasing deflection)."""
    for lower, upper in zip(rows, rows[1:]):
        if upper.force < lower.force:
            if unloading:  # in the file the deflection falls: upper comes first
                raise CurveDataError(f"{lower.where}: the force {lower.force:g} is above {upper.force:g} "
                                     f"({upper.where}) although the deflection falls (unloading branch): negative "
                                     "stiffness: the force must not decrease as the deflection increases")
            raise CurveDataError(f"{upper.where}: the force {upper.force:g} is below {lower.force:g} ({lower.where}): "
                                 "negative stiffness: the force must not decrease as the deflection increases")


def mean_branch(loading: Sequence[Row], unloading: Sequence[Row]) -> list[tuple[float, float]]:
    """The mean of the two branches, each interpolated linearly, at every deflection of
    either branch where both have data (their common range).  A mean of two straight-line
    curves is a straight-line curve with the knots of both, so with linear interpolation
    this is exactly the mean curve."""
    xl = np.array([r.deflection for r in loading])
    fl = np.array([r.force for r in loading])
    xu = np.array([r.deflection for r in unloading])
    fu = np.array([r.force for r in unloading])
    lo, hi = max(xl[0], xu[0]), min(xl[-1], xu[-1])
    xs = np.unique(np.concatenate([xl, xu]))
    xs = xs[(xs >= lo) & (xs <= hi)]
    if xs.size < 2:
        raise CurveDataError(f"the loading and unloading branches share no range of deflection "
                             f"(loading {xl[0]:g} to {xl[-1]:g}, unloading {xu[0]:g} to {xu[-1]:g}): "
                             "no mean", "branch")
    mean = 0.5 * (np.interp(xs, xl, fl) + np.interp(xs, xu, fu))
    return [(float(x), float(f)) for x, f in zip(xs, mean)]


def curve_points(rows: Sequence[Row], branch: str | None) -> list[tuple[float, float]]:
    """The (deflection, force) points of one curve from measured ``rows``.

    Args:
        rows: the measured rows in their order (a file's, or inline points).
        branch: None for data whose deflections increase throughout; for a loop 'loading',
            'unloading' or 'mean' (the mean of both branches, see ``mean_branch``).

    Raises CurveDataError: fewer than two rows; deflections that neither increase nor form
    one loop; a force that decreases as the deflection increases (on the branch used); a
    loop without ``branch`` (key 'branch'), or ``branch`` on data that is not a loop."""
    if len(rows) < 2:
        raise CurveDataError(f"needs at least two points, found {len(rows)}" + (f" ({rows[0].where})" if rows else ""))
    if branch is not None and branch not in BRANCHES:
        raise CurveDataError(f"must be one of {', '.join(map(repr, BRANCHES))}, got {branch!r}", "branch")
    loading, unloading = split_loop(rows)
    if unloading is None:
        if branch is not None:
            raise CurveDataError(f"the data is not a loop (its deflections increase throughout): `branch = {branch!r}` "
                                 "applies only to a loading/unloading loop; remove it", "branch")
        _check_forces(loading, False)
        return [(r.deflection, r.force) for r in loading]
    top = loading[-1]
    if branch is None:
        raise CurveDataError(f"the deflections rise to {top.deflection:g} ({top.where}) and then fall: a "
                             "loading/unloading loop, not one curve (deflections must increase); choose its branch "
                             "with `branch = \"loading\"`, `\"unloading\"` or `\"mean\"`")
    if len(unloading) < 2 or len(loading) < 2:
        raise CurveDataError(f"the loop turns at its {'first' if len(loading) < 2 else 'last'} point ({top.where}): "
                             "one branch has a single point")
    _check_forces(loading, False)
    _check_forces(unloading, True)
    if branch == "loading":
        return [(r.deflection, r.force) for r in loading]
    if branch == "unloading":
        return [(r.deflection, r.force) for r in unloading]
    return mean_branch(loading, unloading)
