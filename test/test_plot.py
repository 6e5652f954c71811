"""plot: reading a run from a bag, the tracking numbers, and the PNG (no ROS graph needed).

The bag is written here with bag.BagWriter from messages whose values are known in closed form:
commands sample q = sin(t + j), the arm lags by a constant 0.01 rad, so the tracking error is
0.01 rad (up to the third-order remainder of the setpoint extrapolation, < 1e-6).
"""

import sys
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip('rclpy')
pytest.importorskip('matplotlib')

from trajectory_planner.commands import plot  # noqa: E402

NAMES = ['joint1', 'joint2', 'joint3']
T0 = 100.0


def _stamp(msg, t):
    msg.header.stamp.sec = int(t)
    msg.header.stamp.nanosec = int(round((t - int(t)) * 1e9))


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from trajectory_planner.bag import BagWriter

    path = tmp_path_factory.mktemp('plot') / 'run'
    w = BagWriter(str(path))
    for topic, type_name in (('/joint_command', 'trajectory_msgs/msg/JointTrajectory'),
                             ('/joint_states', 'sensor_msgs/msg/JointState'),
                             ('/ee_pose', 'geometry_msgs/msg/PoseStamped')):
        w.add_topic(topic, type_name)
    phase = np.arange(3.0)
    for k in range(301):                                    # commands at 100 Hz for 3 s
        t = k / 100.0
        m = JointTrajectory(joint_names=NAMES)
        _stamp(m, T0 + t)
        m.points = [JointTrajectoryPoint(positions=np.sin(t + phase).tolist(),
                                         velocities=np.cos(t + phase).tolist(),
                                         accelerations=(-np.sin(t + phase)).tolist())]
        w.write('/joint_command', serialize_message(m), int((T0 + t) * 1e9))
    for k in range(150):                                    # states at 50 Hz, 3 ms later
        t = k / 50.0 + 0.003
        # reversed name order: the reader must reorder by name
        m = JointState(name=NAMES[::-1],
                       position=(np.sin(t + phase) - 0.01)[::-1].tolist(),
                       velocity=np.cos(t + phase)[::-1].tolist())
        _stamp(m, T0 + t)
        w.write('/joint_states', serialize_message(m), int((T0 + t) * 1e9))
        p = PoseStamped()
        _stamp(p, T0 + t)
        p.pose.position.x, p.pose.position.y = float(np.cos(t)), float(np.sin(t))
        w.write('/ee_pose', serialize_message(p), int((T0 + t) * 1e9))
    w.close()
    return str(path)


def test_load_run_orders_joints_and_times(bag):
    run = plot.load_run(bag)
    assert run.joint_names == NAMES[::-1]                   # the first joint_states' order
    assert run.t0 == pytest.approx(T0)
    assert run.cmd_t.size == 301 and run.js_t.size == 150 and run.ee_xyz.shape == (150, 3)
    # column 0 is joint3 (phase 2) in both streams
    np.testing.assert_allclose(run.cmd_q[:, 0], np.sin(run.cmd_t + 2.0), atol=1e-9)
    np.testing.assert_allclose(run.js_q[:, 2], np.sin(run.js_t + 0.0) - 0.01, atol=1e-9)
    np.testing.assert_allclose(run.cmd_qdd[:, 1], -np.sin(run.cmd_t + 1.0), atol=1e-9)


def test_tracking_error_is_the_lag(bag):
    run = plot.load_run(bag)
    t, err, rms, mx = plot.tracking(run)
    assert t.size == 150                                    # all inside [0, 3] s
    np.testing.assert_allclose(err, 0.01, atol=1e-6)
    np.testing.assert_allclose(rms, 0.01, atol=1e-6)
    np.testing.assert_allclose(mx, 0.01, atol=1e-6)


def test_load_run_decodes_without_rclpy_serialization(bag, monkeypatch):
    a = plot.load_run(bag)
    monkeypatch.setitem(sys.modules, 'rclpy.serialization', None)    # import now fails
    b = plot.load_run(bag)
    for x, y in zip(a[1:10], b[1:10]):
        np.testing.assert_allclose(x, y)


def test_plot_writes_a_png(bag, tmp_path, capsys):
    out = tmp_path / 'fig.png'
    assert plot.run(SimpleNamespace(bag=bag, output=str(out))) == 0
    data = out.read_bytes()
    assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 20000
    assert str(out) in capsys.readouterr().out


def test_plot_of_a_bag_without_joint_states_fails_with_a_message(tmp_path, capsys):
    from trajectory_planner.bag import BagWriter
    path = tmp_path / 'empty'
    w = BagWriter(str(path))
    w.add_topic('/goal', 'sensor_msgs/msg/JointState')
    w.close()
    assert plot.run(SimpleNamespace(bag=str(path), output=str(tmp_path / 'x.png'))) == 2
    assert 'no joint_states' in capsys.readouterr().err
    assert plot.run(SimpleNamespace(bag=str(tmp_path / 'nope'), output=None)) == 2


def test_commanded_and_actual_end_effector_from_the_robot(bag, tmp_path):
    from trajectory_planner.kinematics import load_robot
    robot = load_robot('lab_3dof')                 # joints joint1..3 (the bag has them reversed)
    run = plot.load_run(bag)
    phase = np.arange(3.0)
    q_cmd = np.sin(run.cmd_t[:, None] + phase)     # robot order, closed form
    np.testing.assert_allclose(plot.commanded_ee(run, robot),
                               robot.fk_batch(q_cmd)[:, :3, 3], atol=1e-9)
    t, e, rms, mx = plot.ee_tracking(run, robot)
    q = np.sin(t[:, None] + phase)
    expected = np.linalg.norm(robot.fk_batch(q)[:, :3, 3]
                              - robot.fk_batch(q - 0.01)[:, :3, 3], axis=1)
    np.testing.assert_allclose(e, expected, atol=1e-6)
    assert rms == pytest.approx(np.sqrt(np.mean(expected ** 2)), abs=1e-6)
    assert mx == pytest.approx(expected.max(), abs=1e-6) and mx > 1e-3
    out = tmp_path / 'ee.png'
    assert plot.run(SimpleNamespace(bag=bag, output=str(out), robot='lab_3dof')) == 0
    assert plot.commanded_ee(run._replace(joint_names=['a', 'b', 'c']), robot) is None
