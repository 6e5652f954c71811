"""The interfaces built from interfaces/: the vendored control_msgs and tf2_msgs subsets are
Jazzy's (same type hashes), our own package builds and imports, colcon skips the vendored
copies."""
import json
import os
import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
IFACES = ROOT / 'interfaces'

# measured on a ROS 2 Jazzy install (control_msgs 5.x): `ros2 topic info --verbose` of a
# joint_trajectory_controller's controller_state
JAZZY_CONTROLLER_STATE_HASH = ('RIHS01_51d8dd89cc624cbe9daaeeb4d80d6de9b86168ffdc3be41fefc0953e3'
                               'c26e480')

# tf2_msgs/msg/TFMessage of ROS 2 Jazzy (tf2_msgs 0.36.x), as published with the Jazzy RIHS01
# hashes of other ROS 2 client libraries (copper-rs cu_ros2_payloads, tf2_msgs.rs)
JAZZY_TF_MESSAGE_HASH = 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'


def test_colcon_skips_the_vendored_copy_and_builds_ours():
    assert (IFACES / 'control_msgs' / 'COLCON_IGNORE').exists()
    assert (IFACES / 'tf2_msgs' / 'COLCON_IGNORE').exists()
    assert '<exec_depend>tf2_msgs</exec_depend>' in (ROOT / 'package.xml').read_text()
    assert not (IFACES / 'trajectory_planner_interfaces' / 'COLCON_IGNORE').exists()
    assert '<exec_depend>control_msgs</exec_depend>' in (ROOT / 'package.xml').read_text()


def test_vendored_files_are_the_jazzy_definitions():
    tol = (IFACES / 'control_msgs' / 'msg' / 'JointTolerance.msg').read_text()
    assert 'float64 position' in tol and 'string name' in tol
    fb = (IFACES / 'control_msgs' / 'action' / 'FollowJointTrajectory.action').read_text()
    # master (6.x) added these to the feedback, which changes the type hash
    assert 'int32 index' not in fb and 'multi_dof_index' not in fb
    assert 'speed_scaling_factor' in (IFACES / 'control_msgs' / 'msg' /
                                      'JointTrajectoryControllerState.msg').read_text()


def test_vendored_tf_message_is_the_jazzy_definition():
    # byte for byte the file of ros2/geometry2 tag 0.36.4 (branch jazzy)
    assert (IFACES / 'tf2_msgs' / 'msg' / 'TFMessage.msg').read_text() == \
        'geometry_msgs/TransformStamped[] transforms\n'
    assert sorted(p.name for p in (IFACES / 'tf2_msgs').rglob('*.msg')) == ['TFMessage.msg']
    assert (IFACES / 'tf2_msgs' / 'LICENSE').read_text().startswith('BSD 3-Clause License')


def _type_hashes(package, rel):
    # AMENT_PREFIX_PATH on a ROS install; a pip venv has no such variable: its own prefix
    prefixes = os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) + [sys.prefix]
    path = next(p for p in (pathlib.Path(x) / 'share' / package / rel for x in prefixes if x)
                if p.exists())
    return {h['type_name']: h['hash_string'] for h in json.loads(path.read_text())['type_hashes']}


def test_built_control_msgs_has_jazzys_type_hash():
    pytest.importorskip('control_msgs')
    hashes = _type_hashes('control_msgs', 'msg/JointTrajectoryControllerState.json')
    assert hashes['control_msgs/msg/JointTrajectoryControllerState'] == \
        JAZZY_CONTROLLER_STATE_HASH
    from control_msgs.action import FollowJointTrajectory
    r = FollowJointTrajectory.Result
    assert (r.SUCCESSFUL, r.INVALID_GOAL, r.INVALID_JOINTS, r.OLD_HEADER_TIMESTAMP,
            r.PATH_TOLERANCE_VIOLATED, r.GOAL_TOLERANCE_VIOLATED) == (0, -1, -2, -3, -4, -5)
    from trajectory_planner import execution
    assert (execution.SUCCESSFUL, execution.INVALID_GOAL, execution.INVALID_JOINTS,
            execution.OLD_HEADER_TIMESTAMP, execution.PATH_TOLERANCE_VIOLATED,
            execution.GOAL_TOLERANCE_VIOLATED) == (0, -1, -2, -3, -4, -5)


def test_built_tf2_msgs_has_jazzys_type_hash():
    pytest.importorskip('tf2_msgs')
    hashes = _type_hashes('tf2_msgs', 'msg/TFMessage.json')
    assert hashes['tf2_msgs/msg/TFMessage'] == JAZZY_TF_MESSAGE_HASH
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage
    msg = TFMessage(transforms=[TransformStamped(child_frame_id='link1')])
    assert msg.transforms[0].child_frame_id == 'link1'


def test_compute_fk_service_builds():
    pytest.importorskip('trajectory_planner_interfaces')
    from trajectory_planner_interfaces.srv import ComputeFK
    req = ComputeFK.Request(joint_names=['joint1'], positions=[0.5], all_links=True)
    assert list(req.positions) == [0.5]
    res = ComputeFK.Response()
    for field in ('success', 'message', 'pose', 'jacobian', 'manipulability', 'condition_number',
                  'singular', 'link_names', 'link_poses'):
        assert hasattr(res, field)


def test_ik_and_plan_services_build():
    pytest.importorskip('trajectory_planner_interfaces')
    from trajectory_planner_interfaces.srv import ComputeIK, PlanTrajectory
    req = ComputeIK.Request(mode=ComputeIK.Request.PLANAR, seed=[0.1, 0.2, 0.3])
    assert (ComputeIK.Request.POSE, ComputeIK.Request.POSITION, req.mode) == (0, 1, 2)
    assert req.target.header.frame_id == '' and list(req.seed) == [0.1, 0.2, 0.3]
    for field in ('success', 'message', 'joint_names', 'positions', 'residual',
                  'position_error', 'orientation_error', 'iterations', 'seeds_tried'):
        assert hasattr(ComputeIK.Response(), field)
    req = PlanTrajectory.Request(spec='profile: cubic', rate=50.0)
    for field in ('profile', 'robot', 'waypoints', 'max_velocity', 'max_acceleration',
                  'via_velocities', 'timing', 'cruise_velocity', 'allow_violations'):
        assert hasattr(req, field)
    res = PlanTrajectory.Response()
    assert res.trajectory.points == [] and res.duration == 0.0 and list(res.warnings) == []
