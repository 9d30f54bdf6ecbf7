"""The ROS 2 layer: the only one that imports rclpy, ament_index or message packages.

Runtime (init, signals), QoS, message types, parameter services, and the sim, record and replay
nodes. Each node module builds its node and spins; the logic lives in the layers below.
"""
