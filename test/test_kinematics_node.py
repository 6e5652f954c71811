"""kinematics node over real DDS (in-process): stamps, FK/Jacobian values, markers, diagnostics."""
import math
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from helpers import InProcess, wait_until  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402

from trajectory_planner.kinematics import load_robot  # noqa: E402
from trajectory_planner.ros.convert import (  # noqa: E402
    jacobian_from_msg,
    joint_state_msg,
    time_to_sec,
)
from trajectory_planner.ros.kinematics import KinematicsNode  # noqa: E402

NAMES = ['joint1', 'joint2', 'joint3']
L1, L2, L3 = 0.5, 0.4, 0.2      # lab_3dof link lengths (robots/lab_3dof.yaml)
TRAIL = 5


def planar_fk(q):
    """lab_3dof closed form: joints 2, 3 turn about -z (180 deg twist), phi = q1 - q2 - q3."""
    a1, a2, a3 = q[0], q[0] - q[1], q[0] - q[1] - q[2]
    return np.array([L1 * math.cos(a1) + L2 * math.cos(a2) + L3 * math.cos(a3),
                     L1 * math.sin(a1) + L2 * math.sin(a2) + L3 * math.sin(a3), 0.0]), a3


def quat_to_matrix(x, y, z, w):
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def wait_for(pred, timeout=10.0, what=None):
    """Wait (bounded) until pred() is true; raises saying what was awaited, else returns True."""
    wait_until(pred, timeout, what=what)
    return True


class Harness(InProcess):
    def __init__(self):
        super().__init__('kinematics_test_client')
        self.node = self.add(KinematicsNode(context=self.ctx, parameter_overrides=[
            Parameter('trail_length', value=TRAIL), Parameter('base_frame', value='world'),
            Parameter('marker_rate', value=0.0)]))
        self.node.diag.min_interval = 0.05
        self.pub = self.cli.create_publisher(JointState, 'joint_states', 10)
        for key, typ, topic in (('pose', PoseStamped, 'ee_pose'),
                                ('jac', Float64MultiArray, 'jacobian'),
                                ('markers', MarkerArray, 'robot_markers'),
                                ('diag', DiagnosticArray, '/diagnostics')):
            self.subscribe(key, typ, topic, 50)
        self.start()
        self.ready(lambda: self.pub.get_subscription_count() > 0
                   and self.node.marker_pub.get_subscription_count() > 0, 20.0,
                   'the node and the client to match')

    def statuses(self, what, text=''):
        with self.lock:
            return [s for a in self.got['diag'] for s in a.status
                    if s.name == f'kinematics: {what}' and text in s.message]

    def send(self, names, q, stamp):
        n = {k: self.count(k) for k in ('pose', 'jac', 'markers')}
        self.pub.publish(joint_state_msg(names, q, stamp=stamp))
        return n


@pytest.fixture(scope='module')
def h():
    harness = Harness()
    try:
        yield harness
    finally:
        harness.close()


def send_and_wait(h, names, q, stamp):
    n = h.send(names, q, stamp)
    assert wait_for(lambda: all(h.count(k) > n[k] for k in n), 10.0,
                    f'ee_pose, jacobian and robot_markers for the joint_states stamped {stamp}')


def test_pose_and_jacobian_values_and_stamps(h):
    q = np.array([0.3, 0.9, -0.4])
    # joints in another order: the node must reorder by name
    send_and_wait(h, ['joint3', 'joint1', 'joint2'], [q[2], q[0], q[1]], stamp=1234.5)
    pose = h.last('pose')
    assert time_to_sec(pose.header.stamp) == 1234.5 and pose.header.frame_id == 'world'
    p_ref, phi = planar_fk(q)
    p = pose.pose.position
    assert [p.x, p.y, p.z] == pytest.approx(p_ref.tolist(), abs=1e-12)
    o = pose.pose.orientation
    R = quat_to_matrix(o.x, o.y, o.z, o.w)
    T = load_robot('lab_3dof').fk(q)
    assert R == pytest.approx(T[:3, :3], abs=1e-9)
    # tool x axis in the plane at angle phi
    assert R[:2, 0] == pytest.approx([math.cos(phi), math.sin(phi)], abs=1e-9)
    jm = h.last('jac')
    assert [(d.label, d.size) for d in jm.layout.dim] == [('rows', 6), ('cols', 3)]
    assert jm.layout.dim[0].stride == 18 and jm.layout.dim[1].stride == 3
    J = jacobian_from_msg(jm)
    # linear rows by central differences of the closed form; wz = dphi/dq = (1, -1, -1)
    eps = 1e-6
    Jfd = np.column_stack([(planar_fk(q + eps * e)[0] - planar_fk(q - eps * e)[0]) / (2 * eps)
                           for e in np.eye(3)])
    assert J[:3] == pytest.approx(Jfd, abs=1e-8)
    assert J[5] == pytest.approx([1.0, -1.0, -1.0], abs=1e-12)
    assert J[3:5] == pytest.approx(np.zeros((2, 3)), abs=1e-12)
    m = h.last('markers')
    assert all(time_to_sec(mk.header.stamp) == 1234.5 for mk in m.markers)


def test_markers_links_joints_and_bounded_trail(h):
    robot = load_robot('lab_3dof')
    qs = [np.array([0.1 * k, 0.8, 0.2]) for k in range(8)]
    for k, q in enumerate(qs):
        send_and_wait(h, NAMES, q, stamp=100.0 + k)
    m = {mk.ns: mk for mk in h.last('markers').markers}
    links = m['links']
    assert links.type == Marker.LINE_STRIP and links.header.frame_id == 'world'
    origins = robot.fk_frames(qs[-1])[:, :3, 3]
    pts = np.array([[p.x, p.y, p.z] for p in links.points])
    assert pts.shape == (5, 3) and pts == pytest.approx(origins, abs=1e-12)
    assert pts[-1] == pytest.approx(planar_fk(qs[-1])[0], abs=1e-12)
    assert m['joints'].type == Marker.SPHERE_LIST and len(m['joints'].points) == 3
    trail = np.array([[p.x, p.y, p.z] for p in m['ee_trail'].points])
    assert len(trail) == TRAIL              # bounded: only the last TRAIL tool positions
    expected = np.array([planar_fk(q)[0] for q in qs[-TRAIL:]])
    assert trail == pytest.approx(expected, abs=1e-12)


def test_singularity_warning_and_recovery(h):
    send_and_wait(h, NAMES, [0.0, 0.0, 0.0], stamp=200.0)   # stretched out: singular
    assert wait_for(lambda: h.statuses('singularity', 'below threshold'), 10.0,
                    'the singularity warning')
    st = h.statuses('singularity', 'below threshold')[-1]
    values = {kv.key: kv.value for kv in st.values}
    assert st.level == b'\x01' and float(values['manipulability']) < 1e-9
    send_and_wait(h, NAMES, [0.0, 1.0, 0.5], stamp=201.0)
    assert wait_for(lambda: h.statuses('singularity', 'back above'), 10.0,
                    'the singularity recovery report')


@pytest.mark.parametrize('names, q, reason', [
    (NAMES, [0.0, math.nan, 0.0], 'joint2 is not finite'),
    (['joint1', 'joint2', 'wrist'], [0.0, 0.0, 0.0], 'unknown'),
    (['joint1', 'joint1', 'joint3'], [0.0, 0.0, 0.0], 'duplicate'),
    (NAMES[:2], [0.0, 0.0], 'missing'),
    (NAMES, [0.0, 4.0, 0.0], 'outside its position limits'),
    ([], [], 'no joint names'),
])
def test_bad_joint_states_rejected_node_keeps_running(h, names, q, reason):
    n = h.count('pose')
    for _ in range(3):
        h.pub.publish(joint_state_msg(names, q, stamp=300.0))
        time.sleep(0.02)
    assert wait_for(lambda: h.statuses('joint_states', reason), 10.0, f'the rejection: {reason}')
    assert h.statuses('joint_states', reason)[-1].level == b'\x02'
    assert h.count('pose') == n            # nothing published for bad input
    send_and_wait(h, NAMES, [0.2, 0.3, 0.4], stamp=301.0)    # still serving
    assert time_to_sec(h.last('pose').header.stamp) == 301.0
    # the node handles joint_states in order: a pose for a bad message would have come before
    # this one
    assert h.count('pose') == n + 1


def test_marker_rate_decimates_by_input_stamps(h):
    assert not h.node.set_parameters([Parameter('marker_rate', value=-5)])[0].successful
    assert h.node.set_parameters([Parameter('marker_rate', value=10)])[0].successful
    try:
        n_pose, n_markers = h.count('pose'), h.count('markers')
        # 0.3 s of 100 Hz stamps; each waits for its ee_pose (the history is 10 deep: a burst
        # could overwrite samples while the executor thread is held up); decimation goes by the
        # stamps, so the pacing does not matter
        for k in range(30):
            h.pub.publish(joint_state_msg(NAMES, [0.2, 0.3, 0.001 * k], stamp=500.0 + 0.01 * k))
            assert wait_for(lambda k=k: h.count('pose') >= n_pose + k + 1, 10.0,
                            f'the ee_pose of sample {k}')
        assert h.count('pose') == n_pose + 30
        # one more message, stamped 500.40 (due): its markers come after any of the 30 before,
        # so once they are here every marker of the 30 has arrived
        h.pub.publish(joint_state_msg(NAMES, [0.2, 0.3, 0.0], stamp=500.4))
        assert wait_for(lambda: h.count('markers') > n_markers and time_to_sec(
            h.last('markers').markers[0].header.stamp) == 500.4, 10.0, 'the markers of 500.40')
        # stamps 500.00, 500.10, 500.20 are due at 10 Hz; every message still gets its ee_pose
        assert h.count('markers') - n_markers - 1 == 3
    finally:
        h.node.set_parameters([Parameter('marker_rate', value=0.0)])


def test_robot_description_is_latched_and_is_the_robots_urdf(h):
    # a subscriber that joins late still gets it (transient local), and the URDF read back has
    # the node's FK (its generation is checked in detail in test_describe)
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from trajectory_planner.kinematics import Robot
    got = []
    qos = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
    sub = h.cli.create_subscription(String, 'robot_description', got.append, qos)
    try:
        assert wait_for(lambda: got, 20.0, 'the latched robot_description')
        urdf = Robot.from_urdf(got[0].data, 'base_link', 'tool0')
        q = np.array([0.3, -0.7, 1.1])
        np.testing.assert_allclose(urdf.fk(q), h.node.robot.fk(q), atol=1e-12)
        assert got[0].data.startswith('<?xml') and 'name="lab_3dof"' in got[0].data
    finally:
        h.cli.destroy_subscription(sub)
