"""ros/convert: message round trips (through CDR serialization) and validation errors."""
import math

import numpy as np
import pytest

pytest.importorskip('rclpy')

from builtin_interfaces.msg import Duration, Time  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

from trajectory_planner.errors import PlanningError  # noqa: E402
from trajectory_planner.ros import convert  # noqa: E402
from trajectory_planner.trajectory import Trajectory  # noqa: E402

NAMES = ['joint1', 'joint2', 'joint3']


def cubic_traj():
    # q(t) = q0 + c2 t^2 + c3 t^3 per joint on [0, 2]
    c = np.array([[0.0, 1.0, -1.0], [0.0, 0.0, 0.0], [0.3, -0.6, 0.15], [-0.1, 0.2, -0.05]])
    return Trajectory.from_power_coeffs([0.0, 2.0], c, NAMES)


def roundtrip(msg):
    return deserialize_message(serialize_message(msg), type(msg))


def make_traj_msg(names, times, positions, velocities=None):
    msg = JointTrajectory()
    msg.joint_names = list(names)
    for i, (t, p) in enumerate(zip(times, positions)):
        pt = JointTrajectoryPoint()
        pt.positions = [float(x) for x in p]
        if velocities is not None and velocities[i] is not None:
            pt.velocities = [float(x) for x in velocities[i]]
        pt.time_from_start = convert.sec_to_duration(t)
        msg.points.append(pt)
    return msg


def test_duration_helpers():
    d = convert.sec_to_duration(1.5)
    assert (d.sec, d.nanosec) == (1, 500_000_000)
    d = convert.sec_to_duration(0.9999999999)      # rounds up into the next second
    assert (d.sec, d.nanosec) == (1, 0)
    d = convert.sec_to_duration(-0.25)
    assert (d.sec, d.nanosec) == (-1, 750_000_000)
    assert convert.duration_to_sec(Duration(sec=2, nanosec=250_000_000)) == 2.25
    assert convert.time_to_sec(convert.to_time_msg(12.5)) == 12.5
    assert convert.to_time_msg(None) == Time()
    with pytest.raises(PlanningError):
        convert.sec_to_duration(math.inf)


@pytest.mark.parametrize('fast', [True, False])
def test_trajectory_to_msg_values_times_and_stamp(fast, monkeypatch):
    monkeypatch.setattr(convert, '_FAST', fast and convert._FAST)
    traj = cubic_traj()
    msg = roundtrip(convert.trajectory_to_msg(traj, rate=10.0, stamp=3.25, frame_id='base'))
    assert msg.joint_names == NAMES
    assert convert.time_to_sec(msg.header.stamp) == 3.25 and msg.header.frame_id == 'base'
    assert len(msg.points) == 21
    t = np.array([convert.duration_to_sec(p.time_from_start) for p in msg.points])
    assert t == pytest.approx(np.arange(21) / 10.0, abs=1e-9)
    q = np.array([p.positions for p in msg.points])
    qd = np.array([p.velocities for p in msg.points])
    qdd = np.array([p.accelerations for p in msg.points])
    c = np.array([[0.0, 1.0, -1.0], [0.3, -0.6, 0.15], [-0.1, 0.2, -0.05]])
    tt = t[:, None]
    assert q == pytest.approx(c[0] + c[1] * tt ** 2 + c[2] * tt ** 3, abs=1e-12)
    assert qd == pytest.approx(2 * c[1] * tt + 3 * c[2] * tt ** 2, abs=1e-12)
    assert qdd == pytest.approx(2 * c[1] + 6 * c[2] * tt, abs=1e-12)
    assert all(len(p.effort) == 0 for p in msg.points)


def test_trajectory_to_msg_at_given_times_relative_to_t0():
    traj = cubic_traj().shifted(5.0)
    msg = convert.trajectory_to_msg(traj, times=[5.0, 5.5, 7.0], velocities=False)
    t = [convert.duration_to_sec(p.time_from_start) for p in msg.points]
    assert t == pytest.approx([0.0, 0.5, 2.0])
    assert len(msg.points[1].velocities) == 0 and len(msg.points[1].accelerations) == 3
    assert list(msg.points[2].positions) == pytest.approx(traj.position(7.0).tolist())


def test_msg_to_waypoints_roundtrip_and_reorder():
    traj = cubic_traj()
    msg = roundtrip(convert.trajectory_to_msg(traj, rate=4.0))
    # the message in another joint order must come back in the robot's order
    perm = [2, 0, 1]
    msg.joint_names = [NAMES[i] for i in perm]
    for p in msg.points:
        p.positions = [p.positions[i] for i in perm]
        p.velocities = [p.velocities[i] for i in perm]
        p.accelerations = [p.accelerations[i] for i in perm]
    wp = convert.msg_to_waypoints(msg, NAMES)
    assert wp.joint_names == NAMES
    assert wp.times == pytest.approx(np.arange(9) / 4.0)
    s = traj.sample_at(wp.times)
    assert wp.q == pytest.approx(s.q, abs=1e-12)
    assert wp.qd == pytest.approx(s.qd, abs=1e-12)
    assert wp.qdd == pytest.approx(s.qdd, abs=1e-12)
    assert wp.qd_given.all() and wp.qdd_given.all()


def test_msg_to_waypoints_untimed_and_partial_velocities():
    msg = make_traj_msg(NAMES, [0, 0, 0], [[0, 0, 0], [1, 1, 1], [2, 2, 2]],
                        velocities=[None, [0.5, 0.5, 0.5], None])
    wp = convert.msg_to_waypoints(msg, NAMES)
    assert wp.times is None            # all zero: time them from the limits
    assert wp.qdd is None and wp.qdd_given is None
    assert wp.qd_given.tolist() == [False, True, False]
    assert np.isnan(wp.qd[0]).all() and wp.qd[1].tolist() == [0.5, 0.5, 0.5]


@pytest.mark.parametrize('mutate, match', [
    (lambda m: m.points.clear(), 'no points'),
    (lambda m: setattr(m.points[1], 'positions', [0.0, 1.0]), r'points\[1\].positions: expected 3'),
    (lambda m: setattr(m.points[1], 'positions', [0.0, math.nan, 1.0]), 'joint2 is not finite'),
    (lambda m: setattr(m.points[2], 'positions', [0.0, 0.0, math.inf]), 'joint3 is not finite'),
    (lambda m: setattr(m.points[0], 'velocities', [0.0]), r'points\[0\].velocities: expected 3'),
    (lambda m: setattr(m.points[0], 'velocities', [0.0, math.nan, 0.0]), 'velocities'),
    (lambda m: setattr(m, 'joint_names', ['joint1', 'joint1', 'joint3']), 'duplicate'),
    (lambda m: setattr(m, 'joint_names', ['joint1', 'joint2', 'elbow']), "unknown.*'elbow'"),
    (lambda m: setattr(m, 'joint_names', []), 'no joint names'),
    (lambda m: setattr(m.points[2], 'time_from_start', Duration(sec=1)),
     r'points\[2\].time_from_start: times must increase'),
    (lambda m: setattr(m.points[1], 'time_from_start', Duration(sec=-1)), 'negative'),
])
def test_msg_to_waypoints_rejects(mutate, match):
    msg = make_traj_msg(NAMES, [0.0, 1.0, 2.0], [[0, 0, 0], [0.5, 0.5, 0.5], [1, 1, 1]])
    mutate(msg)
    with pytest.raises(PlanningError, match=match):
        convert.msg_to_waypoints(msg, NAMES)


def test_msg_to_waypoints_limits_and_max_points():
    msg = make_traj_msg(NAMES, [0.0, 1.0], [[0, 0, 0], [0.5, 2.5, 0.5]])
    lim = np.array([[-2.0, 2.0]] * 3)
    with pytest.raises(PlanningError, match=r'points\[1\]: joint2 = 2.5 is outside'):
        convert.msg_to_waypoints(msg, NAMES, position_limits=lim)
    with pytest.raises(PlanningError, match='more than the maximum of 1'):
        convert.msg_to_waypoints(msg, NAMES, max_points=1)
    missing = make_traj_msg(NAMES[:2], [0.0], [[0, 0]])
    with pytest.raises(PlanningError, match=r"missing joint\(s\) \['joint3'\]"):
        convert.msg_to_waypoints(missing, NAMES)


def test_command_roundtrip_reordered():
    msg = roundtrip(convert.command_to_msg(['joint3', 'joint1', 'joint2'], [3.0, 1.0, 2.0],
                                           [0.3, 0.1, 0.2]))
    assert len(msg.points) == 1
    cmd = convert.msg_to_command(msg, NAMES)
    assert cmd.q.tolist() == [1.0, 2.0, 3.0]
    assert cmd.qd.tolist() == [0.1, 0.2, 0.3]
    assert cmd.qdd.tolist() == [0.0, 0.0, 0.0]     # not given -> zero
    msg.points.append(JointTrajectoryPoint())
    with pytest.raises(PlanningError, match='exactly one point, got 2'):
        convert.msg_to_command(msg, NAMES)
    bad = convert.command_to_msg(NAMES, [0.0, 4.0, 0.0])
    with pytest.raises(PlanningError, match='joint2 = 4 is outside'):
        convert.msg_to_command(bad, NAMES, position_limits=[[-3, 3]] * 3)


def test_joint_state_roundtrip_and_validation():
    msg = roundtrip(convert.joint_state_msg(['joint2', 'joint3', 'joint1'], [2.0, 3.0, 1.0],
                                            stamp=7.5))
    js = convert.joint_state_to_arrays(msg, NAMES)
    assert js.q.tolist() == [1.0, 2.0, 3.0] and js.qd is None and js.effort is None
    assert js.stamp == 7.5
    with pytest.raises(PlanningError, match='velocity: expected 3'):
        convert.joint_state_to_arrays(msg, NAMES, require_velocity=True)
    msg.velocity = [0.0, 0.0]
    with pytest.raises(PlanningError, match='velocity: expected 3'):
        convert.joint_state_to_arrays(msg, NAMES)
    msg.velocity = [0.2, 0.3, 0.1]
    assert convert.joint_state_to_arrays(msg, NAMES).qd.tolist() == [0.1, 0.2, 0.3]
    msg.position = [0.0, math.nan, 0.0]
    with pytest.raises(PlanningError, match=r'joint_states.position: joint3 is not finite'):
        convert.joint_state_to_arrays(msg, NAMES)
    empty = JointState()
    with pytest.raises(PlanningError, match='no joint names'):
        convert.joint_state_to_arrays(empty, NAMES)


def test_samples_to_msg_shape_errors():
    with pytest.raises(PlanningError, match=r'positions: expected shape \(2, 3\)'):
        convert.samples_to_msg(NAMES, [0.0, 1.0], np.zeros((2, 2)))


try:
    from hypothesis import given, settings
    from hypothesis import strategies as st
    from hypothesis.extra.numpy import arrays
except ImportError:    # pragma: no cover - hypothesis is a test dependency
    given = None

if given is not None:
    @settings(max_examples=40, deadline=None)
    @given(st.integers(1, 30), st.integers(1, 7), st.data())
    def test_samples_roundtrip_property(N, n, data):
        floats = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
        q = data.draw(arrays(float, (N, n), elements=floats))
        qd = data.draw(arrays(float, (N, n), elements=floats))
        steps = data.draw(arrays(float, (N,), elements=st.floats(1e-3, 100.0)))
        t = np.cumsum(steps) - steps[0]           # strictly increasing from 0
        names = [f'j{i}' for i in range(n)]
        msg = roundtrip(convert.samples_to_msg(names, t, q, qd))
        wp = convert.msg_to_waypoints(msg, names[::-1])     # reordered on the way back
        assert wp.joint_names == names[::-1]
        np.testing.assert_array_equal(wp.q, q[:, ::-1])
        np.testing.assert_array_equal(wp.qd, qd[:, ::-1])
        assert wp.qdd is None
        if N > 1:
            assert wp.times == pytest.approx(t, abs=1e-9)   # nanosecond resolution


def test_rejections_echo_a_bounded_share_of_the_names():
    # a message with 100,000 unknown names once gave a 988,979-character diagnostic
    names = [f'n{i}' for i in range(100_000)] + ['x' * 10_000]
    msg = JointState(name=names, position=[0.0] * len(names))
    with pytest.raises(PlanningError) as err:
        convert.joint_state_to_arrays(msg, ['joint1', 'joint2', 'joint3'], where='goal')
    text = str(err.value)
    assert len(text) < 300
    assert "unknown joint name(s) ['n0', 'n1', 'n2', 'n3', 'n4', ... and 99,996 more]" in text
