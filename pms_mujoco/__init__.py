"""MuJoCo side of pms: an independent check of the analytic solver (see README).

World frame = PCS axes with the origin at the reference (dead-weight equilibrium) CG.

    mjcf.generate_mjcf(model, strut, rotational, strut_mass) -> str     MJCF text (stable timestep)
    mjcf.generate(...) -> GeneratedMjcf                                 the same, with the timestep
    system.load_system(xml or path) -> MjSystem; system.build_system(model, ...) -> MjSystem
    forces.mount_forces(system, load, damping=False)                    callback context
    statics.settle / newton_static(system, case_or_load) -> MjStatic
    statics.inverse_residual(system, poses, load) -> float; mount_states(system, poses)
    dynamics.simulate(system, load, ramp_s, duration_s, dt) -> TimeHistory; settle_check,
        history_csv, stable_timestep, default_duration
    linear.linearize(m, site_pairs) -> Linearization (B, M; K and C for any coefficients)

Nothing here uses pms_analytic's kinematics or solvers: only its model, curves, reader,
units and files.  MuJoCo is imported inside functions.
"""
