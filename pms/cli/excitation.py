"""The excitation and frequencies of ``pms frf`` from its command line: ``value_list`` (the
argparse type of --frequencies and --rpm) and ``excitation_from(args)``, which checks what only
the command line can get wrong (flags that do not go together, values outside their physical
range) and calls the constructors of ``pms_analytic.linear.excitation``."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import NoReturn

import numpy as np

from pms_analytic.linear import excitation
from pms_analytic.linear.excitation import Excitation
from pms_analytic.model.model import LIMITS, Model

MAX_FREQUENCIES = 100_000  #: a longer list is refused (a typo in the step)


def value_list(text: str, what: str = "value") -> np.ndarray:
    """argparse type: a comma-separated list of numbers >= 0, or START:STOP:STEP (the stop
    included when it falls on a step; STEP > 0, STOP >= START)."""

    def one(s: str) -> float:
        try:
            x = float(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: '{s}' in '{text}'") from None
        if not math.isfinite(x) or x < 0:
            raise argparse.ArgumentTypeError(f"each {what} must be a finite number >= 0, got '{s}'")
        return x

    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise argparse.ArgumentTypeError(f"a range is START:STOP:STEP, got '{text}'")
        start, stop, step = (one(p) for p in parts)
        if not step > 0 or stop < start:
            raise argparse.ArgumentTypeError(f"a range needs STEP > 0 and STOP >= START, got '{text}'")
        steps = (stop - start) / step * (1 + 1e-12) + 1e-9
        if not steps < MAX_FREQUENCIES:  # also inf: a step far below the span
            many = f"{steps + 1:.3g}" if math.isfinite(steps) else f"more than {MAX_FREQUENCIES}"
            raise argparse.ArgumentTypeError(f"'{text}' gives {many} values (at most {MAX_FREQUENCIES}: a larger STEP "
                                             "or a shorter range)")
        return start + step * np.arange(int(math.floor(steps)) + 1)
    values = [one(s) for s in text.split(",") if s.strip()]
    if not values:
        raise argparse.ArgumentTypeError(f"no {what} in '{text}'")
    if len(values) > MAX_FREQUENCIES:
        raise argparse.ArgumentTypeError(f"{len(values)} values (at most {MAX_FREQUENCIES})")
    return np.array(values)


def base_motion(text: str) -> excitation.GroundMotion:
    """argparse type of --base-displacement and --base-acceleration: ``[MOUNT:]X,Y,Z[@PHASE]``
    (amplitudes along Xp, Yp, Zp; the phase in deg); without MOUNT every attachment to the
    body moves so, in phase (a body shake)."""
    name, _, rest = text.rpartition(":")
    vector, _, phase = rest.partition("@")
    try:
        values = [float(v) for v in vector.split(",")]
        ph = float(phase) if phase.strip() else 0.0
    except ValueError:
        raise argparse.ArgumentTypeError(f"a base motion is [MOUNT:]X,Y,Z[@PHASE_DEG], got '{text}'") from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values + [ph]):
        raise argparse.ArgumentTypeError(f"a base motion needs three finite amplitudes X,Y,Z, got '{text}'")
    if not any(values):
        raise argparse.ArgumentTypeError(f"a base motion must not be zero, got '{text}'")
    return excitation.GroundMotion(name.strip() or None, (values[0], values[1], values[2]), ph)


def excitation_from(args: argparse.Namespace, model: Model, fail: Callable[[str], NoReturn]) -> Excitation:
    """The excitation and the frequencies named on the command line (``fail(message)`` for a
    usage mistake: one line, exit 2; also for an excitation that is zero at every frequency:
    there is no response to report, and no transmissibility)."""
    exc = _excitation(args, model, fail)
    if not np.any(exc.amplitude > 0):
        flag = "--" + exc.kind.replace("_", "-")
        fail(f"{flag}: the excitation is zero at every frequency ({exc.description}): nothing to respond to")
    return exc


def _excitation(args: argparse.Namespace, model: Model, fail: Callable[[str], NoReturn]) -> Excitation:
    order = args.order
    base = [(k, v) for k in excitation.BASE_KINDS for v in [getattr(args, k, None)] if v]
    if base:
        kind, motions = base[0]
        flag = "--" + kind.replace("_", "-")
        if args.crosscheck:
            fail(f"{flag}: --crosscheck does not drive the body in MuJoCo yet (the analytic answer only)")
        if args.cylinder_axis is not None:
            fail("--cylinder-axis goes with --inline4")
        try:
            return excitation.base_excitation(kind, motions, excitation.band(args.frequencies, args.rpm, order))
        except ValueError as exc:
            fail(f"{flag}: {exc}")
    if args.inline4 is not None:
        if order is not None and order != excitation.INLINE4_ORDER:
            fail(f"--inline4 is order {excitation.INLINE4_ORDER:g} (the second-order force), not --order {order:g}")
        order = excitation.INLINE4_ORDER
    elif args.cylinder_axis is not None:
        fail("--cylinder-axis goes with --inline4")
    if args.rpm is not None and order is None:
        fail("--rpm needs --order K (f = K rpm / 60)")
    try:
        at = excitation.band(args.frequencies, args.rpm, order,
                             engine=args.inline4 is not None or args.torque_pulse is not None)
        for flag in ("force", "moment", "cylinder_axis"):
            if getattr(args, flag) is not None:
                excitation.unit_vector(getattr(args, flag), "--" + flag.replace("_", "-"))
    except ValueError as exc:
        fail(str(exc))
    if args.force is not None:
        return excitation.force_excitation(args.force, at)
    if args.moment is not None:
        return excitation.moment_excitation(args.moment, at)
    if args.inline4 is not None:
        for value, quantity, what in zip(args.inline4, ("mass", "length", "length"), ("M_REC_KG", "CRANK_MM", "ROD_MM")):
            problem = LIMITS[quantity].problem(value)
            if problem:
                fail(f"argument --inline4: {what} {problem} (the physical range of a {quantity})")
        try:
            m_rec, crank_mm, rod_mm = args.inline4
            return excitation.inline4_excitation(m_rec, crank_mm, rod_mm, at, args.cylinder_axis)
        except ValueError as exc:
            fail(f"--inline4: {exc}")
    crank = model.powertrain.crank_axis
    if crank is None:
        fail(f"--torque-pulse: {model.source}: powertrain.crank_axis is not given (the axis of the torque)")
    try:
        mean, ratio = args.torque_pulse
        return excitation.torque_pulse_excitation(mean, ratio, crank, at)
    except ValueError as exc:
        fail(f"--torque-pulse: {exc}")
