"""The quasi-steady heaving-plate model and its solvers (paper sections 2-5; numpy/scipy, no ROS).

constants and coefficients (eqs. 2.4-2.6), dynamics (eq. 2.3), scaling (SI <-> dimensionless),
inputs (validation), integrate (time stepping), return_map (half-stroke map, flight branches),
stability (Floquet tau', Re_f*), growth_fit (brute-force tau'), bracketing (vector root finding).
"""
