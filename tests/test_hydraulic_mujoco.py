"""The hydraulic mount in the time domain (pms_mujoco/hydraulic.py): its lumped mechanical form built from
MuJoCo's own elements (a fluid body on a slide joint, k1 as a tendon), stepped with RK4 and fitted,
reproduces the frequency-domain formula of pms_analytic/model/dynamic.py, the notch and the peak included.

Tolerance: RIG = 1e-5 relative: RK4 at 400 steps a period ((w h)^4 / 120 ~ 3e-9) and a settled fit
(successive windows within 1e-6); measured 1e-8 to 1.3e-6.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pms_analytic.model.dynamic import Hydraulic

pytestmark = [pytest.mark.mujoco, pytest.mark.slow]

RIG = 1e-5
KT, MASS = 150e3, 40.0  #: the static tangent N/m and the mass on the mount, kg


@pytest.mark.parametrize("frequency_hz", [2.0, 10.0, 30.0])
def test_rig_response_is_the_formula(frequency_hz):
    from pms_mujoco.hydraulic import rig_response

    law = Hydraulic(150e3, 40e3, 25.0, 300.0, 50.0)
    r = rig_response(law, KT, MASS, frequency_hz)
    w = 2 * math.pi * frequency_hz
    k1, k2, cf, cr, mf = 150e3, 40e3, 300.0, 50.0, 25.0
    D = k2 + 1j * w * cf - w * w * mf
    K = KT + k1 * D / (D + k1) - k1 * k2 / (k1 + k2) + 1j * w * cr
    T = KT - k1 * k2 / (k1 + k2) + 1j * w * cr + k1 * (k2 + 1j * w * cf) / (D + k1)
    z = 1.0 / (K - MASS * w * w)
    assert r.settled
    assert abs(r.displacement / z - 1) < RIG
    assert abs(r.ground_force / (T * z) - 1) < RIG


def test_the_notch_and_the_peak_in_the_time_domain():
    """With little track damping (0.02 N s/mm) the fluid path vanishes at sqrt(k2 / m_f) (the mount is its
    main rubber alone there, k_t - k1 k2 / (k1 + k2)) and is many times k1 at sqrt((k1 + k2) / m_f)."""
    from pms_mujoco.hydraulic import rig_response, rig_stiffness

    law = Hydraulic(150e3, 40e3, 25.0, 20.0, 50.0)
    main = KT - 150e3 * 40e3 / 190e3
    notch = rig_response(law, KT, MASS, law.notch_Hz)
    peak = rig_response(law, KT, MASS, law.peak_Hz)
    assert notch.settled and peak.settled
    for r in (notch, peak):
        want = law.value(np.array([2 * math.pi * r.frequency_Hz]), KT).stiffness[0]
        assert abs(rig_stiffness(r, MASS) / want - 1) < RIG
    k_notch, k_peak = rig_stiffness(notch, MASS), rig_stiffness(peak, MASS)
    assert abs(k_notch.real - main) < 0.01 * main  # the fluid path carries nothing at the notch
    assert abs(k_peak) > 5 * 150e3  # ... and is stiff far beyond k1 at the peak
