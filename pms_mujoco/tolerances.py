"""The MuJoCo side's own tolerances: when its static solves stop and when a settle has
diverged (``pms_mujoco.statics``, ``pms_mujoco.preload``).  What MuJoCo's answers must agree
with the analytic ones to, and the numbers both sides judge by (the stability of an
equilibrium, the cut that marks a mechanism), are in ``pms_analytic.model.tolerances``."""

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
