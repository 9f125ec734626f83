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
"""

from __future__ import annotations

import math

import numpy as np

INLINE4_ORDER = 2.0  #: the order of an inline four's unbalanced (second-order) force


def crank_speed(rpm: float | np.ndarray) -> np.ndarray:
    """Crankshaft angular speed w, rad/s, of an engine speed in rev/min (scalar or array)."""
    return 2.0 * math.pi * np.asarray(rpm, dtype=float) / 60.0


def order_frequency(rpm: float | np.ndarray, order: float) -> np.ndarray:
    """f = order * rpm / 60, Hz: the frequency of excitation order ``order`` (cycles per
    revolution) at engine speed ``rpm`` (rev/min; scalar or array)."""
    return float(order) * np.asarray(rpm, dtype=float) / 60.0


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
