# The nine aerodynamic constants of eq. 2.4 (paper defaults). Angles in radians.
# Load with: flapping-ros solve --constants config/aero_constants.yaml ...
aero_constants:
  alpha_s: 0.2617993877991494   # 15 deg
  delta_s: 0.08726646259971647  # 5 deg
  c_l_i: 5.0
  c_d_0_ft: 0.1
  c_d_0_sf: 1.3
  c_d_i: 5.0
  c_l_pi4: 1.0
  c_d_pi2_hr: 1.8
  c_d_pi2_lr: 20.0
