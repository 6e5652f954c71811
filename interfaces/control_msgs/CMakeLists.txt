# The pip path's copy of the part of control_msgs that trajectory_planner uses. The interface
# files are unchanged from ros-controls/control_msgs, branch `jazzy` (see VENDORED.md), so the
# type names and RIHS01 type hashes are those of the control_msgs that ROS 2 Jazzy ships.
# colcon skips this directory (COLCON_IGNORE): on a real ROS install the real package is used.
cmake_minimum_required(VERSION 3.10)
project(control_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(action_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(trajectory_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  msg/JointComponentTolerance.msg
  msg/JointTolerance.msg
  msg/JointTrajectoryControllerState.msg
  action/FollowJointTrajectory.action
  DEPENDENCIES action_msgs builtin_interfaces std_msgs trajectory_msgs
)
ament_export_dependencies(rosidl_default_runtime)
ament_package()
