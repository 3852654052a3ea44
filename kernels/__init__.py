"""Pure Numba compute kernels (imported as ``rattle_sweep.kernels``).

========== ==========================================================
module     job
========== ==========================================================
jit        the decorator policy shared by every kernel
films      film load (eq. 2), flank friction (eq. 4), Petrov drag (eq. 5)
bearings   non-linear rolling-bearing restoring force (eqs. 10-15)
excitation prescribed input-shaft motion as a harmonic series (MODEL §2)
newmark    the fixed-step Newmark-beta time loop for the whole gearbox
========== ==========================================================

Kernels take float64 arrays and scalars, write into caller-allocated outputs
and return status codes; they never raise, log or touch files.
"""
