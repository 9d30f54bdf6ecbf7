"""flapping_ros: a live ROS 2 heaving-plate rig and the quasi-steady model behind it.

The model core (constants, coefficients, dynamics, rig, integrate, stability, return_map)
is plain numpy/scipy with no ROS import; the ROS nodes are thin adapters over it.
Paper: O. Pomerenk and L. Ristroph, "Quasi-steady aerodynamics predicts the dynamics of
flapping locomotion" (equation numbers in docstrings refer to it).
"""
__version__ = '0.1.0'
