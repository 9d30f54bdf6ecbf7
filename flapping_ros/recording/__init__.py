"""Offline analysis of a recording: traces per run, constant-parameter segments, St and tau',
sampling checks, reports and figures (no ROS).
"""
