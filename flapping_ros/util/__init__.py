"""Small helpers every layer shares: one-line errors, progress, JSON, atomic figure files (no ROS).
"""
