# The pip path's copy of the one tf2_msgs interface trajectory_planner uses (TFMessage, for /tf
# and /tf_static). The interface file is unchanged from ros2/geometry2, branch `jazzy` (see
# VENDORED.md), so the type name and RIHS01 type hash are those of the tf2_msgs that ROS 2 Jazzy
# ships. colcon skips this directory (COLCON_IGNORE): on a real ROS install the real package is
# used.
cmake_minimum_required(VERSION 3.10)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  msg/TFMessage.msg
  DEPENDENCIES builtin_interfaces geometry_msgs
)
ament_export_dependencies(rosidl_default_runtime)
ament_package()
