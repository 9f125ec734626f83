"""The files a new user made (issue: "what a new user hit"): a 160 kg transverse
four-cylinder on three mounts and a rear torque strut, one mount inclined, products of
inertia, loss factors on four mounts, and three rig CSV files: a progressive curve with a
zero offset and noise (pchip, zero subtracted), a hysteresis loop (its mean), and a file
recorded with falling deflection.  ``write(folder)`` writes them and returns the model's path.

The curves are made from known laws (seeded noise), so the tests can tell what the answers
must be.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

ENGINE_OFFSET_N = 3.2  #: the rig's zero offset in the engine mount's file
LOOP_OFFSET_N = 1.5  #: and in the transmission mount's loop


def progressive(x: np.ndarray, k: float, x0_compression: float, x0_tension: float) -> np.ndarray:
    """F = k x (1 + (x / x0)^2), x0 per side: a progressive rubber curve (N, x in mm)."""
    x0 = np.where(x < 0, x0_compression, x0_tension)
    return k * x * (1 + (x / x0) ** 2)


def engine_csv(rng: np.random.Generator) -> str:
    x = np.round(np.arange(-12.0, 6.0 + 1e-9, 0.2), 10)
    f = progressive(x, 210.0, 6.0, 5.0) + ENGINE_OFFSET_N + rng.normal(0.0, 0.6, x.size)
    return "# engine mount w, 2 mm/min\ndeflection_mm,force_N\n" + "".join(f"{a:g},{b:.1f}\n" for a, b in zip(x, f))


def loop_csv(rng: np.random.Generator) -> str:
    up = np.round(np.arange(-10.0, 4.0 + 1e-9, 0.25), 10)
    down = up[::-1][1:]
    back = progressive(np.r_[up, down], 190.0, 7.0, 5.0)
    h = 18.0 * (1 - ((np.r_[up, down] + 3.0) / 7.0) ** 2)
    f = back + np.r_[h[: up.size], -h[up.size:]] + LOOP_OFFSET_N + rng.normal(0.0, 0.4, back.size)
    return "# transmission mount w: one loop\nd,F\n" + "".join(f"{a:g},{b:.1f}\n" for a, b in zip(np.r_[up, down], f))


def falling_csv(rng: np.random.Generator) -> str:
    """The front mount's w curve, recorded from +8 mm down to -10 mm (falling deflection)."""
    x = np.round(np.arange(8.0, -10.0 - 1e-9, -0.5), 10)
    f = 150.0 * x + 4.0 * x * np.abs(x) + rng.normal(0.0, 0.3, x.size)
    f[x == 0] = 0.0  # the rig zeroed at the free length: no offset in this file
    return "deflection_mm,force_N\n" + "".join(f"{a:g},{b:.2f}\n" for a, b in zip(x, f))


MODEL = '''# A new user's model: 160 kg transverse four-cylinder, three mounts and a rear torque strut
[model]
name = "I4 transverse 160 kg"
description = "three mounts and a rear strut, rig curves"
gravity = 9.81

[powertrain]
mass = 160.0
cg = [1100.0, 15.0, 430.0]
inertia = [13.0, 7.0, 12.0, 0.4, -0.9, 0.25]
crank_axis = [0, 1, 0]

[[mount]]
name = "engine"
position = [1080.0, 400.0, 610.0]
orientation = { direction_angles = [[0, 90, 90], [90, 20, 70], [90, 110, 20]] }
translational.u = { stiffness = [600, 300, 110, 300, 600], tuning = [-10, -6, 6, 10] }
translational.v = { stiffness = [700, 350, 120, 350, 700], tuning = [-8, -5, 5, 8] }
translational.w = { file = "rig/engine_w.csv", interpolation = "pchip", zero = "subtract" }
rotational.u = { linear = 0.4 }
rotational.v = { linear = 0.4 }
rotational.w = { linear = 0.4 }
loss_factor = { translational = 0.12, rotational = 0.1 }
dynamic_factor = { translational = 1.3 }

[[mount]]
name = "transmission"
position = [1120.0, -340.0, 590.0]
translational.u = { stiffness = [600, 300, 90, 300, 600], tuning = [-10, -6, 6, 10] }
translational.v = { stiffness = [700, 350, 110, 350, 700], tuning = [-8, -5, 5, 8] }
translational.w = { file = "rig/transmission_w_loop.csv", branch = "mean", zero = "subtract" }
rotational.u = { linear = 0.4 }
rotational.v = { linear = 0.4 }
rotational.w = { linear = 0.4 }
loss_factor = { translational = [0.1, 0.1, 0.15] }
damping = { translational = 0.15 }

[[mount]]
name = "front"
position = [900.0, 20.0, 300.0]
translational.u = { linear = 120 }
translational.v = { linear = 80 }
translational.w = { file = "rig/front_w_falling.csv" }
loss_factor = { translational = 0.08 }

[[strut]]
name = "rear_strut"

[strut.mount1]
position = [1320.0, 10.0, 260.0]
translational.u = { stiffness = [6000, 2500, 1200, 2500, 6000], tuning = [-3, -1.5, 1.5, 3] }
translational.v = { linear = 300 }
translational.w = { stiffness = [6000, 2500, 1200, 2500, 6000], tuning = [-3, -1.5, 1.5, 3] }
rotational.u = { stiffness = [6, 4, 2.5, 4, 6], tuning = [-10, -5, 5, 10] }
rotational.v = { linear = 1.2 }
rotational.w = { stiffness = [6, 4, 2.5, 4, 6], tuning = [-10, -5, 5, 10] }
loss_factor = { translational = 0.2 }

[strut.mount2]
position = [1500.0, 10.0, 260.0]
translational.u = { stiffness = [1500, 700, 250, 700, 1500], tuning = [-10, -4, 4, 10] }
translational.v = { stiffness = [1500, 800, 400, 800, 1500], tuning = [-6, -3, 3, 6] }
translational.w = { stiffness = [1500, 800, 400, 800, 1500], tuning = [-6, -3, 3, 6] }
rotational.u = { linear = 0.3 }
rotational.v = { linear = 0.3 }
rotational.w = { linear = 0.3 }

[strut.simplified]
translational.u = { stiffness = [1500, 700, 250, 700, 1500], tuning = [-10, -4, 4, 10] }
translational.v = { linear = 20 }
translational.w = { linear = 20 }

[[load_case]]
name = "bump_3g"
description = "3 g bump"
force = [0, 0, -3139.2]

[[load_case]]
name = "lateral_1g"
force = [0, 1569.6, 0]

[[load_case]]
name = "braking_1g"
force = [-1569.6, 0, 0]

[[load_case]]
name = "drive_max"
moment = [0, 2600, 0]

[[load_case]]
name = "reverse_max"
description = "maximum torque in reverse"
moment = [0, -2400, 0]

[requirements]
travel = [
  { mount = "engine", direction = "w", min = -14.0, max = 8.0 },
  { mount = "rear_strut/mount2", direction = "u", min = -12.0, max = 12.0 },
]
frequency = [{ mode = 1, min = 4.0 }]
'''


def write(folder: Path) -> Path:
    """Write the model and its rig files into ``folder``; returns the model's path."""
    rng = np.random.default_rng(2026)
    rig = folder / "rig"
    rig.mkdir(parents=True, exist_ok=True)
    (rig / "engine_w.csv").write_text(engine_csv(rng))
    (rig / "transmission_w_loop.csv").write_text(loop_csv(rng))
    (rig / "front_w_falling.csv").write_text(falling_csv(rng))
    path = folder / "i4.toml"
    path.write_text(MODEL)
    return path
