"""The Foxglove view of the rig (ROS-free): channels, parameter values, the St channel and the
WebSocket server that the live bridge (ros/foxglove_bridge.py) and ``replay --foxglove`` share."""
