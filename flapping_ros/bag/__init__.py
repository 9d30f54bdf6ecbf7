"""rosbag2-compatible MCAP bags without ROS: metadata, writer, reader, CDR decoding, health and
repair. Message definitions come in from the caller (``flapping_ros.ros`` looks them up).
"""
