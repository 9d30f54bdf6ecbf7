<!-- The live rig (and optionally the recorder and the Foxglove bridge) in one namespace, for users of XML launch files:
       ros2 launch flapping_ros rig.launch.xml namespace:=rig2 record:=true
     The same arguments as rig.launch.py, which it includes (one home for the logic: an empty
     re_f / amplitude / mass must not be passed to the rig at all, which XML cannot express). -->
<launch>
  <arg name="namespace" default="" description="the rig's namespace ('' = root), e.g. rig2"/>
  <arg name="params_file" default="$(find-pkg-share flapping_ros)/config/sim.yaml"
       description="ROS parameter file of the rig"/>
  <arg name="re_f" default="" description="re_f of the rig; empty: the parameter file's value"/>
  <arg name="amplitude" default="" description="amplitude of the rig; empty: the parameter file's value"/>
  <arg name="mass" default="" description="mass of the rig; empty: the parameter file's value"/>
  <arg name="record" default="false" description="also start the recorder in the same namespace (true/false)"/>
  <arg name="bag" default="" description="recorder output directory (empty: record's default)"/>
  <arg name="foxglove" default="false" description="also start the Foxglove bridge in the same namespace (true/false)"/>
  <arg name="foxglove_port" default="8765" description="the bridge's TCP port on 127.0.0.1"/>
  <arg name="use_sim_time" default="false" description="use_sim_time of every node started (true/false)"/>
  <include file="$(find-pkg-share flapping_ros)/launch/rig.launch.py">
    <arg name="namespace" value="$(var namespace)"/>
    <arg name="params_file" value="$(var params_file)"/>
    <arg name="re_f" value="$(var re_f)"/>
    <arg name="amplitude" value="$(var amplitude)"/>
    <arg name="mass" value="$(var mass)"/>
    <arg name="record" value="$(var record)"/>
    <arg name="bag" value="$(var bag)"/>
    <arg name="foxglove" value="$(var foxglove)"/>
    <arg name="foxglove_port" value="$(var foxglove_port)"/>
    <arg name="use_sim_time" value="$(var use_sim_time)"/>
  </include>
</launch>
