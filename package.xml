<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>flapping_ros</name>
  <version>0.1.0</version>
  <description>
    Live simulated heaving-plate flapping rig (quasi-steady model of Pomerenk and Ristroph),
    MCAP recorder/replay and offline Strouhal / growth-time analysis.
  </description>
  <maintainer email="flapping-ros@example.com">flapping_ros developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>launch_xml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- rosdep has no key for the mcap library itself; this pip key installs it as a dependency. -->
  <exec_depend>mcap-ros2-support</exec_depend>
  <!-- The studies (calibrate, uncertainty, sensitivity) need SALib, dask and distributed
       (requirements.txt). rosdistro's rosdep/python.yaml and base.yaml (snapshot of
       2026-08-22) have no key for any of them (nor a -pip key), so they cannot be declared
       here; install them with `pip install -r requirements.txt` (docs/dependencies.md).
       The bag reader's optional zstandard / lz4 decompressors come with mcap (no rosdep key
       either). -->

  <test_depend>python3-pytest</test_depend>
  <!-- rosbags: the tests' independent MCAP reader; psutil: the tests' socket checks. -->
  <test_depend>python3-rosbags-pip</test_depend>
  <test_depend>python3-psutil</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
