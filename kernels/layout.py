"""Named layouts shared by the kernels, the packer and the analysis.

One place for every index that crosses a module boundary: the columns of a
mesh table (built by ``rattle_sweep.geometry``, MODEL.md §3), the channels the
time loop stores and the trackers it keeps (read by ``rattle_sweep.metrics``,
MODEL.md §8), the flank order, the ``info`` slots and the status codes
(explained by ``rattle_sweep.status``). Numba folds these module-level
integers into the compiled code as constants.
"""

# Flanks of a mesh: index of the drive and the coast film in ``h[m, flank]``.
DRIVE, COAST = 0, 1

# Columns of a mesh table: the line integrals over one base pitch (MODEL.md §3).
TABLE_COLUMNS = ("length", "s_rp", "s_rw", "s_r32", "a_lo", "b_lo", "c_lo", "a_hi", "b_hi",
                 "c_hi")
(T_LENGTH,  # total contact-line length [m]
 T_S_RP,  # Σ∫ r_eq ρ_p dl [m^3]
 T_S_RW,  # Σ∫ r_eq ρ_w dl [m^3]
 T_S_R32,  # Σ∫ r_eq^{3/2} dl [m^2.5]
 T_A_LO, T_B_LO, T_C_LO,  # friction integrals below the pitch point [m^2.5]
 T_A_HI, T_B_HI, T_C_HI,  # and above it
 ) = range(len(TABLE_COLUMNS))

# Per-wheel stored channels (block means over ``block`` steps), in this order.
WHEEL_CHANNELS = ("h_drive", "h_coast", "hdot_drive", "hdot_coast", "accel", "abs_accel",
                  "sr", "abs_driver_accel", "w_drive", "w_coast")
(W_H_DRIVE, W_H_COAST, W_HDOT_DRIVE, W_HDOT_COAST,
 W_ACCEL,  # relative angular acceleration q̈ [rad/s^2]
 W_ABS_ACCEL,  # |φ̈| absolute [rad/s^2]
 W_SR,  # squeeze-to-roll ratio of the flank carrying the larger load
 W_ABS_DRIVER_ACCEL,  # |φ̈| of the driver [rad/s^2]
 W_LOAD_DRIVE, W_LOAD_COAST,  # flank load W = roll + squeeze over the contact lines [N]
 ) = range(len(WHEEL_CHANNELS))

# Per lateral shaft DOF stored channels.
SHAFT_CHANNELS = ("disp", "accel", "bearing_force")
S_DISP, S_ACCEL, S_BEARING_FORCE = range(len(SHAFT_CHANNELS))

# Per-wheel trackers over the analysis window, updated at every step.
TRACKERS = ("max_abs_accel", "max_abs_driver_accel", "max_sr", "min_h", "drag_sum",
            "max_pressure", "petrov_sum", "friction_sum", "extra_sum", "passed_sum")
(TR_MAX_ABS_ACCEL, TR_MAX_ABS_DRIVER_ACCEL, TR_MAX_SR, TR_MIN_H,
 TR_DRAG_SUM,  # Σ over steps of |T_petrov| + |T_f| + |T_extra| + passed torque [N m]
 TR_MAX_PRESSURE,  # peak pressure × pressure-viscosity coefficient [-]
 TR_PETROV_SUM, TR_FRICTION_SUM, TR_EXTRA_SUM, TR_PASSED_SUM,
 ) = range(len(TRACKERS))

# Slots of the ``info`` output of the time loop.
INFO_SIZE = 5
(INFO_FAIL_STEP,  # the step that failed (1-based)
 INFO_FAIL_INDEX,  # where: a mesh index if INFO_FAIL_ON_MESH, else a DOF index
 INFO_EVALUATIONS,  # force evaluations so far
 INFO_FAIL_ITER,  # iterations spent on a step that did not converge
 INFO_FAIL_ON_MESH,  # 1.0 when INFO_FAIL_INDEX is a mesh (a film), 0.0 for a DOF
 ) = range(INFO_SIZE)

# Status codes returned by the time loop (names and messages: rattle_sweep.status).
OK, FILM_COLLAPSE, NO_CONVERGENCE, NON_FINITE = range(4)

# Driveline parameters (MODEL.md §2 v3), the slots of ``Params.driveline`` [SI].
DRIVELINE_PARAMS = ("inertia", "k1", "theta1", "k2", "hyst1", "hyst2", "c_in", "t0_in",
                    "omega_eps")
(D_INERTIA,  # I_in [kg m^2]: input shaft, its pinions and the clutch hub
 D_K1,  # pre-damper stiffness [N m/rad] over |θ| <= θ_1
 D_THETA1,  # pre-damper travel θ_1 [rad]
 D_K2,  # main-stage stiffness [N m/rad] beyond θ_1
 D_HYST1, D_HYST2,  # hysteresis friction torque of each stage [N m]
 D_C_IN,  # viscous drag of the input shaft [N m s/rad]
 D_T0_IN,  # constant drag of the input shaft [N m]
 D_OMEGA_EPS,  # regularisation speed of the friction [rad/s]
 ) = range(len(DRIVELINE_PARAMS))

# Stored driveline channels (block means): the input shaft and the clutch damper.
DRIVELINE_CHANNELS = ("input_accel", "damper_angle", "damper_torque", "damper_rate")
(DL_INPUT_ACCEL,  # absolute input-shaft angular acceleration [rad/s^2]
 DL_ANGLE,  # damper wind-up θ = φ_f − φ_in [rad]
 DL_TORQUE,  # damper torque T_d on the input shaft [N m]
 DL_RATE,  # θ̇ [rad/s]
 ) = range(len(DRIVELINE_CHANNELS))
