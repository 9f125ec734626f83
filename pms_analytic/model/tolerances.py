"""Engineering tolerances and solver limits, kept in one place.

Solver numbers are SI (N, N m); agreement tolerances are in the field's units (mm, deg, N),
as the acceptance criteria are stated.
"""

from pms_analytic.model.units import DEG

#: a case is converged only when every equilibrium equation is below this (N and N m)
RESIDUAL_TOL = 1e-6
#: Newton iterations allowed for one load step
MAX_NEWTON_ITERATIONS = 50
#: outer range updates allowed for the paper's range iteration (steps 6-8)
MAX_RANGE_ITERATIONS = 50
#: wall-clock limit of one load case's solve, s (never a hang)
MAX_SOLVE_SECONDS = 10.0

# -- Newton on the load cases (statics.newton and its compiled twin, statics.compiled) ----------
#: sufficient decrease of the merit 0.5 |r|^2 along a Newton step (Armijo's constant): a
#: backtracking step is taken once the merit falls by at least 2 ARMIJO t of itself
ARMIJO = 1e-4
#: full Newton steps allowed without a new low of the merit before the relapse to the best
#: point and backtracking (the watchdog)
WATCHDOG = 4
#: at the full load, a case's Newton gives up once its residual |r| has not halved over this
#: many iterations (the merit not quartered): full steps cycling through the same kinks, or
#: backtracking creeping along a kink; the case goes on to load stepping, whose increments
#: keep all STEP_ITERATIONS (a slow, steady Newton is often the way through there)
NEWTON_STALL = 10
#: first load increment of the load stepping (fraction of the load)
FIRST_LOAD_STEP = 0.25
#: smallest load increment (fraction of the load) before load stepping gives up
MIN_LOAD_STEP = 1e-3
#: Newton iterations allowed for one load increment of the load stepping
STEP_ITERATIONS = 30
#: smallest backtracking step (fraction of the Newton step) before the Levenberg-Marquardt
#: fallback
MIN_STEP = 2.0**-30
#: forward-difference step (m or rad, relative to max(1, |x|)) of a Jacobian where a
#: kinematics has no analytic one, and of the frequency response's velocity derivative
FD_STEP = 1e-7

# -- the static step's Newton on the curves (statics.assembly and statics.compiled.static) -----
#: N, N m: the static Newton goes on to round-off below this
STATIC_TARGET = 1e-3 * RESIDUAL_TOL
#: Newton steps of the static step allowed without a new lowest residual (round-off reached)
STATIC_STALL = 3
#: bisections of the static step's line step (relative accuracy 2^-60)
STATIC_BISECTIONS = 60

#: rad: below this rotation angle the maps of SO(3) (model.rotations and the compiled exact
#: kinematics) use their series forms (the closed forms lose digits as 1 - cos a -> 0)
SMALL_ANGLE = 1e-4

#: Hz: a mode solved at the stiffness of its own frequency (linear.modal_energy) is converged
#: when an iteration moves its frequency less than this
TOL_HZ = 1e-6

#: a paper-kinematics answer that turns any body further than this (deg) is outside the
#: small-angle range of eq 4; it is flagged (and may not be the only root of eq 29)
SMALL_ANGLE_LIMIT_DEG = 10.0
#: an equilibrium is unstable when the symmetric part of its tangent stiffness, scaled to a
#: unit diagonal, has an eigenvalue below minus this (dimensionless); the analytic solver and
#: MuJoCo's Newton (pms_mujoco.statics) judge their answers by the same number
STABILITY_TOL = 1e-6

#: singular values of a stiffness below this fraction of the largest mark a mechanism (a free
#: mode: a strut roll without rotational stiffness, a slope of zero): the static step solves
#: minimum-norm there, in the analytic solver (statics.assembly and its compiled twin) and in
#: MuJoCo's own preload (pms_mujoco.preload) alike, so that both take the same modes as free
#: (the preload had 1e-10, with no reason given: the free modes of the models are exact zeros,
#: singular values of round-off, 1e-16 of the largest, which either cut takes)
MECHANISM_RCOND = 1e-9
#: relative cut-off of Newton's minimum-norm step (statics.newton) where the Jacobian along the
#: load path is a mechanism's
LSTSQ_RCOND = 1e-10
#: relative cut-off of the pseudo-inverse of the struts' block when they are condensed (modes,
#: frequency response, the animation's strut motion): a free strut roll
STRUT_PINV_RCOND = 1e-12
#: a stiffness whose asymmetry max|K - K^T| is below this times max|K| is taken as symmetric
#: (its eigenvalues move by no more than that, relative) and solved as the symmetric problem
SYMMETRY_RTOL = 1e-10

#: the model file: the rows of an orientation must be of unit length and orthogonal within this
ORTHONORMAL_TOL = 1e-6
#: the model file: two strut mounts closer than this (mm) coincide
COINCIDENT_TOL_MM = 1e-6
#: a measured curve (model file or pms fit-curve): |F(0)| up to this times the largest |force|
#: counts as passing through the origin (round-off)
ORIGIN_TOL = 1e-9
#: a measured curve: deflections of one branch closer than this times the data's span are
#: refused: a rig does not resolve them, and a slope across them is not a measurement (1e-9: a
#: 20 mm stroke resolved to 20 pm; points closer than that are a typing or export error)
DEFLECTION_RESOLUTION = 1e-9

# -- the five-range fit of a measured curve (model.fit, pms fit-curve) -------------------------
#: Nelder-Mead stops at this change of its parameters (logistic shares) and of the squared
#: error relative to sum f^2
REFINE_TOL = 1e-9
#: smallest gap between tuning points, relative to the data's span (so that tuning points
#: printed to 1e-4 mm or deg stay apart)
MIN_GAP = 1e-3

#: the validation report names the worst deviation of a quantity; deviations closer than this
#: (mm, deg or N) tie, and the first in table order is named (round-off cannot change which)
WORST_TIE = 1e-6

#: agreement of the paper kinematics with the published generic rows (docs/example-shangguan2011.md)
PAPER_CG_MM = 0.01  #: mm, each CG translation
PAPER_CG_DEG = 0.01  #: deg, each CG rotation
PAPER_DEFLECTION_MM = 0.02  #: mm, each mount deflection
PAPER_FORCE_N = 2.0  #: N, each mount force

#: newton and range-iteration answers must agree to
METHODS_AGREE_MM = 1e-6  #: mm, CG translation and mount deflections
METHODS_AGREE_DEG = 1e-6  #: deg, rotations
METHODS_AGREE_N = 1e-5  #: N, mount forces

#: cross-check agreement, exact kinematics vs MuJoCo
CROSSCHECK_MM = 1e-3  #: mm, CG translation and mount deflections
CROSSCHECK_DEG = 1e-4  #: deg, rotations
CROSSCHECK_N = 0.05  #: N, mount forces
INVERSE_RESIDUAL = 1e-3  #: N, N m: each side's equilibrium residual at the other's answer (several equilibria)
#: two equilibria are taken for distinct ones (the cross-check's 'several equilibria') only
#: when they are at least this far apart (mm in the CG or a mount, or deg); a difference
#: beyond the cross-check tolerances and below these is a disagreement (measured: the
#: distinct equilibria of random models lie tens of mm and degrees apart)
DISTINCT_EQUILIBRIA_MM = 1.0  #: mm, in the CG or a mount
DISTINCT_EQUILIBRIA_DEG = 1.0  #: deg

#: modes: MuJoCo's frequencies (central differences of its own forces, step 1e-6) against the
#: analytic exact-kinematics ones (its analytic Jacobian), relative: measured at most 2.3e-10
#: on the example models; on measured (pchip) curves the central difference's truncation,
#: of order h^2, leaves 2.6e-7
MODES_REL = 1e-6
#: a free oscillation started in a mode shape rings at the linear frequency to this, relative
#: (its time step keeps semi-implicit Euler's own shift below 1e-5)
RINGDOWN_REL = 1e-3

#: the frequency response (pms frf) against MuJoCo's steady harmonic response (pms_mujoco.harmonic),
#: relative to the largest amplitude of each quantity (CG translation, CG rotation, each mount's
#: force and moment): RK4 at >= 50 steps a period (~3e-5), the transient left after settling
#: (< 1e-4) and the small amplitude's nonlinearity (0.01 mm) take up well under it (measured
#: 1e-5 to 1e-4 on the example models)
FRF_REL = 5e-3
#: the load of that cross-check is scaled so that the largest mount deflection amplitude is this
#: (m, 0.01 mm) or the largest rotation amplitude this (rad, 0.01 deg): on the linear part of the
#: curves, so that MuJoCo's nonlinear forces answer as the linearisation does
FRF_CHECK_DEFLECTION_M = 1e-5  #: m, the largest mount deflection amplitude
FRF_CHECK_ROTATION_RAD = 0.01 * DEG  #: rad, or the largest rotation amplitude

#: ``pms solve`` in paper kinematics also solves the exact kinematics (what MuJoCo checks) and
#: names each case whose answers differ by more than this (mm of CG translation or mount
#: deflection, deg of rotation): the engineering tolerance of a mount layout (rig curves and
#: snubber clearances are given to about 0.1 mm, and 0.1 deg moves a mount 300 mm from the CG by
#: 0.5 mm), below which the choice of kinematics changes no design decision
PAPER_EXACT_MM = 0.1  #: mm, CG translation or mount deflection
PAPER_EXACT_DEG = 0.1  #: deg, rotation
