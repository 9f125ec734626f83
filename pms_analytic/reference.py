"""The paper's published results for the example system (Shangguan & Chen 2012, Tables 7
and 9, load case typical1), as printed.  Only typical1 is released for development; see
example-shangguan2011.md in the project's spec.

Units: mm, deg, N.  Forces are reactions on the powertrain in PCS (strut mount 2: on the
strut); deflections are totals (static + load) in each mount's LCS.
"""

from __future__ import annotations

#: Table 7: CG displacement from the static equilibrium, typical1: (x, y, z mm, alpha, beta, gamma deg)
TABLE7 = {
    "simplified": (0.01, 9.60, 0.01, 1.05, -0.01, 0.02),
    "generic": (0.08, 9.94, -0.14, 1.11, 0.01, 0.08),
}

#: Table 9: (u, v, w mm), (Fx, Fy, Fz N) per strut model and mount, typical1
TABLE9 = {
    "simplified": {
        "engine": ((0.42, 6.74, 1.84), (-29.6, -101.1, -110.5)),
        "transmission": ((1.24, 6.90, -8.87), (-74.7, -1651.4, 753.70)),
        "torque_strut": ((-1.16, 13.47, -0.55), (104.3, -202.0, 8.30)),
    },
    "generic": {
        "engine": ((-0.25, 6.88, 2.17), (17.23, -103.10, -171.82)),
        "transmission": ((0.74, 7.04, -9.13), (-44.2, -1763.0, 802.90)),
        "torque_strut/mount1": ((-0.02, 0.35, -0.01), (26.99, -88.36, 20.39)),
        "torque_strut/mount2": ((-0.30, 0.74, -0.51), (26.99, -88.36, 20.39)),
    },
}

#: the load case the tables are for
CASE = "typical1"
