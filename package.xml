<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trajectory_planner</name>
  <version>0.1.0</version>
  <description>Smooth, limit-respecting joint trajectories (cubic, quintic, sinusoidal, LSPB,
    splines, via points), forward kinematics and Jacobians, a simulated arm, and MCAP recording,
    replay and plotting for ROS 2 Jazzy.</description>
  <maintainer email="dev@trajectory-planner.invalid">trajectory_planner developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_python</buildtool_depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <!-- the real control_msgs on a ROS install; a pip install builds the vendored Jazzy subset in
       interfaces/control_msgs (skipped by colcon: COLCON_IGNORE) -->
  <exec_depend>control_msgs</exec_depend>
  <!-- the real tf2_msgs on a ROS install; a pip install builds the vendored Jazzy TFMessage in
       interfaces/tf2_msgs (skipped by colcon: COLCON_IGNORE) -->
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>trajectory_planner_interfaces</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- mcap has no rosdep key on every distro: `pip install mcap` where it is missing -->
  <exec_depend>python3-mcap</exec_depend>
  <!-- ruckig (Python bindings; jerk-limited moves from a moving state, profiles/scurve.py) has
       no rosdep key for its Python module (ros-jazzy-ruckig is the C++ library only):
       `pip install ruckig` -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
