"""Launch the trajectory_planner graph on a real ROS 2 install (colcon build + source).

    ros2 launch trajectory_planner trajectory_planner.launch.py
    ros2 launch trajectory_planner trajectory_planner.launch.py record:=false robot:=puma560

Starts planner, sim_arm, kinematics and (unless record:=false) recorder with the same parameter
file as `trajectory-planner demo` (config/params.yaml, installed to share/trajectory_planner).
Not runnable in the pip venv: there is no `launch` on PyPI; use `trajectory-planner demo` or
trajectory_planner.ros.graph.Graph there.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription


def generate_launch_description():
    share = get_package_share_directory('trajectory_planner')
    default_params = os.path.join(share, 'config', 'params.yaml')
    params_file = LaunchConfiguration('params_file')
    robot = LaunchConfiguration('robot')
    common = [params_file, {'robot': robot}]

    args = [
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='parameter file for every node'),
        DeclareLaunchArgument('robot', default_value='lab_3dof',
                              description='builtin robot name or robot file path'),
        DeclareLaunchArgument('record', default_value='true',
                              description='start the recorder (MCAP bag)'),
        DeclareLaunchArgument('bag', default_value='',
                              description='bag path for the recorder (empty: runs/recording_*)'),
    ]
    nodes = [
        Node(package='trajectory_planner', executable='planner', name='planner',
             parameters=common, output='screen', emulate_tty=True),
        Node(package='trajectory_planner', executable='sim_arm', name='sim_arm',
             parameters=common, output='screen', emulate_tty=True),
        Node(package='trajectory_planner', executable='kinematics', name='kinematics',
             parameters=common, output='screen', emulate_tty=True),
        Node(package='trajectory_planner', executable='recorder', name='recorder',
             parameters=[params_file, {'output': LaunchConfiguration('bag')}],
             condition=IfCondition(LaunchConfiguration('record')),
             output='screen', emulate_tty=True),
    ]
    return LaunchDescription(args + nodes)
