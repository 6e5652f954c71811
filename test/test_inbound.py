"""The planner's input limits on serialized messages (ros/inbound), the bound on diagnostic
messages and the command stream's thread (ros/command_stream), without a graph.

The byte limits are checked against rclpy's own serialization of the largest messages the
documented limits allow (every string MAX_STRING bytes, MAX_NAMES names and values, max_points
points or poses): each must be accepted and decode to itself; one name, point, pose or string
byte more must be refused before deserialization.
"""

import threading

import pytest

rclpy = pytest.importorskip('rclpy')

from control_msgs.msg import JointTrajectoryControllerState  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from helpers import wait_until  # noqa: E402
from nav_msgs.msg import Path  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import (  # noqa: E402
    JointTrajectory,
    JointTrajectoryPoint,
    MultiDOFJointTrajectoryPoint,
)

from trajectory_planner.errors import PlanningError  # noqa: E402
from trajectory_planner.ros import diagnostics, inbound  # noqa: E402
from trajectory_planner.ros.command_stream import CommandStream  # noqa: E402
from trajectory_planner.ros.inbound import MAX_NAMES, MAX_STRING  # noqa: E402

POINTS = 20
LONG = 'x' * (MAX_STRING - 1)            # MAX_STRING bytes with its terminator
NAMES = [f'{i:03d}' + LONG[3:] for i in range(MAX_NAMES)]
VALUES = [1.0] * MAX_NAMES


def _header(m):
    m.header.frame_id = LONG
    return m


def _point():
    return JointTrajectoryPoint(positions=VALUES, velocities=VALUES, accelerations=VALUES,
                                effort=VALUES)


def _pose():
    return _header(PoseStamped())


def largest():
    """{role: the largest message of the limits} (max_points = POINTS)."""
    from geometry_msgs.msg import Transform, Twist
    js = _header(JointState(name=NAMES, position=VALUES, velocity=VALUES, effort=VALUES))
    multi = MultiDOFJointTrajectoryPoint(transforms=[Transform()] * MAX_NAMES,
                                         velocities=[Twist()] * MAX_NAMES,
                                         accelerations=[Twist()] * MAX_NAMES)
    state = _header(JointTrajectoryControllerState(
        joint_names=NAMES, reference=_point(), feedback=_point(), error=_point(),
        output=_point(), multi_dof_joint_names=NAMES, multi_dof_reference=multi,
        multi_dof_feedback=multi, multi_dof_error=multi, multi_dof_output=multi))
    return {'goal': js, 'joint_states': js,
            'waypoints': _header(JointTrajectory(joint_names=NAMES,
                                                 points=[_point()] * POINTS)),
            'ee_goal': _pose(), 'ee_path': _header(Path(poses=[_pose()] * POINTS)),
            'controller_state': state}


@pytest.mark.parametrize('what', sorted(inbound.TOPICS))
def test_the_largest_message_of_the_limits_is_accepted_and_decodes_to_itself(what):
    msg = largest()[what]
    data = serialize_message(msg)
    assert len(data) <= inbound.max_bytes(what, POINTS)
    # the byte limit is that message's size, not a loose bound: it adds the worst padding of
    # each string (3 bytes; these strings of MAX_STRING bytes need none) and array (4 bytes)
    assert len(data) >= 0.98 * inbound.max_bytes(what, POINTS)
    assert inbound.Inbound(lambda: POINTS).decode(what, data) == msg


def _refused(what, msg, text, points=POINTS):
    data = msg if isinstance(msg, bytes) else serialize_message(msg)
    with pytest.raises(PlanningError) as err:
        inbound.Inbound(lambda: points).check(what, data)
    assert text in str(err.value) and str(err.value).endswith('not read'), str(err.value)
    assert len(str(err.value)) <= 200


@pytest.mark.parametrize('what', ['goal', 'joint_states', 'waypoints', 'controller_state'])
def test_one_name_more_or_one_string_byte_more_is_refused_before_reading(what):
    msg = largest()[what]
    field = 'name' if isinstance(msg, JointState) else 'joint_names'
    setattr(msg, field, NAMES + ['y'])
    _refused(what, msg, f'{MAX_NAMES + 1} names, more than the maximum of {MAX_NAMES}')
    setattr(msg, field, NAMES[:-1] + [LONG + 'x'])
    _refused(what, msg, f'a name of {MAX_STRING + 1} bytes, more than MAX_STRING')
    setattr(msg, field, NAMES)
    msg.header.frame_id = LONG + 'x'
    _refused(what, msg, f'a header.frame_id of {MAX_STRING + 1} bytes')


def test_one_point_or_pose_more_than_max_points_is_refused_before_reading():
    msg = largest()
    wp, path = msg['waypoints'], msg['ee_path']
    wp.points = [JointTrajectoryPoint()] * (POINTS + 1)       # small: under the byte limit
    _refused('waypoints', wp, f'{POINTS + 1} points, more than the maximum of {POINTS} '
             '(max_points)')
    path.poses = [PoseStamped()] * (POINTS + 1)
    _refused('ee_path', path, f'{POINTS + 1} poses, more than the maximum of {POINTS}')
    # the limit follows the parameter: the same messages pass with max_points one higher
    for what, m in (('waypoints', wp), ('ee_path', path)):
        inbound.Inbound(lambda: POINTS + 1).check(what, serialize_message(m))


def test_a_message_over_its_byte_limit_is_refused_with_both_sizes():
    limit = inbound.max_bytes('goal', POINTS)
    msg = JointState(name=['a'], position=[0.0] * (limit // 8))
    size = len(serialize_message(msg))
    _refused('goal', msg, f'message of {size:,} bytes, more than the limit of {limit:,} bytes')


@pytest.mark.parametrize('data', [b'', b'\x00', b'\x00\x01\x00\x00', b'\x00\x01\x00\x00' +
                                  b'\xff' * 40, b'\x00\x01\x00\x00' + b'\x00' * 7])
def test_garbage_is_refused_as_not_a_valid_message(data):
    for what in inbound.TOPICS:
        with pytest.raises(PlanningError, match='not a valid serialized message|more than'):
            inbound.Inbound(lambda: POINTS).decode(what, data)


def test_a_truncated_message_is_refused_by_the_deserializer():
    data = serialize_message(JointTrajectory(joint_names=['a'], points=[_point()] * 3))
    with pytest.raises(PlanningError, match=r'waypoints: not a valid serialized message'):
        inbound.Inbound(lambda: POINTS).decode('waypoints', data[:len(data) - 9])


def test_diagnostic_messages_are_bounded_with_their_length_noted():
    assert diagnostics.bounded('x' * diagnostics.MAX_MESSAGE) == 'x' * diagnostics.MAX_MESSAGE
    cut = diagnostics.bounded('y' * 10_000_000)
    assert cut == 'y' * diagnostics.MAX_MESSAGE + '... (10,000,000 characters)'


def test_command_stream_ticks_kicks_reports_errors_and_stops():
    ticks, errors, kicked = [], [], threading.Event()

    def tick():
        ticks.append(1)
        if len(ticks) == 5:
            raise RuntimeError('tick 5')
        if kicked.is_set():
            kicked.clear()
            ticks.append('kick')

    stream = CommandStream(tick, 200.0, on_error=errors.append)
    try:
        wait_until(lambda: len(ticks) >= 10, 10.0, what='10 ticks')
        assert [str(e) for e in errors] == ['tick 5']          # reported, and it went on
        stream.set_rate(1e-3)          # one tick every 1000 s from now on: only kicks tick
        wait_until(lambda: len(ticks) >= 11, 10.0, what='the tick of set_rate')
        n = len(ticks)
        kicked.set()
        stream.kick()
        wait_until(lambda: 'kick' in ticks[n:], 10.0, what='the kicked tick')
    finally:
        stream.stop()
    assert not stream._thread.is_alive()


def test_command_stream_priority_is_applied_or_says_why_not():
    notes = []
    stream = CommandStream(lambda: None, 100.0, on_error=notes.append, priority=1,
                           note=notes.append)
    try:
        wait_until(lambda: notes, 10.0, what='the priority note')
    finally:
        stream.stop()
    assert notes[0] == 'joint_command thread at SCHED_FIFO priority 1' or \
        notes[0].startswith('realtime_priority 1 not applied: ')
