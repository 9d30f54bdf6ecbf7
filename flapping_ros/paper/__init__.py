"""The paper's results: data, figures and the pipeline behind ``flapping-ros paper`` (no ROS).
"""
