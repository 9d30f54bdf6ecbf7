"""The live rig without ROS: settings, the engine that steps the model, pacing against the wall
clock, stroke averages, sensor noise and frame names. The ROS node in ``flapping_ros.ros`` is a
thin adapter over this package.
"""
