"""The MuJoCo side's own tolerances: when its static solves stop and when a settle has
diverged (``pms_mujoco.statics``, ``pms_mujoco.preload``); the steps and cut-offs of its
modes and ringdowns (``pms_mujoco.modal``), of its time-domain runs and steady harmonic
responses (``pms_mujoco.dynamics``, ``harmonic``, ``hydraulic``) and of a time step's
stability (``pms_mujoco.linear``).  What MuJoCo's answers must agree with the analytic ones
to, and the numbers both sides judge by (the stability of an equilibrium, the cut that marks
a mechanism), are in ``pms_analytic.model.tolerances``."""

SETTLE_RESIDUAL_TOL = 1e-6  #: N, N m: max |qfrc_inverse| for settle to stop
SETTLE_VELOCITY_TOL = 1e-6  #: m/s, rad/s: max |qvel| for settle to stop
SETTLE_POSE_TOL = 1e-9  #: m, rad: largest change of qpos over one check interval
NEWTON_RESIDUAL_TOL = 1e-8  #: N, N m: MuJoCo's Newton on the inverse-dynamics residual stops below this
DIVERGED_TRANSLATION = 0.5  #: m: a body further than this beyond the reach of its turn has diverged
#: (``statics.diverged_distance``: a turn of the powertrain about a mount carries a CG that mount's
#: distance away; a random model turned 80 deg about mounts 0.4 m away rests 0.6 m off)
#: (no rotation limit: the settle's powertrain turn, from its quaternion, is at most half a turn, and
#: a turn near half a turn is no sign of divergence: a random model's settle passed 175 deg on its
#: way to an answer that agrees with the analytic one to 2e-8 mm; a body that really runs away is
#: caught by the distance, a NaN or the step limit)
PRELOAD_TARGET = 1e-9  #: N, N m: the static Newton on the curves goes on until its residual is below this
PRELOAD_CONVERGED = 1e-6  #: N, N m: the static step is converged when its residual is below this

# -- modes and ringdowns (pms_mujoco.modal) ------------------------------------------------------
#: m or rad: the central-difference step of MuJoCo's stiffness at a pose (its truncation, of
#: order h^2, stays below tolerances.MODES_REL on the example models)
FD_STEP = 1e-6
#: relative cut-off of the strut block's pseudo-inverse when the struts are condensed (a
#: free strut roll)
PINV_RCOND = 1e-12
#: largest relative frequency shift of semi-implicit Euler allowed in a ringdown (it sets the
#: ringdown's time step, well below tolerances.RINGDOWN_REL)
TIMESTEP_SHIFT = 1e-5
#: s: the ringdown's time step is at most this
MAX_RINGDOWN_STEP = 1e-4
#: m or rad: the largest component of a ringdown's initial displacement (small: the linear
#: range of the curves)
RINGDOWN_AMPLITUDE = 1e-5
#: periods simulated per mode in a ringdown
RINGDOWN_PERIODS = 3.0

# -- time-domain runs and steady harmonic responses ---------------------------------------------
#: ``dynamics.simulate``'s default duration: the slowest mode's amplitude falls to this
#: fraction (also the longest a harmonic run waits for its transient)
DECAY_FRACTION = 1e-4
#: ``harmonic``: settled when the transient left is below this, relative to the largest
#: amplitude of a quantity
SETTLE_TOL = 1e-4
#: ``harmonic``: m/s or rad/s, the central-difference step of the damping matrix
VELOCITY_STEP = 1e-3
#: ``harmonic``: relative cut-off of the fit's singular values
FIT_RCOND = 1e-12
#: ``harmonic``: a quantity below this fraction of the largest of its kind is not compared (it
#: does not move)
QUIET = 1e-6
#: ``hydraulic``: two successive windows' amplitudes agree to this, each relative to itself:
#: settled (``hydraulic.SETTLE_TOL``)
HYDRAULIC_SETTLE_TOL = 1e-6

#: ``linear``: a time step is stable when the spectral radius of its update is at most this
STABLE_RADIUS = 1.0 + 1e-12
