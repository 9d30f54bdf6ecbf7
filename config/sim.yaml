# Parameters of the live rig (ROS 2 parameter-file format), for
#   ros2 run flapping_ros sim --ros-args --params-file config/sim.yaml
#   flapping-ros sim --ros-args --params-file config/sim.yaml
# "/**/flapping_sim" matches the node in any namespace (-r __ns:=/rig1 ...); a plain
# "flapping_sim" key would only match the node in the root namespace.
# Floats may be written as integers. Every value is checked; see `ros2 param describe`.
/**/flapping_sim:
  ros__parameters:
    # Dimensionless inputs of the paper (section 2.2); live: ros2 param set /flapping_sim re_f 100
    re_f: 10000.0          # flapping Reynolds number Re_f = rho a f l / mu (takes effect at once)
    amplitude: 1.0         # A = a / l (takes effect at the next stroke start)
    mass: 1.0              # M = (m + m11) / (rho l^2) (takes effect at once)
    initial_speed: 0.01    # v_x'(0) [chords per period], at start and after ~/reset
    # Pace and output (live)
    real_time_factor: 1.0  # simulated seconds per wall-clock second
    publish_rate_hz: 1000.0   # odom, wrench/lift, wrench/drag, wrench/aero, /clock
    diagnostics_rate_hz: 2.0
    publish_clock: true    # read-only; false: no /clock publisher at all (all but one rig)
    # Odom's covariance diagonals (live): [m^2] / [m^2/s^2] linear, [rad^2] / [rad^2/s^2] rotational
    pose_covariance: 1.0e-9
    twist_covariance: 1.0e-9
    # frame_prefix is left out on purpose: its default follows the namespace (rig2/odom under
    # /rig2); a value here would apply to the rig in every namespace.
    # A force sensor's white noise and bias on the published wrenches only (never the physics)
    force_noise_std: 0.0   # [N] per x/z component of wrench/lift and wrench/drag
    force_bias: 0.0        # [N] added to each of those components
    noise_seed: 0          # whole number; the noise at step n is default_rng([seed, n])
    # The rig for SI output (read-only: set here or with -p at start)
    chord: 0.05            # l [m]
    span: 0.25             # s [m]; forces are for the whole span
    frequency: 1.0         # f [Hz]
    density: 1000.0        # rho [kg/m^3] (water)
    dt: 0.001              # RK4 step [flapping periods]; 1/dt must be an integer
    # The nine aerodynamic constants of eq. 2.4 (paper defaults; angles in radians; live)
    alpha_s: 0.2617993877991494    # 15 deg
    delta_s: 0.08726646259971647   # 5 deg
    c_l_i: 5.0
    c_d_0_ft: 0.1
    c_d_0_sf: 1.3
    c_d_i: 5.0
    c_l_pi4: 1.0
    c_d_pi2_hr: 1.8
    c_d_pi2_lr: 20.0
