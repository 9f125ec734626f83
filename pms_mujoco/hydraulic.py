"""The hydraulic mount's lumped mechanical form in MuJoCo, on a one-direction rig: the time-domain
check of the frequency-domain formula (docs/vibration.md section 8).

Nothing here uses the formula K_h(w): the mount is built from MuJoCo's own elements and
stepped in time.  A mass M (the share of the powertrain on the mount) on a slide joint z
carries the main rubber as the joint's spring and damper (the static tangent less the fluid
path's static share, k_t - k1 k2 / (k1 + k2), and c_r); the fluid is a body of its own, mass
m_f on a slide joint y along the same direction, held to ground by k2 and c_f (the joint's
spring and damper); k1 joins the two as a fixed tendon of length z - y with stiffness k1.  A
harmonic force Re(F e^{i w t}) on the mass, ramped in smoothly, is evaluated at the time of
each integrator stage (the passive callback, RK4), and the steady amplitudes of z and of the
force on the ground (the main rubber's, plus k2 y + c_f y') are fitted over whole periods
(``harmonic.fit_harmonic``) once two successive windows agree.  The mount's dynamic stiffness
on the powertrain's side follows as F / z + M w^2.

Used by the tests to reproduce the notch and the peak of the hydraulic mount in the time
domain; the same elements (a fluid body on a slide joint per hydraulic mount) are what the
full model's MJCF needs for ``pms frf --crosscheck`` with hydraulic mounts (not built yet).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pms_analytic.model.dynamic import Hydraulic

from pms_mujoco.tolerances import HYDRAULIC_SETTLE_TOL as SETTLE_TOL

STEPS_PER_PERIOD = 400  #: RK4 steps per period of the load (the error ~ (w h)^4 / 120: ~1e-8)
WINDOW_PERIODS = 4  #: periods per fitted window
MAX_SECONDS = 200.0  #: simulated time before a run stops unsettled
RAMP_PERIODS = 10  #: the load rises over this many periods


@dataclass(frozen=True)
class RigResponse:
    """MuJoCo's steady response of the rig at one frequency (complex amplitudes, SI: a
    quantity is Re(A e^{i w t}) under the force Re(F e^{i w t})).

    Attributes:
        frequency_Hz: Hz.
        force: the force amplitude on the mass, N.
        displacement: z, m.
        fluid: y, the fluid body's motion, m.
        ground_force: the force on the ground (main rubber + k2 y + c_f y'), N.
        settled: two successive windows agreed to SETTLE_TOL (each quantity relative to itself).
        simulated_s: the simulated time, s.
    """

    frequency_Hz: float
    force: float
    displacement: complex
    fluid: complex
    ground_force: complex
    settled: bool
    simulated_s: float

    @property
    def driving_point_stiffness(self) -> complex:
        """The mount's dynamic stiffness on the powertrain's side, F / z + M w^2 is given by
        ``rig_stiffness``; here F / z (N/m): the mount less the mass's inertia."""
        return self.force / self.displacement


def rig_xml(law: Hydraulic, tangent: float, mass: float) -> str:
    """The MJCF of the rig (SI): the mass on slide joint 'z', the fluid on slide joint 'y', the
    tendon 'k1' (z - y)."""
    main = tangent - law.k1 * law.k2 / (law.k1 + law.k2)
    return f"""<mujoco model="hydraulic mount rig">
  <option gravity="0 0 0" integrator="RK4"/>
  <worldbody>
    <body name="mass" pos="0 0 0">
      <joint name="z" type="slide" axis="0 0 1" stiffness="{main!r}" damping="{law.rubber_damping!r}"/>
      <inertial pos="0 0 0" mass="{mass!r}" diaginertia="1 1 1"/>
    </body>
    <body name="fluid" pos="0.5 0 0">
      <joint name="y" type="slide" axis="0 0 1" stiffness="{law.k2!r}" damping="{law.fluid_damping!r}"/>
      <inertial pos="0 0 0" mass="{law.fluid_mass!r}" diaginertia="1 1 1"/>
    </body>
  </worldbody>
  <tendon>
    <fixed name="k1" stiffness="{law.k1!r}" springlength="0">
      <joint joint="z" coef="1"/>
      <joint joint="y" coef="-1"/>
    </fixed>
  </tendon>
</mujoco>
"""


def rig_response(law: Hydraulic, tangent: float, mass: float, frequency_hz: float, force: float = 1.0) -> RigResponse:
    """MuJoCo's steady response of the rig (``rig_xml``) to the force ``force`` N at
    ``frequency_hz`` Hz (see the module docstring)."""
    import mujoco

    from pms_mujoco.harmonic import fit_harmonic

    main = tangent - law.k1 * law.k2 / (law.k1 + law.k2)
    m = mujoco.MjModel.from_xml_string(rig_xml(law, tangent, mass))
    d = mujoco.MjData(m)
    w = 2.0 * math.pi * frequency_hz
    h = 1.0 / (frequency_hz * STEPS_PER_PERIOD)
    m.opt.timestep = h
    ramp = RAMP_PERIODS / frequency_hz

    def load(_m, d_) -> None:
        t = d_.time
        s = math.sin(0.5 * math.pi * t / ramp) ** 2 if t < ramp else 1.0
        d_.qfrc_passive[0] += s * force * math.cos(w * t)

    per_window = WINDOW_PERIODS * STEPS_PER_PERIOD
    fits: list[np.ndarray] = []
    settled = False
    mujoco.set_mjcb_passive(load)
    try:
        for _ in range(math.ceil(ramp / h)):
            mujoco.mj_step(m, d)
        while d.time < MAX_SECONDS:
            t, y = [], []
            for _ in range(per_window):
                mujoco.mj_step(m, d)
                z, yf = float(d.qpos[0]), float(d.qpos[1])
                ground = main * z + law.rubber_damping * float(d.qvel[0]) + law.k2 * yf + \
                    law.fluid_damping * float(d.qvel[1])
                t.append(d.time)
                y.append([z, yf, ground])
            fits.append(fit_harmonic(np.array(t), np.array(y), w))
            if len(fits) >= 2 and np.all(np.abs(fits[-1] - fits[-2]) <= SETTLE_TOL * np.abs(fits[-1])):
                settled = True
                break
    finally:
        mujoco.set_mjcb_passive(None)
    a = fits[-1]
    return RigResponse(frequency_hz, force, complex(a[0]), complex(a[1]), complex(a[2]), settled, float(d.time))


def rig_stiffness(response: RigResponse, mass: float) -> complex:
    """The mount's dynamic stiffness on the powertrain's side from the rig's response:
    F / z + M w^2, N/m."""
    w = 2.0 * math.pi * response.frequency_Hz
    return response.force / response.displacement + mass * w * w
