"""cdr: serialized JointTrajectory from arrays, byte for byte against independent encoders;
the decoder against messages those encoders wrote; the one seconds -> (sec, nanosec) split.

References: the rosbags library's CDR serializer (its own implementation, messages built here
field by field) and rclpy's deserializer (the C type support the subscribers use).
"""
import math

import numpy as np
import pytest

pytest.importorskip('rclpy')
rosbags_typesys = pytest.importorskip('rosbags.typesys')

from rclpy.serialization import deserialize_message  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from trajectory_planner.cdr import (  # noqa: E402
    CommandEncoder,
    decode_joint_state,
    decode_joint_trajectory,
    decode_pose_stamped,
    encode_joint_trajectory,
    header_stamp,
    split_seconds,
)
from trajectory_planner.errors import PlanningError  # noqa: E402
from trajectory_planner.ros import convert  # noqa: E402

TS = rosbags_typesys.get_typestore(rosbags_typesys.Stores.ROS2_JAZZY)
T = TS.types
JT = 'trajectory_msgs/msg/JointTrajectory'


def split(t):
    """builtin_interfaces Duration fields of t seconds (round to the nearest nanosecond)."""
    sec = math.floor(t)
    ns = round((t - sec) * 1e9)
    if ns == 10 ** 9:
        sec, ns = sec + 1, 0
    return int(sec), int(ns)


def reference(names, t, q, qd, qdd, stamp, frame_id):
    """The same message built with rosbags' types and serialized by rosbags."""
    empty = np.zeros(0)
    points = []
    for k, tk in enumerate(t):
        sec, ns = split(float(tk))
        points.append(T['trajectory_msgs/msg/JointTrajectoryPoint'](
            positions=np.array(q[k], dtype=float) if q is not None else empty,
            velocities=np.array(qd[k], dtype=float) if qd is not None else empty,
            accelerations=np.array(qdd[k], dtype=float) if qdd is not None else empty,
            effort=empty,
            time_from_start=T['builtin_interfaces/msg/Duration'](sec=sec, nanosec=ns)))
    msg = T[JT](
        header=T['std_msgs/msg/Header'](
            stamp=T['builtin_interfaces/msg/Time'](sec=stamp[0], nanosec=stamp[1]),
            frame_id=frame_id),
        joint_names=list(names), points=points)
    return bytes(TS.serialize_cdr(msg, JT))


def random_case(rng):
    n = int(rng.integers(1, 8))
    N = int(rng.integers(0, 12))
    # name and frame lengths move every later field through all alignments
    names = ['j' * int(rng.integers(0, 7)) + str(i) for i in range(n)]
    t = np.sort(rng.uniform(0.0, 5.0, N)) * rng.choice([1.0, 1e3])
    q = rng.normal(size=(N, n))
    qd = None if rng.random() < 0.3 else rng.normal(size=(N, n))
    qdd = None if rng.random() < 0.3 else rng.normal(size=(N, n))
    stamp = (int(rng.integers(0, 2 ** 31)), int(rng.integers(0, 10 ** 9)))
    return names, t, q, qd, qdd, stamp, 'f' * int(rng.integers(0, 9))


def test_bytes_equal_rosbags_and_decode_with_rclpy():
    rng = np.random.default_rng(7)
    for _ in range(400):
        names, t, q, qd, qdd, stamp, frame = random_case(rng)
        ours = encode_joint_trajectory(names, t, q, qd, qdd, stamp, frame)
        assert ours == reference(names, t, q, qd, qdd, stamp, frame)
        msg = deserialize_message(ours, JointTrajectory)
        assert list(msg.joint_names) == names and msg.header.frame_id == frame
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == stamp
        assert len(msg.points) == t.size
        for k, pt in enumerate(msg.points):
            assert list(pt.positions) == q[k].tolist()
            assert list(pt.velocities) == ([] if qd is None else qd[k].tolist())
            assert list(pt.accelerations) == ([] if qdd is None else qdd[k].tolist())
            assert len(pt.effort) == 0
            assert (pt.time_from_start.sec, pt.time_from_start.nanosec) == split(t[k])


def test_nanosecond_rounding_carries_into_seconds():
    ours = encode_joint_trajectory(['a'], [0.9999999999, 2.5], [[1.0], [2.0]])
    msg = deserialize_message(ours, JointTrajectory)
    assert [(p.time_from_start.sec, p.time_from_start.nanosec) for p in msg.points] == \
        [(1, 0), (2, 500_000_000)]


def test_samples_to_cdr_matches_samples_to_msg_and_checks_shapes():
    rng = np.random.default_rng(3)
    names = ['shoulder', 'elbow', 'wrist']
    t = np.linspace(0.0, 1.0, 7)
    q, qd, qdd = rng.normal(size=(3, 7, 3))
    raw = convert.samples_to_cdr(names, t, q, qd, qdd, stamp=12.25, frame_id='base')
    assert deserialize_message(raw, JointTrajectory) == \
        convert.samples_to_msg(names, t, q, qd, qdd, stamp=12.25, frame_id='base')
    with pytest.raises(PlanningError, match=r'velocities: expected shape \(7, 3\)'):
        convert.samples_to_cdr(names, t, q, qd[:, :2])
    with pytest.raises(PlanningError, match='times: not finite'):
        convert.samples_to_cdr(names, [0.0, math.nan], q[:2])


@pytest.mark.parametrize('velocities,accelerations', [(True, True), (True, False),
                                                      (False, False)])
def test_command_encoder_equals_the_general_encoder(velocities, accelerations):
    rng = np.random.default_rng(5)
    for n in range(1, 8):
        for length in range(0, 9):
            names = ['x' * length + str(i) for i in range(n)]
            enc = CommandEncoder(names, velocities, accelerations)
            q, qd, qdd = rng.normal(size=(3, n))
            qd = qd if velocities else None
            qdd = qdd if accelerations else None
            stamp = (int(rng.integers(0, 2 ** 31)), int(rng.integers(0, 10 ** 9)))
            got = enc.encode(q, qd, qdd, stamp)
            assert got == reference(names, [0.0], q[None], None if qd is None else qd[None],
                                    None if qdd is None else qdd[None], stamp, '')
            # the template is not modified by encoding
            assert enc.encode(q, qd, qdd, stamp) == got


def test_client_keeps_raw_streams_serialized_and_reads_their_stamps():
    import time

    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from trajectory_planner.ros.graph import Client
    context = rclpy.Context()
    rclpy.init(context=context)
    client = node = None
    try:
        with pytest.raises(ValueError, match='kept serialized'):
            Client(name='raw_probe_bad', context=context, raw=('ee_pose',))
        client = Client(name='raw_probe', context=context, raw=('joint_command',))
        node = rclpy.create_node('raw_probe_pub', context=context)
        pub = node.create_publisher(JointTrajectory, 'joint_command', 10)
        ex = SingleThreadedExecutor(context=context)
        ex.add_node(node)
        enc = CommandEncoder(['a', 'b'])
        data = enc.encode([1.0, 2.0], [0.0, 0.5], [0.0, 0.0], (17, 250_000_000))
        deadline = time.monotonic() + 10.0
        while not client.msgs['joint_command'] and time.monotonic() < deadline:
            pub.publish(data)
            ex.spin_once(timeout_sec=0.01)
            client.spin(0.05)
        assert client.msgs['joint_command'], 'no joint_command received in 10 s'
        assert isinstance(client.msgs['joint_command'][0], bytes)      # kept serialized
        assert client.stamp('joint_command', 0) == 17.25
        msg = client.message('joint_command', 0)
        assert list(msg.joint_names) == ['a', 'b']
        assert list(msg.points[0].positions) == [1.0, 2.0]
        assert list(msg.points[0].velocities) == [0.0, 0.5]
        assert client.stamp('joint_command', 0) == 17.25        # now from the decoded message
        ex.shutdown()
    finally:
        if node is not None:
            node.destroy_node()
        if client is not None:
            client.close()
        rclpy.try_shutdown(context=context)


def test_negative_times_and_checked_ranges():
    t = np.array([-2.25, -0.5, 0.0, 3.0])
    q = np.arange(8.0).reshape(4, 2)
    raw = convert.samples_to_cdr(['a', 'b'], t, q, stamp=(5, 7))
    assert raw == reference(['a', 'b'], t, q, None, None, (5, 7), '')
    msg = deserialize_message(raw, JointTrajectory)
    assert [(p.time_from_start.sec, p.time_from_start.nanosec) for p in msg.points] == \
        [(-3, 750_000_000), (-1, 500_000_000), (0, 0), (3, 0)]
    with pytest.raises(PlanningError, match='int32 seconds'):
        convert.samples_to_cdr(['a', 'b'], [0.0, 3e9], q[:2])
    for stamp in ((1, 10 ** 9), (1, -1), (2 ** 31, 0), (1.5, 0)):
        with pytest.raises(PlanningError, match='stamp'):
            convert.samples_to_cdr(['a', 'b'], [0.0], q[:1], stamp=stamp)


def test_command_to_cdr_is_the_one_point_message():
    raw = convert.command_to_cdr(['a', 'b'], [1.0, 2.0], [0.5, 0.0], None, stamp=(3, 4))
    assert raw == reference(['a', 'b'], [0.0], [[1.0, 2.0]], [[0.5, 0.0]], None, (3, 4), '')
    assert raw == CommandEncoder(['a', 'b'], accelerations=False).encode(
        [1.0, 2.0], [0.5, 0.0], stamp=(3, 4))
    with pytest.raises(PlanningError, match=r'positions: expected shape \(1, 2\)'):
        convert.command_to_cdr(['a', 'b'], [1.0, 2.0, 3.0])


def test_split_seconds_scalar_and_array():
    assert split_seconds(1.5) == (1, 500_000_000)
    assert split_seconds(0.9999999999) == (1, 0)
    assert split_seconds(-0.25) == (-1, 750_000_000)
    assert all(isinstance(v, int) for v in split_seconds(2.0))
    sec, ns = split_seconds(np.array([1.5, 0.9999999999, -0.25, -2.25]))
    assert sec.tolist() == [1, 1, -1, -3] and ns.tolist() == [500_000_000, 0, 750_000_000,
                                                               750_000_000]
    for bad in (math.inf, math.nan, [0.0, math.inf]):
        with pytest.raises(PlanningError, match='not finite'):
            split_seconds(bad)


@pytest.mark.parametrize('little', [True, False])
def test_decoder_reads_what_rosbags_writes(little):
    rng = np.random.default_rng(11)
    for _ in range(50):
        names, t, q, qd, qdd, stamp, frame = random_case(rng)
        msg = deserialize_message(encode_joint_trajectory(names, t, q, qd, qdd, stamp, frame),
                                  JointTrajectory)
        data = reference(names, t, q, qd, qdd, stamp, frame)
        if not little:
            data = bytes(TS.serialize_cdr(TS.deserialize_cdr(data, JT), JT,
                                          little_endian=False))
        got = decode_joint_trajectory(data)
        assert got.stamp == stamp[0] + stamp[1] * 1e-9 == header_stamp(data)
        assert got.frame_id == frame and got.joint_names == names
        assert len(got.points) == len(msg.points)
        for p, ref in zip(got.points, msg.points):
            for field in ('positions', 'velocities', 'accelerations', 'effort'):
                assert getattr(p, field).tolist() == list(getattr(ref, field))
            assert p.time_from_start == \
                ref.time_from_start.sec + ref.time_from_start.nanosec * 1e-9
        js = T['sensor_msgs/msg/JointState'](
            header=T['std_msgs/msg/Header'](
                stamp=T['builtin_interfaces/msg/Time'](sec=stamp[0], nanosec=stamp[1]),
                frame_id=frame),
            name=names, position=q[0] if len(q) else np.zeros(0),
            velocity=qd[0] if qd is not None and len(qd) else np.zeros(0), effort=np.zeros(0))
        data = bytes(TS.serialize_cdr(js, 'sensor_msgs/msg/JointState', little_endian=little))
        got = decode_joint_state(data)
        assert got.stamp == header_stamp(data) == stamp[0] + stamp[1] * 1e-9
        assert got.frame_id == frame and got.name == names
        assert got.position.tolist() == js.position.tolist()
        assert got.velocity.tolist() == js.velocity.tolist() and got.effort.size == 0


def test_decoder_reads_what_rclpy_writes():
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    js = JointState(name=['a', 'bb', 'ccc'], position=[1.0, 2.0, 3.0], effort=[0.5, 0.0, -1.0])
    js.header.stamp.sec, js.header.stamp.nanosec, js.header.frame_id = 7, 5, 'base'
    got = decode_joint_state(serialize_message(js))
    assert got == (got.stamp, 'base', ['a', 'bb', 'ccc'], got.position, got.velocity,
                   got.effort)
    assert got.stamp == 7 + 5e-9 and got.position.tolist() == [1.0, 2.0, 3.0]
    assert got.velocity.size == 0 and got.effort.tolist() == [0.5, 0.0, -1.0]
    pose = PoseStamped()
    pose.header.stamp.sec, pose.header.frame_id = 3, 'world'
    pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = 0.1, -0.2, 0.3
    pose.pose.orientation.z, pose.pose.orientation.w = 0.6, 0.8
    got = decode_pose_stamped(serialize_message(pose))
    assert got.stamp == 3.0 and got.frame_id == 'world'
    assert got.position.tolist() == [0.1, -0.2, 0.3]
    assert got.orientation.tolist() == [0.0, 0.0, 0.6, 0.8]


def test_decode_diagnostics_reads_what_rclpy_serializes():
    rclpy_serialization = pytest.importorskip('rclpy.serialization')
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    from trajectory_planner.cdr import decode_diagnostics
    msg = DiagnosticArray()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 500_000_000
    msg.status = [DiagnosticStatus(level=DiagnosticStatus.WARN, name='planner: execution',
                                   message='plan 3: ABORTED (-4)', hardware_id='lab',
                                   values=[KeyValue(key='status', value='ABORTED'),
                                           KeyValue(key='error_code', value='-4')]),
                  DiagnosticStatus(level=DiagnosticStatus.OK, name='x', message='', values=[])]
    stamp, st = decode_diagnostics(rclpy_serialization.serialize_message(msg))
    assert stamp == pytest.approx(12.5)
    assert [s.level for s in st] == [1, 0]
    assert st[0].name == 'planner: execution' and st[0].message == 'plan 3: ABORTED (-4)'
    assert st[0].values == {'status': 'ABORTED', 'error_code': '-4'} and st[1].values == {}
