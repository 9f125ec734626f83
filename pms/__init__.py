"""pms: the command line and everything that uses both the analytic solver (pms_analytic)
and the MuJoCo check (pms_mujoco): cross-check, validation report, plots."""

__version__ = "0.2.0"
