"""Pure Numba compute kernels (imported as ``rattle_sweep.kernels``).

========== ==========================================================
module     job
========== ==========================================================
jit        the decorator policy shared by every kernel
arith      exact arithmetic for the time loop (a floor-mod without the fmod call)
layout     named table columns, stored channels, trackers, flanks, status codes
films      film load (eq. 2), flank friction (eq. 4), Petrov drag (eq. 5)
bearings   non-linear rolling-bearing restoring force (eqs. 10-15)
excitation prescribed input-shaft motion as a harmonic series (MODEL §2)
driveline  the clutch damper's torque and the input shaft's DOF (MODEL §2 v3)
newmark    the Newmark-beta time loop: mesh loads, wheel drag, shaft forces, the
           step iteration (fixed step, optional step control), block means, trackers
tables     the mesh tables' line integrals (bit-identical to the numpy reference)
statics    the static solve's finite-difference Jacobian
decimate   the analysis window's FIR decimation (bit-identical to resample_poly)
========== ==========================================================

Kernels take float64 arrays and scalars, write into caller-allocated outputs
and return status codes; they never raise, log or touch files.
"""
