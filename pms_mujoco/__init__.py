"""MuJoCo side of pms: an independent check of the analytic solver (see README)."""
