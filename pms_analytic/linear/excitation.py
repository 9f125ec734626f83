"""Engine excitation: the harmonic forces and moments an engine puts on its block (docs/vibration.md).

Pure functions, SI (kg, m, rad/s, N, N m); every amplitude is that of a cosine,
F(t) = F cos(k w t), with w = 2 pi rpm / 60 the crankshaft speed and k the order.

Orders.  An excitation of order k (k cycles per crankshaft revolution) at engine speed n
(rev/min) has the frequency f = k n / 60 Hz (``order_frequency``).

Inline four, second order (``inline4_second_order``).  A piston at crank angle theta moves
along its cylinder axis by x = r cos(theta) + l sqrt(1 - lambda^2 sin^2 theta) with lambda =
r / l (crank radius r, connecting-rod length l); to second order in lambda its acceleration
is -r w^2 (cos theta + lambda cos 2 theta).  The block carries the reaction of the force that
accelerates the reciprocating mass m (piston, pin, rings and the small end of the rod):
m r w^2 (cos theta + lambda cos 2 theta) along the cylinder axis, towards top dead centre.
With the cranks of an inline four at 0, 180, 180 and 0 deg the first-order terms cancel,
cos(theta + 180) = -cos theta, and the second-order ones add, cos 2(theta + 180) =
cos 2 theta:

    F(t) = 4 m r w^2 lambda cos(2 w t)                       order 2, along the cylinder axis

(Heisler, Advanced Engine Technology, 1995, the chapter on engine balance; Taylor, The
Internal-Combustion Engine in Theory and Practice, vol. 2, 1985, the chapter on balance).
The exact series is -r w^2 (cos theta + (lambda + lambda^3 / 4) cos 2 theta - (lambda^3 / 4)
cos 4 theta + ...): the lambda^3 terms left out change the second-order force by lambda^2 / 4
relative (2 % at lambda = 0.3) and add a fourth-order force of the same size.

Torque pulses (``torque_pulse``).  The gas and inertia torque of an engine is a mean torque
T_mean plus harmonics at the firing orders; an order's amplitude is given as a ratio of the
mean, T_k = ratio T_mean.  The block carries the reaction, -T_k cos(k w t) about the
crankshaft axis.  The mean torque belongs to the operating point (a load case), the pulse
is the harmonic about it.

Excitations (``Excitation``): the load of a frequency response over a band of frequencies
(``band``: frequencies, or engine speeds and an order), made by ``force_excitation``,
``moment_excitation``, ``inline4_excitation`` and ``torque_pulse_excitation`` (ValueError for
a value they cannot take).  Each records its inputs (``parameters``, in the units they were
given) and a one-line description for the output.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pms_analytic.model import units
from pms_analytic.model.output import num
from pms_analytic.model.units import order_frequency

INLINE4_ORDER = 2.0  #: the order of an inline four's unbalanced (second-order) force
#: a higher frequency is refused: far above any mount model, and (w^2 M) stays finite
MAX_FREQUENCY_HZ = 1e6


def crank_speed(rpm: float | np.ndarray) -> np.ndarray:
    """Crankshaft angular speed w, rad/s, of an engine speed in rev/min (scalar or array)."""
    return 2.0 * math.pi * np.asarray(rpm, dtype=float) / 60.0


def inline4_second_order(reciprocating_mass: float, crank_radius: float, rod_length: float,
                         rpm: float | np.ndarray) -> np.ndarray:
    """Amplitude (N) of an inline four's second-order unbalanced force at ``rpm`` (rev/min,
    scalar or array): 4 m r w^2 (r / l), with m the reciprocating mass per cylinder (kg), r
    the crank radius (m) and l the connecting-rod length (m, centre to centre), acting along
    the cylinder axis at twice the crankshaft speed (order 2).  ValueError unless m > 0 and
    0 < r < l."""
    if not (reciprocating_mass > 0 and crank_radius > 0 and rod_length > crank_radius):
        raise ValueError(f"inline four: need a reciprocating mass > 0 and 0 < crank radius < rod length "
                         f"(got {reciprocating_mass:g} kg, r {crank_radius:g} m, l {rod_length:g} m)")
    w = crank_speed(rpm)
    return 4.0 * reciprocating_mass * crank_radius * w * w * (crank_radius / rod_length)


def torque_pulse(mean_torque: float, ratio: float) -> float:
    """Amplitude (N m) of one order of the engine torque: ``ratio`` x |``mean_torque``| (N m);
    the block carries it about the crankshaft axis (see the module docstring).  ValueError
    for a negative ratio."""
    if not ratio >= 0:
        raise ValueError(f"torque pulse: the amplitude ratio must be >= 0, got {ratio:g}")
    return float(ratio) * abs(float(mean_torque))


@dataclass(frozen=True)
class Band:
    """The frequencies of a frequency response and, for an engine excitation, its speeds.

    Attributes:
        frequencies_Hz: (nf,) Hz.
        rpm: (nf,) the engine speeds at those frequencies, rev/min, or None (no order).
        order: the excitation order (cycles per revolution), or None.
    """

    frequencies_Hz: np.ndarray
    rpm: np.ndarray | None
    order: float | None


def band(frequencies_Hz: Sequence[float] | np.ndarray | None = None, rpm: Sequence[float] | np.ndarray | None = None,
         order: float | None = None, *, engine: bool = False) -> Band:
    """The band of ``frequencies_Hz`` (Hz), or of the engine speeds ``rpm`` (rev/min) at
    ``order`` (f = order rpm / 60, ``order_frequency``); with frequencies and an order the
    speeds are 60 f / order.  ``engine``: an engine excitation, whose speeds must be > 0.
    ValueError for speeds without an order, an engine speed <= 0 or a frequency above
    MAX_FREQUENCY_HZ."""
    speeds: np.ndarray | None
    if rpm is not None:
        if order is None:
            raise ValueError("engine speeds need an order K (f = K rpm / 60)")
        speeds = np.asarray(rpm, dtype=float)
        f = order_frequency(speeds, order)
    else:
        if frequencies_Hz is None:
            raise ValueError("give the frequencies or the engine speeds")
        f = np.asarray(frequencies_Hz, dtype=float)
        speeds = None if order is None else np.asarray(60.0 * f / order)
    if engine and speeds is not None and not np.all(speeds > 0):
        raise ValueError("an engine excitation needs engine speeds > 0")
    if not np.all(f <= MAX_FREQUENCY_HZ):
        raise ValueError(f"a frequency of {float(np.max(f)):.3g} Hz is above {MAX_FREQUENCY_HZ:g} Hz, the highest this "
                         "command takes (far beyond any mount model)")
    return Band(f, speeds, order)


@dataclass(frozen=True)
class Excitation:
    """The harmonic load of a run, per frequency.

    Attributes:
        kind: 'force', 'moment', 'inline4' or 'torque_pulse'.
        unit: 'N' (a force) or 'N m' (a moment).
        direction: (6,) unit load direction (force, moment) in PCS.
        amplitude: (nf,) the amplitude at each frequency (N or N m).
        frequencies_Hz: (nf,).
        rpm: (nf,) engine speeds, or None.
        order: the excitation order, or None.
        description: one line for the output.
        parameters: the inputs, for JSON.
        ground: a base excitation's motions of the body (``kind`` 'base_displacement' or
            'base_acceleration'; then ``direction`` is zero): ``GroundMotion`` s, added; empty
            for a load at the CG.
    """

    kind: str
    unit: str
    direction: np.ndarray
    amplitude: np.ndarray
    frequencies_Hz: np.ndarray
    rpm: np.ndarray | None
    order: float | None
    description: str
    parameters: dict[str, Any]
    ground: tuple[GroundMotion, ...] = ()

    @property
    def load(self) -> np.ndarray:
        """(nf, 6) the load amplitude at each frequency (N, N m)."""
        return self.amplitude[:, None] * self.direction[None, :]


BASE_KINDS: tuple[str, ...] = ("base_displacement", "base_acceleration")  #: the base excitations
BASE_UNITS = {"base_displacement": "mm", "base_acceleration": "m/s^2"}  #: the unit each is given in


@dataclass(frozen=True)
class GroundMotion:
    """A harmonic motion of the body (ground) at mount attachments.

    Attributes:
        mount: the connection whose ground-side point moves, or None: every connection fixed
            to the body (a body shake, all in phase).
        amplitude: (3,) the amplitudes along Xp, Yp, Zp in the excitation's unit (mm, or
            m/s^2 for an acceleration), >= 0.
        phase_deg: the phase of all three, deg: the motion is amplitude cos(w t + phase).
    """

    mount: str | None
    amplitude: tuple[float, float, float]
    phase_deg: float = 0.0

    @property
    def complex_amplitude(self) -> np.ndarray:
        """(3,) complex amplitudes in the excitation's unit."""
        return np.asarray(self.amplitude, dtype=float) * np.exp(1j * math.radians(self.phase_deg))


def base_excitation(kind: str, motions: Sequence[GroundMotion], at: Band) -> Excitation:
    """A base excitation (``kind`` 'base_displacement', mm, or 'base_acceleration', m/s^2)
    over the band ``at``: the body's harmonic ``motions`` at the mount attachments, added.
    Its ``amplitude`` (the reference of the transmissibility) is the largest motion's
    magnitude |amplitude| at every frequency.  ValueError for an unknown kind, no motion,
    a motion that is zero or not finite, or an acceleration at 0 Hz (no displacement)."""
    if kind not in BASE_KINDS:
        raise ValueError(f"a base excitation is one of {', '.join(BASE_KINDS)}, not {kind!r}")
    if not motions:
        raise ValueError("a base excitation needs at least one motion")
    for g in motions:
        a = np.asarray(g.amplitude, dtype=float)
        if a.shape != (3,) or not np.all(np.isfinite(a)) or not math.isfinite(g.phase_deg) or not np.any(a != 0):
            raise ValueError(f"a base motion needs three finite amplitudes, not all zero, and a finite phase: "
                             f"{list(g.amplitude)} @ {g.phase_deg:g} deg")
    if kind == "base_acceleration" and not np.all(at.frequencies_Hz > 0):
        raise ValueError("a base acceleration needs frequencies > 0 (at 0 Hz it has no displacement)")
    unit = BASE_UNITS[kind]
    ref = max(float(np.linalg.norm(g.amplitude)) for g in motions)
    parts = [f"{g.mount or 'every attachment'}: ({_vector_text(g.amplitude)}) {unit}"
             + (f" at {g.phase_deg:g} deg" if g.phase_deg else "") for g in motions]
    what = "displacement" if kind == "base_displacement" else "acceleration"
    return Excitation(kind, unit, np.zeros(6), np.full(at.frequencies_Hz.size, ref), at.frequencies_Hz, at.rpm,
                      at.order, f"harmonic {what} of the body at the mount attachments (PCS): " + "; ".join(parts),
                      {"motions": [{"mount": g.mount, "amplitude": list(map(float, g.amplitude)),
                                    "phase_deg": float(g.phase_deg)} for g in motions]},
                      tuple(motions))


def ground_displacements(exc: Excitation, names: Sequence[str], on_ground: Sequence[bool]) -> np.ndarray:
    """(nf, nc, 3) complex displacement amplitudes (m, PCS) of the ground-side point of each
    connection (``names``, ``on_ground``) under the base excitation ``exc``: an acceleration
    a is the displacement -a / w^2.  ValueError naming a motion's mount that is not a
    connection fixed to the body."""
    nf, nc = exc.frequencies_Hz.size, len(names)
    u = np.zeros((nf, nc, 3), dtype=complex)
    fixed = [n for n, g in zip(names, on_ground) if g]
    for g in exc.ground:
        if g.mount is None:
            rows = [c for c in range(nc) if on_ground[c]]
        elif g.mount in fixed:
            rows = [list(names).index(g.mount)]
        else:
            raise ValueError(f"no mount '{g.mount}' fixed to the body (known: {', '.join(fixed) or 'none'})")
        for c in rows:
            u[:, c, :] += g.complex_amplitude[None, :]
    if exc.kind == "base_displacement":
        return u * units.MM
    w = 2.0 * np.pi * exc.frequencies_Hz
    return -u / (w * w)[:, None, None]


def unit_vector(v: Sequence[float] | np.ndarray, what: str) -> np.ndarray:
    """``v`` (3,) scaled to length 1; ValueError naming ``what`` for the zero vector."""
    a = np.asarray(v, dtype=float)
    norm = float(np.linalg.norm(a))
    if not norm > 0:
        raise ValueError(f"{what} must not be the zero vector")
    return a / norm


def _vector_text(v: Sequence[float] | np.ndarray) -> str:
    return ", ".join(num(x, 3) for x in v)


def force_excitation(force_N: Sequence[float] | np.ndarray, at: Band, description: str | None = None) -> Excitation:
    """A harmonic force ``force_N`` (3,) (N, PCS axes) at the CG, the same at every frequency
    of ``at``; ``description``: the output's line (default: the force's components)."""
    d = unit_vector(force_N, "the force")
    nf = at.frequencies_Hz.size
    return Excitation("force", "N", np.concatenate([d, np.zeros(3)]), np.full(nf, float(np.linalg.norm(force_N))),
                      at.frequencies_Hz, at.rpm, at.order,
                      description or f"harmonic force ({_vector_text(force_N)}) N at the CG, PCS axes",
                      {"force_N": [float(v) for v in force_N]})


def moment_excitation(moment_Nm: Sequence[float] | np.ndarray, at: Band, description: str | None = None) -> Excitation:
    """A harmonic moment ``moment_Nm`` (3,) (N m, PCS axes) at the CG, the same at every
    frequency of ``at``; ``description``: the output's line (default: its components)."""
    d = unit_vector(moment_Nm, "the moment")
    nf = at.frequencies_Hz.size
    return Excitation("moment", "N m", np.concatenate([np.zeros(3), d]), np.full(nf, float(np.linalg.norm(moment_Nm))),
                      at.frequencies_Hz, at.rpm, at.order,
                      description or f"harmonic moment ({_vector_text(moment_Nm)}) N m at the CG, PCS axes",
                      {"moment_Nm": [float(v) for v in moment_Nm]})


def inline4_excitation(reciprocating_mass_kg: float, crank_radius_mm: float, rod_length_mm: float, at: Band,
                       cylinder_axis: Sequence[float] | None = None) -> Excitation:
    """An inline four's second-order force (``inline4_second_order``) along ``cylinder_axis``
    (PCS, default Zp) over the engine speeds of ``at`` (order INLINE4_ORDER); the crank radius
    and rod length in mm, as an engine's data sheet and the command line give them (recorded
    so in ``parameters``).  ValueError for a band of another order or without speeds, and as
    ``inline4_second_order``."""
    if at.order != INLINE4_ORDER or at.rpm is None:
        raise ValueError(f"the inline four's force is order {INLINE4_ORDER:g}: its band needs engine speeds at that order")
    axis = unit_vector(cylinder_axis if cylinder_axis is not None else (0.0, 0.0, 1.0), "the cylinder axis")
    amp = inline4_second_order(reciprocating_mass_kg, crank_radius_mm * units.MM, rod_length_mm * units.MM, at.rpm)
    m, r, rod = reciprocating_mass_kg, crank_radius_mm, rod_length_mm
    return Excitation("inline4", "N", np.concatenate([axis, np.zeros(3)]),
                      np.asarray(amp, dtype=float).reshape(at.frequencies_Hz.size), at.frequencies_Hz, at.rpm, at.order,
                      f"inline four, second order: 4 m r w^2 (r/l) with m {m:g} kg, r {r:g} mm, l {rod:g} mm, "
                      f"along ({_vector_text(axis)}) (PCS), order 2",
                      {"reciprocating_mass_kg": m, "crank_radius_mm": r, "rod_length_mm": rod,
                       "cylinder_axis": axis.tolist()})


def torque_pulse_excitation(mean_torque_Nm: float, ratio: float, crank_axis: Sequence[float] | np.ndarray,
                            at: Band) -> Excitation:
    """An order's torque pulse ``ratio`` x |``mean_torque_Nm``| (``torque_pulse``), its
    reaction on the block about ``crank_axis`` (PCS), over the band ``at``.  ValueError as
    ``torque_pulse``."""
    amp = torque_pulse(mean_torque_Nm, ratio)
    d = -unit_vector(crank_axis, "the crank axis")  # the reaction on the block
    return Excitation("torque_pulse", "N m", np.concatenate([np.zeros(3), d]), np.full(at.frequencies_Hz.size, amp),
                      at.frequencies_Hz, at.rpm, at.order,
                      f"torque pulse {ratio:g} x {mean_torque_Nm:g} N m = {amp:g} N m about the crank axis "
                      f"({_vector_text(crank_axis)}), its reaction on the block"
                      + (f", order {at.order:g}" if at.order is not None else ""),
                      {"mean_torque_Nm": mean_torque_Nm, "ratio": ratio, "crank_axis": list(map(float, crank_axis))})
