"""Measured curve data: a test rig's (deflection, force) rows, loops and their branches.

A rig exports a CSV of force against deflection (docs/model-format.md, "Measured curves"):
``#`` starts a comment, the first other line may be a header (a line with no number in it),
then rows ``deflection,force``; a spreadsheet's European export (``;`` or a tab between the
columns, a decimal comma) is read too.  The rig may record the stroke in either direction,
and often it strokes the mount one way and back: a *loop*, whose two *branches* (the rows of
rising deflection and those of falling deflection) differ by the rubber's hysteresis.  This
module turns rows into the points of one curve:

- ``parse_csv(text)``: the rows of a CSV text, each with its line number;
- ``rows_from_points(pairs)``: inline ``points`` as rows (named ``points[i]``);
- ``split_loop(rows)``: the rising and falling branches of a loop, or the rows alone (in
  increasing deflection: a file recorded with falling deflection is read backwards);
- ``curve_points(rows, branch)``: the points of the curve (deflections increasing, forces
  not decreasing), from a branch of a loop or the mean of both.

Pure functions on numbers in the file's units: nothing here reads a file or knows a unit.
A problem raises ``CurveDataError`` whose message names the row ("line 7: ...") and quotes at
most the offending field, cut to ``QUOTE_CHARS`` characters; the model reader adds the model
file, the key and the CSV file.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from collections.abc import Sequence

import numpy as np

from pms_analytic.model.tolerances import DEFLECTION_RESOLUTION

#: the branches of a loop: the rows of rising deflection, those of falling deflection, or the
#: mean of both; then the older names of the first two, still accepted
BRANCHES: tuple[str, ...] = ("rising", "falling", "mean", "loading", "unloading")
#: older branch names -> what they name ('loading' was the rising stroke, whatever the mount)
BRANCH_ALIASES: dict[str, str] = {"loading": "rising", "unloading": "falling"}
QUOTE_CHARS = 30  #: a field quoted in a message is cut to this many characters
SEPARATORS = (";", "\t", ",")  #: column separators, in the order they are looked for in a row
#: a number as a rig writes it: digits with an optional decimal point and exponent (no
#: underscores, no hex, no words other than nan and inf, which are refused as not finite)
_NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?|[+-]?(nan|inf|infinity)", re.IGNORECASE)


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


def quoted(text: str) -> str:
    """``text`` quoted for a message, cut to QUOTE_CHARS characters ('...' marks the cut)."""
    text = text.strip()
    return repr(text if len(text) <= QUOTE_CHARS else text[:QUOTE_CHARS] + "...")


def _plain(text: str, decimal_comma: bool) -> str:
    text = text.strip()
    return text.replace(",", ".", 1) if decimal_comma and text.count(",") == 1 and "." not in text else text


def _number(text: str, where: str, what: str, decimal_comma: bool = False) -> float:
    plain = _plain(text, decimal_comma)
    if not _NUMBER.fullmatch(plain):
        raise CurveDataError(f"{where}: the {what} {quoted(text)} is not a number")
    value = float(plain)
    if not math.isfinite(value):
        raise CurveDataError(f"{where}: the {what} {quoted(text)} is not a finite number")
    return value


def _is_number(text: str) -> bool:
    return _NUMBER.fullmatch(_plain(text, True)) is not None


def _separator(body: str) -> str:
    return next((s for s in SEPARATORS if s in body), ",")


def _describe(sep: str) -> str:
    return {";": "';'", "\t": "a tab", ",": "a comma"}[sep]


def parse_csv(text: str) -> list[Row]:
    """The rows of a rig's CSV ``text``: ``#`` to the end of a line is a comment, blank lines
    are skipped, the first other line is a header when none of its fields is a number, and
    every other line is ``deflection,force`` (two finite numbers).  The separator is that of
    the first data row: ``;``, a tab or a comma (in that order of precedence); with ``;`` or a
    tab a comma inside a number is its decimal comma (``-1,5;-120,3``).

    Raises CurveDataError naming the line: a bad number (quoted, cut short), NaN or inf, a
    wrong number of columns (not quoted: a file that is not a rig's CSV is described), or no
    data row at all."""
    rows: list[Row] = []
    first = True
    sep = None
    for number, line in enumerate(text.lstrip("\ufeff").splitlines(), start=1):
        body = line.split("#", 1)[0].strip()
        if not body:
            continue
        if first and not any(_is_number(f) for f in re.split("[;\t,]", body)):
            first = False
            continue  # the header
        first = False
        sep = sep or _separator(body)
        fields = body.split(sep)
        where = f"line {number}"
        if len(fields) != 2:
            shape = "too many" if len(fields) > 2 else "too few"
            what = ("not a CSV of (deflection, force) numbers: " if not rows else "") + f"{shape} columns"
            raise CurveDataError(f"{where}: {what}: expected 2 (deflection, force) separated by {_describe(sep)}, "
                                 f"found {len(fields)} ({len(body)} characters)")
        comma = sep != ","
        rows.append(Row(_number(fields[0], where, "deflection", comma), _number(fields[1], where, "force", comma),
                        where))
    if not rows:
        raise CurveDataError("no data rows (an empty file, or only comments and a header)")
    return rows


def rows_from_points(pairs: Sequence[Sequence[float]]) -> list[Row]:
    """Inline ``points`` [[deflection, force], ...] as rows named ``points[i]``."""
    return [Row(float(p[0]), float(p[1]), f"points[{i}]") for i, p in enumerate(pairs)]


def split_loop(rows: Sequence[Row]) -> tuple[list[Row], list[Row] | None]:
    """The rows as branches in increasing deflection: (rows, None) when the deflection moves
    one way throughout (rising, or falling: then the rows reversed); (rising, falling) when
    it changes direction once (a loop, either way round): each branch the rows of one
    direction, the falling one reversed so that its deflections increase too (the turning
    point belongs to both).  Anything else (a deflection repeated, or a second change of
    direction) raises CurveDataError naming the row."""
    turn = None
    first_falling = None
    for i in range(1, len(rows)):
        prev, row = rows[i - 1], rows[i]
        if row.deflection == prev.deflection:
            raise CurveDataError(f"{row.where}: the deflection {row.deflection:g} repeats {prev.where}: "
                                 "deflections must increase or decrease (or change direction once: a loop)")
        falling = row.deflection < prev.deflection
        if first_falling is None:
            first_falling = falling
        elif turn is None and falling != first_falling:
            turn = i - 1
        elif turn is not None and falling == first_falling:
            again = "falls" if falling else "rises"
            raise CurveDataError(f"{row.where}: the deflection {row.deflection:g} {again} again after turning at "
                                 f"{rows[turn].deflection:g} ({rows[turn].where}): a file holds one stroke or one "
                                 "loop (the deflection changes direction at most once)")
    if turn is None:
        return (list(reversed(rows)) if first_falling else list(rows)), None
    one, other = list(rows[: turn + 1]), list(rows[turn:])
    return (other, list(reversed(one))) if first_falling else (one, list(reversed(other)))


def _check_spacing(rows: Sequence[Row], span: float) -> None:
    """Consecutive deflections (increasing) at least DEFLECTION_RESOLUTION x span apart."""
    for lower, upper in zip(rows, rows[1:]):
        if upper.deflection - lower.deflection <= DEFLECTION_RESOLUTION * span:
            raise CurveDataError(f"{upper.where}: the deflection {upper.deflection!r} is closer to "
                                 f"{lower.deflection!r} ({lower.where}) than {DEFLECTION_RESOLUTION:g} of the data's "
                                 f"span ({span:g}): a rig does not resolve that; remove one of the two points")


def _check_forces(rows: Sequence[Row], falling: bool) -> None:
    """Forces must not decrease as the deflection increases (rows in increasing deflection)."""
    for lower, upper in zip(rows, rows[1:]):
        if upper.force < lower.force:
            if falling:  # in the file the deflection falls: upper comes first
                raise CurveDataError(f"{lower.where}: the force {lower.force:g} is above {upper.force:g} "
                                     f"({upper.where}) although the deflection falls: negative "
                                     "stiffness: the force must not decrease as the deflection increases")
            raise CurveDataError(f"{upper.where}: the force {upper.force:g} is below {lower.force:g} ({lower.where}): "
                                 "negative stiffness: the force must not decrease as the deflection increases")


def mean_branch(rising: Sequence[Row], falling: Sequence[Row]) -> list[tuple[float, float]]:
    """The mean of the two branches, each interpolated linearly, at every deflection of
    either branch where both have data (their common range); deflections of the two
    branches closer than DEFLECTION_RESOLUTION x the span count as one (the first).  A mean
    of two straight-line curves is a straight-line curve with the knots of both, so with
    linear interpolation this is exactly the mean curve."""
    xl = np.array([r.deflection for r in rising])
    fl = np.array([r.force for r in rising])
    xu = np.array([r.deflection for r in falling])
    fu = np.array([r.force for r in falling])
    lo, hi = max(xl[0], xu[0]), min(xl[-1], xu[-1])
    xs = np.unique(np.concatenate([xl, xu]))
    xs = xs[(xs >= lo) & (xs <= hi)]
    if xs.size:
        keep = np.concatenate([[True], np.diff(xs) > DEFLECTION_RESOLUTION * (xs[-1] - xs[0])])
        xs = xs[keep]
    if xs.size < 2:
        raise CurveDataError(f"the rising and falling branches share no range of deflection "
                             f"(rising {xl[0]:g} to {xl[-1]:g}, falling {xu[0]:g} to {xu[-1]:g}): "
                             "no mean", "branch")
    mean = 0.5 * (np.interp(xs, xl, fl) + np.interp(xs, xu, fu))
    return [(float(x), float(f)) for x, f in zip(xs, mean)]


def branch_name(branch: str | None) -> str | None:
    """The branch a ``branch`` value names: 'rising', 'falling' or 'mean' (the older
    'loading' and 'unloading' are 'rising' and 'falling'); None stays None."""
    return BRANCH_ALIASES.get(branch, branch) if branch is not None else None


def curve_points(rows: Sequence[Row], branch: str | None) -> list[tuple[float, float]]:
    """The (deflection, force) points of one curve from measured ``rows``.

    Args:
        rows: the measured rows in their order (a file's, or inline points).
        branch: None for data whose deflection moves one way throughout (rising or falling);
            for a loop 'rising', 'falling' or 'mean' (the mean of both branches, see
            ``mean_branch``); 'loading' and 'unloading' are the older names of the first two.

    Raises CurveDataError: fewer than two rows; deflections that neither move one way nor
    form one loop, or that lie closer than DEFLECTION_RESOLUTION x their span; a force that
    decreases as the deflection increases (on the branch used); a loop without ``branch``
    (key 'branch'), or ``branch`` on data that is not a loop."""
    if len(rows) < 2:
        raise CurveDataError(f"needs at least two points, found {len(rows)}" + (f" ({rows[0].where})" if rows else ""))
    if branch is not None and branch not in BRANCHES:
        raise CurveDataError(f"must be one of {', '.join(map(repr, BRANCHES))}, got {quoted(str(branch))}", "branch")
    branch = branch_name(branch)
    rising, falling = split_loop(rows)
    xs = [r.deflection for r in rows]
    span = max(xs) - min(xs)
    if falling is None:
        way = "fall" if rows[0].deflection > rows[-1].deflection else "rise"
        if branch is not None:
            raise CurveDataError(f"the data is not a loop (its deflections {way} throughout: one branch): "
                                 f"`branch = {branch!r}` applies only to a loop (deflections that change direction); "
                                 "remove it", "branch")
        _check_spacing(rising, span)
        _check_forces(rising, way == "fall")
        return [(r.deflection, r.force) for r in rising]
    turning = rising[-1] if rows[0].deflection < rows[1].deflection else rising[0]
    if branch is None:
        first, then = ("rise", "fall") if turning is rising[-1] else ("fall", "rise")
        raise CurveDataError(f"the deflections {first} to {turning.deflection:g} ({turning.where}) and then {then}: "
                             "a loop (a rising and a falling branch), not one curve; choose its branch with "
                             "`branch = \"rising\"`, `\"falling\"` or `\"mean\"`")
    if len(falling) < 2 or len(rising) < 2:
        raise CurveDataError(f"the loop turns at its {'first' if turning.where == rows[0].where else 'last'} point "
                             f"({turning.where}): one branch has a single point")
    for part in (rising, falling):
        _check_spacing(part, span)
    _check_forces(rising, False)
    _check_forces(falling, True)
    if branch == "rising":
        return [(r.deflection, r.force) for r in rising]
    if branch == "falling":
        return [(r.deflection, r.force) for r in falling]
    return mean_branch(rising, falling)
